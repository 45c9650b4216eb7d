"""A motion as a NumPy array bundle (.npz) for machine-learning users.

One subject's reconstructed motion as fixed-shape arrays (n frames) in SI units, loadable with
``numpy.load`` without pickles, plus its conventions as a JSON string. The archive is written
here, not by ``numpy.savez``, so its bytes depend only on the arrays: entries in a fixed order
with a fixed date (1980-01-01), deflated.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Sequence

import numpy as np

from motiondb.body.kinematics import root_rotation
from motiondb.body.model import ROOT_JOINTS, ROOT_RPY

_DATE = (1980, 1, 1, 0, 0, 0)

CONVENTIONS = {
    "up_axis": "z",
    "axes": "MotionDB lab frame (MMM): origin and horizontal axes x, y the capture's, z up, "
            "floor z = 0",
    "units": "SI: m, rad, s, kg",
    "time": "time_s: seconds since the start of the capture, one row per marker frame at "
            "rate_hz; fitted is false where the frame was not reconstructed (its rows NaN)",
    "root": "root_translation_m: pelvis origin in the lab frame; root_rotation: its "
            "orientation (n, 3, 3), columns the pelvis axes in lab axes; root_rpy_rad: (roll, "
            "pitch, yaw) with R = Rz(yaw)·Ry(pitch)·Rx(roll)",
    "joint_angles": "joint_angles_rad (n, joints): the MMM joints of joint_names, each a "
                    "rotation about its axis (successive body-fixed axes per segment, in "
                    "joint_names order); joints not reconstructed (reconstructed false: "
                    "fingers, eyes) are 0",
    "joint_positions": "joint_positions_m (n, segments, 3): origin of each segment of "
                       "joint_position_segments (its joint joint_position_joints; root for the "
                       "pelvis) in the lab frame, by forward kinematics of the subject's model",
    "model": "the MMM model scaled to height_m and mass_kg (and calibrated when the "
             "reconstruction was)",
}
"""What the bundle's arrays mean (its ``conventions`` entry, as JSON)."""


def _entry(name: str, value: np.ndarray) -> tuple[zipfile.ZipInfo, bytes]:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, np.asarray(value), allow_pickle=False)
    info = zipfile.ZipInfo(f"{name}.npy", date_time=_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info, buffer.getvalue()


def to_npz(
    time_s: np.ndarray,
    q: np.ndarray,
    coordinate_names: Sequence[str],
    reconstructed: Sequence[str],
    joint_positions_m: np.ndarray,
    joint_positions: Sequence[tuple[str, str]],
    rate_hz: float,
    height_m: float,
    mass_kg: float,
) -> bytes:
    """The .npz bytes of one subject's motion: configurations ``q`` (n, len(coordinate_names);
    :mod:`motiondb.body.kinematics` order: root x, y, z (m), yaw, pitch, roll (rad), joints
    (rad); NaN rows where not fitted) at times ``time_s`` (n,), ``reconstructed``: the joints
    the reconstruction fitted, ``joint_positions_m`` (n, k, 3) the origins of the (segment,
    joint) pairs ``joint_positions``. Arrays: time_s, fitted, rate_hz, height_m, mass_kg,
    root_translation_m, root_rotation, root_rpy_rad, joint_names, joint_angles_rad,
    reconstructed, joint_position_segments, joint_position_joints, joint_positions_m and
    conventions (:data:`CONVENTIONS`, JSON)."""
    q = np.asarray(q, dtype=float)
    joints = list(coordinate_names[len(ROOT_JOINTS):])
    fitted = np.isfinite(q).all(axis=1)
    rotation = np.full((len(q), 3, 3), np.nan)
    rotation[fitted] = [root_rotation(*row) for row in q[fitted, 3:6]]  # yaw, pitch, roll
    arrays = {
        "time_s": np.asarray(time_s, dtype=float),
        "fitted": fitted,
        "rate_hz": np.float64(rate_hz),
        "height_m": np.float64(height_m),
        "mass_kg": np.float64(mass_kg),
        "root_translation_m": q[:, :3],
        "root_rotation": rotation,
        "root_rpy_rad": q[:, ROOT_RPY],
        "joint_names": np.array(joints, dtype=str),
        "joint_angles_rad": q[:, len(ROOT_JOINTS):],
        "reconstructed": np.isin(joints, list(reconstructed)),
        "joint_position_segments": np.array([s for s, _ in joint_positions], dtype=str),
        "joint_position_joints": np.array([j for _, j in joint_positions], dtype=str),
        "joint_positions_m": np.asarray(joint_positions_m, dtype=float),
        "conventions": np.array(json.dumps(CONVENTIONS, sort_keys=True, ensure_ascii=False)),
    }
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, value in arrays.items():
            archive.writestr(*_entry(name, value))
    return buffer.getvalue()
