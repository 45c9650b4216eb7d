"""Locations of MotionDB's own data files, and of what only a checkout has.

The model, marker sets, schemas, release templates, workflow defaults, taxonomy and the site's
templates and static files ship inside the package, in ``motiondb/data/``. In the checkout its
entries are links to the top-level ``config/``, ``taxonomy/`` and ``site/`` (the build copies
what they lead to), so the paths below are the top-level folders there and the package's own
copies when installed.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import yaml

_PACKAGE_DATA = Path(__file__).resolve().parent / "data"
CONFIG_DIR = (_PACKAGE_DATA / "config").resolve()
CONFIG_FILE = CONFIG_DIR / "config.yaml"  # the workflow's default configuration
MODEL_DIR = CONFIG_DIR / "model"
MARKERSET_DIR = MODEL_DIR / "markersets"
SCHEMA_DIR = CONFIG_DIR / "schemas"
TAXONOMY_DIR = (_PACKAGE_DATA / "taxonomy").resolve()
SITE_DIR = (_PACKAGE_DATA / "site").resolve()  # templates/ and static/

# Checkout only: the project folder (tests, benchmarks, site/node_modules from `npm ci`) and
# real recordings nobody here wrote, read by tests and benchmarks, never copied into the project.
PROJECT_ROOT = Path(__file__).resolve().parent.parent
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"


@cache
def default_config() -> dict[str, Any]:
    """The workflow's default configuration (``config/config.yaml``): the one place defaults
    live; option dataclasses take their defaults from it."""
    return yaml.safe_load(CONFIG_FILE.read_text(encoding="utf-8"))
