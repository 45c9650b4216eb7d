"""Per-motion exports: a motion's results in a file format others read, made from its
per-motion tables and its subjects' models as reconstructed.

:func:`export_motion` reads a results folder (:class:`motiondb.layout.Layout`): the motion's
``manifest.json`` (subjects' height and mass, frame rate, frames) and the tables it needs of
``markers``, ``root_poses``, ``joint_angles``, ``subject_calibration`` and ``sensor_frames``;
it writes nothing. Each subject gets its own files, named ``<motion>_<subject>``:

========  ===================================================================================
format    files
========  ===================================================================================
``trc``   ``.trc``: the subject's observed markers (OpenSim, mm; :func:`~motiondb.formats.
          opensim.to_trc`)
``mot``   ``.mot``: the reconstructed coordinates (m, degrees; frames not fitted left out, as
          OpenSim reads no NaN), and ``.osim``: the model they are of, the subject's as
          reconstructed (:func:`~motiondb.formats.osim.to_osim`, without markers)
``grf``   ``_grf.mot`` and ``_grf.xml``: the force plates as OpenSim ExternalLoads, each plate
          applied to the foot the analysis assigns it to (:func:`motiondb.analysis.dynamics.
          assign_plates`), one load per plate and foot it ever loads; a motion without force
          plates has none
``bvh``   ``.bvh`` and ``.bvh.json`` (:mod:`motiondb.formats.bvh` and its conventions, with
          ``held_frames``: frames not fitted, which hold the pose of the last fitted frame, or
          of the first one before it)
``npz``   ``.npz``: the array bundle of :mod:`motiondb.formats.arrays`
========  ===================================================================================

Frames are the motion's marker frames; ``time_s`` as the tables store it. A motion whose
ingestion failed, a subject without markers (``trc``) or without a fitted frame (the others)
give no files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.analysis import dynamics, mechanics
from motiondb.analysis.analyse import configurations, joint_centres
from motiondb.body.kinematics import Kinematics, build, segment_origins
from motiondb.db import tables
from motiondb.formats import arrays, bvh, opensim
from motiondb.formats.osim import to_osim
from motiondb.layout import Layout
from motiondb.manifest import SubjectEntry, read_manifest
from motiondb.recon.calibration import subject_model

FORMATS = ("trc", "mot", "grf", "bvh", "npz")
"""The formats of :func:`export_motion`."""


def _table(layout: Layout, motion_id: str, name: str) -> pa.Table:
    path = layout.motion_table(motion_id, name)
    return pq.read_table(path) if path.exists() else tables.empty(name)


def subject_markers(markers: pa.Table, subject_id: str,
                    n_frames: int) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Times (n,; NaN for frames without a row), labels (in the table's order) and positions
    (n, labels, 3; m, NaN where missing) of one subject's markers in a ``markers`` table."""
    rows = markers.filter(pc.equal(markers["entity_id"], subject_id))
    labels = list(dict.fromkeys(rows["marker"].to_pylist()))
    column = {label: i for i, label in enumerate(labels)}
    frames = rows["frame"].to_numpy()
    times = np.full(n_frames, np.nan)
    times[frames] = rows["time_s"].to_numpy()
    positions = np.full((n_frames, len(labels), 3), np.nan)
    positions[frames, [column[m] for m in rows["marker"].to_pylist()]] = np.column_stack(
        [rows[f"{a}_m"].to_numpy(zero_copy_only=False) for a in "xyz"])
    return times, labels, positions


def plate_loads(external: list[dynamics.External]) -> dict[str, tuple[str, np.ndarray]]:
    """Force plates assigned to feet as OpenSim loads: one per plate and segment it is ever
    applied to, ``<plate>_<segment>`` → (segment, wrench (n, 6): N and N·m about the lab
    origin), the plate's wrench on the frames it is applied to that segment, zero on the
    others."""
    loads = {}
    for ext in external:
        for segment in sorted({s for s in ext.segment if s is not None}):
            on = np.array([s == segment for s in ext.segment])
            loads[f"{ext.name}_{segment}"] = (segment, np.where(on[:, None], ext.wrench, 0.0))
    return loads


