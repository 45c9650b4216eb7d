# Two entry points for a fresh machine: `make run` and `make test` (see README).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup run test bench

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml site/package-lock.json
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps -e .
	command -v chromium >/dev/null || apt-get install -y chromium  # browser tests of the site
	test -f /usr/share/opencv4/haarcascades/haarcascade_profileface.xml || apt-get install -y opencv-data  # face cascades (motiondb.haar)
	npm ci --prefix site  # three.js, vendored into the website by the site rule
	touch $(STAMP)

run: setup
	$(VENV)/bin/snakemake

test: setup
	$(VENV)/bin/pytest -q

bench: setup
	$(PY) -m bench
