"""Locations of the project's own data files (model, schemas, taxonomy) and reference data."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
CONFIG_DIR = PROJECT_ROOT / "config"
MODEL_DIR = CONFIG_DIR / "model"
MARKERSET_DIR = MODEL_DIR / "markersets"
SCHEMA_DIR = CONFIG_DIR / "schemas"
TAXONOMY_DIR = PROJECT_ROOT / "taxonomy"
# Real recordings nobody here wrote; read by tests and benchmarks, never copied into the project.
SHARED_DATA = PROJECT_ROOT.parent / "shared" / "data"
