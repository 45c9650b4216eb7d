# Dataset licenses the release LICENSE file can name (key: SPDX identifier, as in dataset.yaml).
# For an identifier not listed here the LICENSE file points to its SPDX page instead.
CC-BY-4.0:
  name: Creative Commons Attribution 4.0 International
  url: https://creativecommons.org/licenses/by/4.0/legalcode
  summary: >-
    You may share and adapt the dataset for any purpose, including commercially, provided that
    you give appropriate credit, link to the license and indicate if changes were made.
CC-BY-SA-4.0:
  name: Creative Commons Attribution Share Alike 4.0 International
  url: https://creativecommons.org/licenses/by-sa/4.0/legalcode
  summary: >-
    You may share and adapt the dataset for any purpose provided that you give appropriate
    credit, indicate changes and distribute your contributions under the same license.
CC-BY-NC-4.0:
  name: Creative Commons Attribution Non Commercial 4.0 International
  url: https://creativecommons.org/licenses/by-nc/4.0/legalcode
  summary: >-
    You may share and adapt the dataset for non-commercial purposes provided that you give
    appropriate credit, link to the license and indicate if changes were made.
CC0-1.0:
  name: Creative Commons Zero v1.0 Universal
  url: https://creativecommons.org/publicdomain/zero/1.0/legalcode
  summary: >-
    The authors have waived all copyright and related rights to the dataset to the extent
    possible under law; no conditions apply.
ODbL-1.0:
  name: Open Data Commons Open Database License v1.0
  url: https://opendatacommons.org/licenses/odbl/1-0/
  summary: >-
    You may share, create works from and adapt the database provided that you attribute it,
    share adapted databases under the same license and keep them open.
