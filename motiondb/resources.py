"""Locations of the project's own data files (model, schemas, taxonomy, the workflow's default
configuration) and of the reference data."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import yaml

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = PROJECT_ROOT / "config"
MODEL_DIR = CONFIG_DIR / "model"
MARKERSET_DIR = MODEL_DIR / "markersets"
SCHEMA_DIR = CONFIG_DIR / "schemas"
TAXONOMY_DIR = PROJECT_ROOT / "taxonomy"
# Real recordings nobody here wrote; read by tests and benchmarks, never copied into the project.
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"
CONFIG_FILE = CONFIG_DIR / "config.yaml"


@cache
def default_config() -> dict[str, Any]:
    """The workflow's default configuration (``config/config.yaml``): the one place defaults
    live; option dataclasses take their defaults from it."""
    return yaml.safe_load(CONFIG_FILE.read_text(encoding="utf-8"))
