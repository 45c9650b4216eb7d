# MotionDB workflow: raw captures → per-motion results → tables → index → site → release.
from snakemake.utils import min_version, validate

from motiondb.options import default_config
from motiondb.workflow import coerce_config, fill_defaults

min_version("9.0")


configfile: "config/config.yaml"


coerce_config(config, "config/schemas/config.yaml")  # --config values arrive as text
fill_defaults(config, default_config())  # a --config section keeps the defaults it omits
validate(config, schema="config/schemas/config.yaml", set_default=False)


include: "rules/common.smk"
include: "rules/model.smk"
include: "rules/sample.smk"
include: "rules/describe.smk"
include: "rules/ingest.smk"
include: "rules/calibrate.smk"
include: "rules/reconstruct.smk"
include: "rules/video.smk"
include: "rules/analysis.smk"
include: "rules/tables.smk"
include: "rules/privacy.smk"
include: "rules/index.smk"
include: "rules/site.smk"
include: "rules/release.smk"


rule all:
    input:
        all_outputs,
    default_target: True


onstart:
    start_run(log)


onsuccess:
    finish_run(log)


onerror:
    report_error(log)
