"""Per-motion data of the website's 3D player: skeleton, markers and objects per frame.

For each subject the reconstructed configuration (root pose + joint angles) is put through the
subject's MMM model as reconstructed (scaled, and calibrated when the reconstruction was) to
get every segment origin per frame; the skeleton's bones join each segment to its parent.
Observed markers come from the motion's ``markers`` table, objects' markers from their
reconstructed poses. Frames are decimated to at
most ``fps`` per second and positions stored as integer millimetres (``null`` where missing).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.body.kinematics import Kinematics, build
from motiondb.body.model import ROOT_JOINTS
from motiondb.db import tables
from motiondb.recon.calibration import subject_model
from motiondb.web.columns import categories, read_columns

PLAYER_FPS = 25.0


def frame_step(rate_hz: float, fps: float = PLAYER_FPS) -> int:
    """Keep every k-th frame for the player: k so that about ``fps`` frames per second remain."""
    return max(1, round(rate_hz / fps))


def _mm(values: np.ndarray) -> list:
    """Flat list of integer millimetres, None for NaN."""
    flat = np.rint(np.asarray(values, dtype=float).reshape(-1) * 1000.0)
    finite = np.isfinite(flat)
    out = np.where(finite, flat, 0.0).astype(np.int64).astype(object)
    out[~finite] = None
    return out.tolist()


def _text_codes(column: pa.ChunkedArray) -> tuple[list[str], np.ndarray]:
    """:func:`categories` of a string column, nulls as the empty text."""
    return categories(pc.fill_null(column, "").to_numpy(zero_copy_only=False))


_MODELS: dict[tuple, tuple[Kinematics, pin.Data]] = {}
"""Skeleton models by subject size and calibration: motions of one subject share them."""


def subject_kinematics(sizes: tuple[float, float], calibration: pa.Table,
                       subject_id: str) -> tuple[Kinematics, pin.Data]:
    """The kinematics and scratch data of the model a subject was reconstructed on
    (:func:`subject_model`), made once per size and calibration (at most 64 kept)."""
    mine = calibration.filter(pc.equal(calibration["subject_id"], subject_id))
    key = (tuple(sizes), tuple(tuple(row.values()) for row in mine.to_pylist()))
    if key not in _MODELS:
        if len(_MODELS) >= 64:
            _MODELS.clear()
        kin = build(subject_model(*sizes, calibration, subject_id))
        _MODELS[key] = kin, kin.model.createData()
    return _MODELS[key]


def configurations(
    root: Mapping[str, np.ndarray], angles: Mapping[str, np.ndarray],
    coordinate_names: Sequence[str], frames: np.ndarray,
) -> np.ndarray:
    """Configurations q (len(frames), nq) from root pose and per-joint angle columns (zeros for
    joints not reconstructed)."""
    q = np.zeros((len(frames), len(coordinate_names)))
    q[:, 0], q[:, 1], q[:, 2] = (root[f"{a}_m"][frames] for a in "xyz")
    q[:, 3], q[:, 4], q[:, 5] = (root[f"{a}_rad"][frames] for a in ("yaw", "pitch", "roll"))
    for index, name in enumerate(coordinate_names):
        if name not in ROOT_JOINTS and name in angles:
            q[:, index] = angles[name][frames]
    return q


def skeleton(kin: Kinematics, q: np.ndarray,
             data: pin.Data | None = None) -> tuple[list[str], list, list]:
    """Segment names, bones (index pairs) and per-frame segment origins (n, segments, 3) in m
    of the model ``kin`` for configurations ``q``; frames with any NaN give NaN positions
    (``data``: scratch data of the model, made when not given)."""
    names = sorted(kin.segment_frames)
    index = {name: n for n, name in enumerate(names)}
    bones = sorted(
        [index[s.parent], index[s.name]]
        for s in kin.body.segments
        if s.parent is not None and s.name in index and s.parent in index
    )
    data = data or kin.model.createData()
    frames = [kin.segment_frames[name] for name in names]
    positions = np.full((len(q), len(names), 3), np.nan)
    for row, config in enumerate(q):
        if not np.all(np.isfinite(config)):
            continue
        pin.framesForwardKinematics(kin.model, data, config)
        positions[row] = [data.oMf[f].translation for f in frames]
    return names, bones, positions


def player_payload(
    motion_dir: Path,
    motion: Mapping,
    subject_sizes: Mapping[str, tuple[float, float]],
    object_markers: Mapping[str, np.ndarray],
    videos: Sequence[Mapping],
) -> dict | None:
    """The player data of one motion read from its per-motion tables, or None when the motion
    has no reconstruction. ``subject_sizes`` maps subject ids to (height m, mass kg); the
    skeleton is the model the motion was reconstructed on (:func:`subject_model`),
    ``object_markers`` object ids to their markers in the object frame (k, 3) m, ``videos`` the
    site's copies of the motion's public videos (``src``, ``sync_offset_s``)."""
    n, rate = motion.get("n_frames"), motion.get("rate_hz")
    if not n or not rate:
        return None
    step = frame_step(float(rate))
    picks = np.arange(0, int(n), step)
    payload: dict = {
        "id": motion["motion_id"], "rate_hz": float(rate) / step, "frames": len(picks),
        "subjects": [], "markers": None, "objects": [], "videos": list(videos),
    }
    root = read_columns(motion_dir / "root_poses.parquet")
    angles_file = motion_dir / "joint_angles.parquet"
    calibration_file = motion_dir / "subject_calibration.parquet"
    calibration = (pq.read_table(calibration_file) if calibration_file.exists()
                   else tables.empty("subject_calibration"))
    if root is not None and angles_file.exists():
        angles = pq.read_table(angles_file, columns=["subject_id", "joint", "frame", "angle_rad"])
        angle_subjects = angles["subject_id"].to_numpy(zero_copy_only=False)
        for subject_id in sorted(set(root["subject_id"].tolist())):
            mine = root["subject_id"] == subject_id
            order = np.argsort(root["frame"][mine])
            per_root = {k: v[mine][order] for k, v in root.items()}
            if len(per_root["frame"]) != n:
                continue
            rows = angles.filter(pa.array(angle_subjects == subject_id))
            joints, codes = _text_codes(rows["joint"])
            grid = np.full((len(joints), int(n)), np.nan)
            grid[codes, rows["frame"].to_numpy()] = rows["angle_rad"].to_numpy()
            kin, data = subject_kinematics(subject_sizes[subject_id], calibration, subject_id)
            q = configurations(per_root, dict(zip(joints, grid, strict=True)),
                               kin.coordinate_names, picks)
            names, bones, positions = skeleton(kin, q, data)
            payload["subjects"].append(
                {"id": subject_id, "segments": names, "bones": bones, "xyz_mm": _mm(positions)}
            )
    markers_file = motion_dir / "markers.parquet"
    markers = pq.read_table(markers_file) if markers_file.exists() else None
    if markers is not None and markers.num_rows:
        entities, entity_codes = _text_codes(markers["entity_id"])
        labels, label_codes = _text_codes(markers["marker"])
        pairs, column = np.unique(entity_codes * len(labels) + label_codes, return_inverse=True)
        keys = [(entities[k // len(labels)], labels[k % len(labels)]) for k in pairs.tolist()]
        grid = np.full((int(n), len(keys), 3), np.nan)
        grid[markers["frame"].to_numpy(), column.reshape(-1)] = np.stack(
            [markers[f"{a}_m"].to_numpy() for a in "xyz"], axis=1)
        payload["markers"] = {
            "labels": [f"{e}:{m}" if e else m for e, m in keys],
            "xyz_mm": _mm(grid[picks]),
        }
    poses = read_columns(motion_dir / "object_poses.parquet")
    if poses is not None:
        for object_id in sorted(set(poses["object_id"].tolist())):
            if object_id not in object_markers:
                continue
            mine = poses["object_id"] == object_id
            order = np.argsort(poses["frame"][mine])
            pose = {k: v[mine][order] for k, v in poses.items()}
            if len(pose["frame"]) != n:
                continue
            local = object_markers[object_id]
            world = np.full((len(picks), len(local), 3), np.nan)
            for row, f in enumerate(picks):
                values = [pose[c][f] for c in ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad",
                                               "yaw_rad")]
                if not np.all(np.isfinite(values)):
                    continue
                rotation = pin.rpy.rpyToMatrix(values[3], values[4], values[5])
                world[row] = local @ rotation.T + np.array(values[:3])
            payload["objects"].append({"id": object_id, "xyz_mm": _mm(world),
                                       "points": len(local)})
    if not (payload["subjects"] or payload["markers"] or payload["objects"]):
        return None
    return payload