def ground_reactions(wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force (n, 3), centre of pressure on the floor (n, 3) and free moment about it (n, 3) of
    wrenches (n, 6) about the lab origin; zeros where the vertical force is below
    :data:`~motiondb.analysis.dynamics.MIN_LOAD_N`."""
    cop = dynamics.centre_of_pressure(wrench)
    loaded = np.isfinite(cop).all(axis=1)[:, None]
    cop = np.where(loaded, cop, 0.0)
    force = np.where(loaded, wrench[:, :3], 0.0)
    return force, cop, np.where(loaded, wrench[:, 3:] - np.cross(cop, force), 0.0)


def held(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Configurations with each frame not fitted (a non-finite row) holding the last fitted
    frame's, or the first fitted frame's before it, and the frames so filled (n,; bool)."""
    fitted = np.isfinite(q).all(axis=1)
    source = np.maximum.accumulate(np.where(fitted, np.arange(len(q)), -1))
    source[source < 0] = np.argmax(fitted)
    return q[source], ~fitted


@dataclass(frozen=True)
class _Motion:
    """What the exports read of one motion: its tables by name, frame rate (Hz) and frames."""

    tables: dict[str, pa.Table]
    rate_hz: float
    n_frames: int


def _marker_files(stem: str, subject: SubjectEntry, motion: _Motion) -> dict[str, bytes]:
    """A subject's .trc (none without markers)."""
    n, rate = motion.n_frames, motion.rate_hz
    times, labels, positions = subject_markers(motion.tables["markers"], subject.id, n)
    if not labels:
        return {}
    times = np.where(np.isfinite(times), times, np.arange(n) / rate)  # frames without rows
    return {f"{stem}.trc": opensim.to_trc(times, labels, positions, rate, f"{stem}.trc").encode()}


def _subject_files(stem: str, fmt: str, kin: Kinematics, subject: SubjectEntry,
                   motion: _Motion) -> dict[str, bytes]:
    """A subject's files of ``fmt`` other than ``trc`` (none without a fitted frame)."""
    angles = motion.tables["joint_angles"]
    times, q = configurations(motion.tables["root_poses"], angles, subject.id, kin)
    fitted = np.isfinite(q).all(axis=1)
    if not fitted.any():
        return {}
    if fmt == "mot":
        columns = opensim.coordinate_columns(kin.coordinate_names, q[fitted])
        return {f"{stem}.mot": opensim.to_mot(times[fitted], columns, True, stem).encode(),
                f"{stem}.osim": to_osim(kin.body).encode()}
    if fmt == "grf":
        plates = dynamics.plate_wrenches(motion.tables["sensor_frames"], len(q))
        points = mechanics.contact_points(kin, q)
        loads = plate_loads(dynamics.assign_plates(plates, {f: points[f] for f in dynamics.FEET}))
        if not loads:
            return {}
        data = f"{stem}_grf.mot"
        reactions = {name: ground_reactions(wrench) for name, (_, wrench) in loads.items()}
        bodies = {name: segment for name, (segment, _) in loads.items()}
        return {data: opensim.grf_mot(times, reactions, f"{stem}_grf").encode(),
                f"{stem}_grf.xml": opensim.external_loads_xml(bodies, data,
                                                              f"{stem}_grf").encode()}
    if fmt == "bvh":
        filled, filled_frames = held(q)
        notes = {**bvh.conventions(kin.body), "held_frames": np.flatnonzero(filled_frames).tolist()}
        return {f"{stem}.bvh": bvh.to_bvh(kin.body, filled, motion.rate_hz).encode(),
                f"{stem}.bvh.json": (json.dumps(notes, indent=1, ensure_ascii=False) + "\n"
                                     ).encode()}
    joints = joint_centres(kin.body)
    positions = segment_origins(kin, q, [segment for segment, _ in joints])
    mine = angles.filter(pc.equal(angles["subject_id"], subject.id))
    return {f"{stem}.npz": arrays.to_npz(times, q, kin.coordinate_names,
                                         pc.unique(mine["joint"]).to_pylist(), positions,
                                         joints, motion.rate_hz, subject.height_m,
                                         subject.mass_kg)}


def export_motion(results_root: str | Path, motion_id: str, fmt: str) -> dict[str, bytes]:
    """The files of one motion in format ``fmt`` (one of :data:`FORMATS`), file name → bytes,
    from the results folder ``results_root`` (the module's docstring lists the files); empty
    when the motion has nothing to export in that format."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; expected one of {', '.join(FORMATS)}")
    layout = Layout(results_root)
    manifest = read_manifest(layout.manifest(motion_id))
    if not manifest.ok or not manifest.rate_hz or not manifest.n_frames:
        return {}
    needed = ("markers",) if fmt == "trc" else (
        "root_poses", "joint_angles", "subject_calibration", "sensor_frames")
    motion = _Motion({name: _table(layout, motion_id, name) for name in needed},
                     float(manifest.rate_hz), int(manifest.n_frames))
    files: dict[str, bytes] = {}
    for subject in manifest.subjects:
        stem = f"{motion_id}_{subject.id}"
        if fmt == "trc":
            files |= _marker_files(stem, subject, motion)
            continue
        kin = build(subject_model(subject.height_m, subject.mass_kg,
                                  motion.tables["subject_calibration"], subject.id))
        files |= _subject_files(stem, fmt, kin, subject, motion)
    return files
