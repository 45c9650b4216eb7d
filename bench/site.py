"""Website benchmark: build time and size of the static site for N synthetic motions.

Writes deterministic synthetic tables (``--motions`` motions, default 10,000, over 60 subjects
and 6 objects, 2–6 random tags from the motion description tree, a C3D and a video row in the
files table, one fit per subject) and a dataset description, builds the index from them
(:func:`~motiondb.db.index.build_index`, the index rule's work, timed on its own line), then
times :func:`build_site` three times: a cold build into an empty folder, a rebuild with nothing
changed, and a rebuild after one motion's comment changed and the index was rebuilt. Each line
gives wall-clock and CPU seconds, the ratio to the cold build of the same run, and the files
made (rendered or copied; the build is incremental), written (bytes changed; named for the
last line) and kept without being made. The synthetic motions have no per-frame data, so no
plots, player data or file copies are made: those cost per motion what they cost on the
sample (see the sample's site rule benchmark, results/benchmarks/site.tsv). The machine's
load average is printed with the table (the benchmark is pinned to one CPU, which others
may share). Target: a cold build of 100,000 motions under 2 minutes.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from motiondb.db import tables
from motiondb.db.index import build_index
from motiondb.layout import PARTITIONED, TABLES, Layout
from motiondb.manifest import FileEntry, Manifest, write_manifest
from motiondb.privacy import Gate
from motiondb.resources import PROJECT_ROOT
from motiondb.taxonomy import load_tree
from motiondb.web.site import BuildReport, build_site

TARGET_S = 120.0
EMPTY = ("markers", "analog", "force_plates", "imu", "events", "root_poses", "joint_angles",
         "fit_frames", "object_poses", "subject_calibration", "anthropometrics",
         "object_markers", "calibrations", "calibration_values")


def _path(root: Path, name: str) -> Path:
    """Where the workflow keeps a table: its file, or one part for a partitioned table."""
    layout = Layout(root)
    path = layout.table_part(name, "b00") if name in PARTITIONED else layout.table(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def write_synthetic(root: Path, n_motions: int, seed: int = 6) -> None:
    """Synthetic tables and manifests for ``n_motions`` motions below ``root``."""
    rng = np.random.default_rng(seed)
    tree = load_tree()
    leaves = [n.id for n in tree.nodes if not tree.children(n.id)]
    subjects = [f"s{i:03d}" for i in range(60)]
    objects = ["cup", "bowl", "whisk", "table", "stairs", "beam"]
    ids = [f"m{i:05d}" for i in range(n_motions)]
    durations = rng.uniform(2.0, 30.0, n_motions).round(2)
    write = tables.write_table
    out = root / "tables"
    out.mkdir(parents=True)

    def rows(name: str, data: dict) -> None:
        write(str(_path(root, name)), tables.to_arrow(name, data))

    rows("institutions", {"institution_id": ["lab"], "name": ["Lab"], "country": ["DE"]})
    rows("projects", {"project_id": ["p"], "name": ["Project"], "institution_id": ["lab"]})
    rows("subjects", {
        "subject_id": subjects, "sex": [["female", "male"][i % 2] for i in range(60)],
        "age_years": rng.uniform(18, 70, 60).round().tolist(),
        "height_m": rng.uniform(1.5, 2.0, 60).round(2).tolist(),
        "mass_kg": rng.uniform(45, 110, 60).round(1).tolist()})
    rows("objects", {"object_id": objects, "label": objects, "kind": ["manipulated"] * 6,
                     "mass_kg": [0.3] * 6, "mesh": [f"{o}.obj" for o in objects],
                     "n_markers": [4] * 6, "description": [None] * 6})
    has_object = rng.random(n_motions) < 0.3
    who = rng.integers(0, 60, n_motions)
    rows("motions", {
        "motion_id": ids, "date": ["2026-01-01"] * n_motions,
        "institution_id": ["lab"] * n_motions, "project_id": ["p"] * n_motions,
        "comment": [f"Synthetic motion {i} <b>not bold</b>" for i in range(n_motions)],
        "status": ["ok"] * n_motions, "failed_stage": [None] * n_motions,
        "error": [None] * n_motions, "data_visibility": ["public"] * n_motions,
        "rate_hz": [100.0] * n_motions, "n_frames": (durations * 100).astype(int).tolist(),
        "duration_s": durations.tolist(), "n_subjects": [1] * n_motions,
        "n_objects": has_object.astype(int).tolist(), "has_video": [True] * n_motions,
        "has_force": (rng.random(n_motions) < 0.2).tolist(),
        "has_imu": (rng.random(n_motions) < 0.1).tolist()})
    rows("motion_subjects", {
        "motion_id": ids, "subject_id": [subjects[w] for w in who],
        "marker_set": ["kit"] * n_motions, "prefix": [""] * n_motions,
        "detected_marker_set": ["kit"] * n_motions, "n_markers": [53] * n_motions})
    with_objects = [i for i in range(n_motions) if has_object[i]]
    rows("motion_objects", {
        "motion_id": [ids[i] for i in with_objects],
        "object_id": [objects[i % 6] for i in with_objects],
        "prefix": [""] * len(with_objects), "n_markers": [4] * len(with_objects)})
    tags = [(ids[i], t) for i in range(n_motions)
            for t in sorted(set(rng.choice(leaves, rng.integers(2, 7)).tolist()))]
    rows("motion_tags", {"motion_id": [m for m, _ in tags], "node_id": [t for _, t in tags]})
    files = [(m, f"raw/motions/{m}/{m}{ext}", kind) for m in ids
             for ext, kind in ((".c3d", "c3d"), ("_cam1.mp4", "video"))]
    rows("files", {
        "motion_id": [f[0] for f in files], "path": [f[1] for f in files],
        "kind": [f[2] for f in files], "bytes": rng.integers(10**5, 10**7, len(files)).tolist(),
        "sha256": [f"{i:064x}" for i in range(len(files))],
        "visibility": ["public"] * len(files), "originated_from": [None] * len(files)})
    errors = rng.uniform(0.0005, 0.03, n_motions)
    rows("fit_summary", {
        "motion_id": ids, "subject_id": [subjects[w] for w in who], "solver": ["lm"] * n_motions,
        "frames": (durations * 100).astype(int).tolist(),
        "frames_fitted": (durations * 100).astype(int).tolist(),
        "mean_error_m": errors.tolist(), "worst_frame_error_m": (errors * 1.5).tolist(),
        "calibration": ["none"] * n_motions,
        "held_out_frames": (durations * 100).astype(int).tolist(),
        "held_out_mean_error_m": errors.tolist(),
        "max_error_m": (errors * 3).tolist()})
    rows("fit_quality", {"category": ["walk"], "motions": [n_motions],
                         "frames": [int((durations * 100).sum())],
                         "mean_error_m": [float(errors.mean())],
                         "worst_frame_error_m": [float(errors.mean() * 1.5)]})
    for name in EMPTY:
        write(str(_path(root, name)), tables.empty(name))
    rows("dataset", {"name": ["Synthetic benchmark"], "version": ["1.0.0"],
                     "license": ["CC-BY-4.0"], "citation": ["Synthetic benchmark dataset."],
                     "doi": [None], "description": [None], "homepage": [None]})
    results = Layout(root)
    by_motion: dict[str, list[FileEntry]] = {}
    for motion, path, kind in files:  # they do not exist: no raw file is copied
        by_motion.setdefault(motion, []).append(
            FileEntry(path.rsplit("/", 1)[1], kind, "public", str(root / "raw" / path)))
    for motion in ids:
        write_manifest(results.manifest(motion), Manifest(motion, "ok",
                                                          files=tuple(by_motion[motion])))


def _index(root: Path, out: Path) -> None:
    """The index of the tables below ``root/tables`` (what the workflow's index rule builds)."""
    written = {name: Layout(root).table(name) for name in TABLES}
    build_index({n: path for n, path in written.items() if path.exists()}, load_tree(), out)


def _size(folder: Path) -> tuple[int, int]:
    files = [p for p in folder.rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def _row(name: str, seconds: float, cpu: float, cold: float, report: BuildReport,
         files: int, size: int, listed: bool = False) -> str:
    """A table row of one build: times, ratio to the cold build, files made and written."""
    made = len(report.written) + len(report.unchanged)
    written = f"{len(report.written)}" + (f" ({', '.join(sorted(report.written))})"
                                          if listed else "")
    return (f"| {name} | {seconds:.1f} | {cpu:.1f} | {seconds / cold:.3f} | {made} | "
            f"{written} | {report.skipped} | {files} | {size / 1e6:.1f} |")


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the site benchmark; print and write the table."""
    parser = argparse.ArgumentParser(prog="python -m bench site",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--motions", type=int, default=10_000, help="synthetic motions")
    parser.add_argument("--out", type=Path, default=PROJECT_ROOT / "results" / "bench" / "site.md")
    args = parser.parse_args(list(argv))
    with tempfile.TemporaryDirectory(prefix="bench-site-") as tmp:
        root = Path(tmp)
        write_synthetic(root, args.motions)
        site, index = root / "site", root / "index" / "motiondb.duckdb"
        lines = ["| build | seconds | CPU seconds | of cold | files made | files written | "
                 "files kept | files | size (MB) |", "|---|--:|--:|--:|--:|--:|--:|--:|--:|"]
        began, cpu = time.perf_counter(), time.process_time()
        _index(root, index)
        lines.append(f"| index (not the site's) | {time.perf_counter() - began:.1f} | "
                     f"{time.process_time() - cpu:.1f} | | 1 | 1 | | 1 | "
                     f"{index.stat().st_size / 1e6:.1f} |")

        def timed() -> tuple[float, float, BuildReport]:
            began, cpu = time.perf_counter(), time.process_time()
            report = build_site(root, site, index=index, gate=Gate([]))
            return time.perf_counter() - began, time.process_time() - cpu, report

        seconds, cpu, report = timed()
        cold = seconds
        count, size = _size(site)
        lines.append(_row("cold", seconds, cpu, cold, report, count, size))
        seconds, cpu, report = timed()
        lines.append(_row("nothing changed", seconds, cpu, cold, report, count, size))
        motions = tables.TABLES["motions"].schema
        table = pq.read_table(root / "tables" / "motions.parquet").to_pylist()
        table[0]["comment"] = "changed"
        columns = {f.name: [row[f.name] for row in table] for f in motions}
        tables.write_table(str(root / "tables" / "motions.parquet"),
                           tables.to_arrow("motions", columns))
        _index(root, index)
        seconds, cpu, report = timed()
        lines.append(_row("one motion changed", seconds, cpu, cold, report, count, size, True))
    verdict = "PASS" if cold < TARGET_S else "MISS"
    text = "\n".join([
        f"Site build, {args.motions} synthetic motions ({pinning}; wall-clock and CPU seconds, "
        f"machine load {os.getloadavg()[0]:.1f} when done)", "",
        *lines, "", f"Target: cold build < {TARGET_S:.0f} s: {cold:.1f} s, {verdict}", ""])
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    return 0
