# Two entry points for a fresh machine: `make run` and `make test` (see README).
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup browser run test bench

setup: $(STAMP)

$(STAMP): requirements.lock requirements-models.lock pyproject.toml site/package-lock.json
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps --require-hashes -r requirements-models.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	npm ci --prefix site  # three.js, vendored into the website by the site rule
	touch $(STAMP)

# Debian's Chromium for the site's browser tests (apt-get, as root, only when it is missing)
browser:
	command -v chromium >/dev/null || (apt-get update -q && apt-get install -y -q chromium)

run: setup
	$(VENV)/bin/snakemake

test: setup browser
	$(VENV)/bin/pytest -q -n auto --dist loadfile  # one worker per core; a module stays on one worker

bench: setup
	$(PY) -m bench
