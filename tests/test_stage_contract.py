"""The stage contract (README, Architecture): only the named stages read the raw dataset, the
layout names every table once, and manifests round-trip."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from motiondb import layout
from motiondb.db.tables import TABLES
from motiondb.manifest import (
    MANIFEST_FORMAT,
    FileEntry,
    Manifest,
    ObjectEntry,
    ObjectMarker,
    SubjectEntry,
    VideoEntry,
    read_manifest,
    write_manifest,
)
from motiondb.resources import PROJECT_ROOT

PACKAGE = PROJECT_ROOT / "motiondb"
RAW_READING_RULES = {"describe", "ingest", "tables", "release"}
"""The rules that carry the raw folder: the descriptions, ingestion, the dataset tables and the
release."""
GATE_RULES = {"privacy", "index", "site"}
"""Rules that apply the privacy gate, which reads the subjects' private values (params.private)."""
LATER_STAGES = ("recon", "analysis", "media", "web", "db/index.py", "db/query.py",
                "jobs/reconstruct.py", "jobs/analysis.py", "jobs/video.py", "jobs/tables.py")
"""Code of the stages after ingestion: it must not load the raw dataset."""


def _rule_params() -> dict[str, set[str]]:
    """Parameter names of every rule of the workflow."""
    params: dict[str, set[str]] = {}
    for path in sorted((PROJECT_ROOT / "rules").glob("*.smk")):
        for block in re.split(r"\n(?=(?:rule|checkpoint) \w+:)", path.read_text()):
            head = re.match(r"(?:rule|checkpoint) (\w+):", block)
            if head:
                section = re.search(r"\n    params:\n((?:        .*\n)+)", block)
                names = re.findall(r"^        (\w+)=", section.group(1), re.M) if section else []
                params[head.group(1)] = set(names)
    return params


def test_only_the_named_rules_carry_the_raw_folder() -> None:
    params = _rule_params()
    assert {"ingest", "reconstruct", "site", "release"} <= set(params)
    assert {rule for rule, names in params.items() if "raw" in names} == RAW_READING_RULES
    assert {rule for rule, names in params.items() if "private" in names} == GATE_RULES


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (``from a.b import c`` counts as a.b and a.b.c)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found |= {node.module, *(f"{node.module}.{a.name}" for a in node.names)}
    return found


def test_later_stages_do_not_load_the_raw_dataset() -> None:
    files = [p for part in LATER_STAGES for p in sorted(
        [PACKAGE / part] if part.endswith(".py") else (PACKAGE / part).rglob("*.py"))]
    assert len(files) > 15
    for path in files:
        raw = {m for m in _imports(path) if m.startswith("motiondb.raw")}
        allowed = {"motiondb.raw.documents", "motiondb.raw.documents.read_yaml"}  # safe YAML
        assert raw <= allowed, f"{path.relative_to(PROJECT_ROOT)} imports {sorted(raw)}"
    scripts = {p.name: _imports(p) for p in (PROJECT_ROOT / "scripts").glob("*.py")}
    for name in ("reconstruct.py", "analysis.py", "video.py", "table_parts.py", "index.py"):
        assert not {m for m in scripts[name] if m.startswith("motiondb.raw")}, name


def test_the_layout_names_every_table_once() -> None:
    assert set(layout.TABLES) == set(TABLES) and len(layout.TABLES) == len(TABLES)
    assert set(layout.PER_MOTION_TABLES.values()) == set(layout.STAGES)
    tables = [t for s in layout.STAGES for t in layout.stage_tables(s)]
    assert tables == list(layout.PER_MOTION_TABLES)
    with pytest.raises(ValueError, match="unknown stage"):
        layout.stage_tables("dynamics")


def test_layout_paths_and_public_names(tmp_path: Path) -> None:
    results = layout.Layout(tmp_path)
    table = results.motion_table("walk", "markers")
    assert table == tmp_path / "motions" / "walk" / "markers.parquet"
    assert results.public(table) == "derived/motions/walk/markers.parquet"
    assert results.local("derived/motions/walk/markers.parquet") == table
    assert results.status("walk", "ingest") == results.manifest("walk")
    assert layout.raw_motion_file("walk", "a/b.c3d") == "raw/motions/walk/a/b.c3d"
    with pytest.raises(ValueError):
        results.local("raw/motions/walk/a.c3d")


def test_a_manifest_round_trips(tmp_path: Path) -> None:
    c3d = FileEntry("walk.c3d", "c3d", "public", "/data/raw/motions/walk/walk.c3d", 1024,
                    "ab" * 32)
    manifest = Manifest(
        "walk", "ok", warnings=("a warning",), raw_root="/data/raw", date="2026-11-02",
        institution="lab", project="Walking — ünïcode",
        subjects=(SubjectEntry("s01", 1.7, 65.5, "gait", "S:", None, "raw/markersets/gait.yaml",
                               {"markers": {"A": {"landmark": "C7"}}}, "gait", 1),),
        objects=(ObjectEntry("stairs", "environment", (ObjectMarker("m1", (0.1, 0.2, 0.3)),),
                             mesh_parts_m=(((0.0, 0.0, 0.0), (1.0, 2.0, 0.5)),), n_markers=1),),
        files=(c3d,), rate_hz=100.0, n_frames=600, duration_s=6.0,
        videos=(VideoEntry("cam.mp4", "cam", "h264", 320, 240, 25.0, 150, 6.0, 0.0, True),),
        analog_units=("N",), rows={"markers": 10}, withheld=({"path": "raw/x", "sha256": "0"},))
    write_manifest(tmp_path / "manifest.json", manifest)
    back = read_manifest(tmp_path / "manifest.json")
    assert back == manifest
    assert back.c3d == c3d and back.data_visibility == "public"
    assert c3d.public_path("walk") == "raw/motions/walk/walk.c3d"
    stale = (tmp_path / "manifest.json").read_text().replace(f'"format": {MANIFEST_FORMAT}',
                                                             '"format": 0')
    with pytest.raises(Exception, match="rerun ingestion"):
        Manifest.from_json(stale)
