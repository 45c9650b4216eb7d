"""BVH (Biovision Hierarchy) export of a (scaled) MMM body model and its configurations.

Hierarchy
    One BVH joint per MMM segment, named after it, in the model's depth-first order (ROOT
    ``pelvis``); a segment without children ends in an End Site at its length along its
    positive long axis. Joint frames are *rest-aligned*: with every channel zero each joint
    frame is parallel to the lab frame and the skeleton stands in the model's zero pose, so the
    OFFSETs (m) are that pose's bone vectors in lab axes (z up).
Channels (metres, degrees)
    The root: ``Xposition Yposition Zposition Zrotation Yrotation Xrotation``, the pelvis
    origin and yaw, pitch, roll (R = Rz(yaw)·Ry(pitch)·Rx(roll), MMM's root rotation; the
    MMM pelvis sits at the root with no fixed rotation, and its OFFSET is 0). Every
    other joint: one channel per MMM joint of its segment, in MMM order (successive,
    body-fixed axes), the rotation about the lab axis that the joint's axis is along at rest
    (C·a for the segment's rest orientation C), valued ±angle (− where C·a points along the
    negative axis: the fingers' frames are turned). A segment whose joint axes are not along
    lab axes at rest (midfoot and toes are tilted) has three channels ``Zrotation Yrotation
    Xrotation`` holding its joints' rotation C·J(θ)·Cᵀ as intrinsic z-y-x Euler angles.
Composition
    As BVH readers compose it: a joint's transform relative to its parent is the translation
    OFFSET (+ the position channels) times the channels' rotations about the joint frame's
    own axes, multiplied in the order listed.

:func:`conventions` returns the same as data (units, axes, each BVH joint's channels and the
MMM joints they carry), to be written beside the file: BVH has no comment syntax.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from motiondb.body.model import ROOT_JOINTS, BodyModel

_ROOT_CHANNELS = ("Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation")
_EULER = ("Zrotation", "Yrotation", "Xrotation")
_AXIS_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
_LONG = {"x": 0, "y": 1, "z": 2}
_ALIGNED = 1e-9


@dataclass(frozen=True)
class _Joint:
    """A BVH joint: its segment, offset (m, parent's rest-aligned frame), channels, the
    configuration columns they read, the signs of single-axis channels (None: Euler channels),
    the joint axes at rest (lab axes) and the End Site offset of a leaf."""

    segment: str
    parent: str | None
    offset: np.ndarray
    channels: tuple[str, ...]
    columns: tuple[int, ...]
    signs: tuple[float, ...] | None
    axes: np.ndarray
    end: np.ndarray | None


def _format(values: Sequence[float]) -> str:
    return " ".join(f"{float(v) + 0.0:.10g}" for v in values)  # + 0.0: no "-0"


def _joints(body: BodyModel) -> list[_Joint]:
    """The BVH joints of ``body`` in its segment order."""
    column = {name: i for i, name in enumerate((*ROOT_JOINTS, *body.joint_names))}
    parents = {s.parent for s in body.segments}
    rest: dict[str, np.ndarray] = {}
    out = []
    for s in body.segments:
        above = rest[s.parent] if s.parent else np.eye(3)
        rest[s.name] = above @ np.array(s.rotation)
        axes = np.array([rest[s.name] @ j.axis for j in s.joints]).reshape(-1, 3)
        end = None
        if s.name not in parents:
            end = rest[s.name][:, _LONG[s.long_axis]] * s.length
        if s.parent is None:
            channels = _ROOT_CHANNELS
            columns = tuple(column[n] for n in ROOT_JOINTS)  # x, y, z, yaw, pitch, roll
            signs: tuple[float, ...] | None = (1.0,) * 6
        else:
            columns = tuple(column[j.name] for j in s.joints)
            index = np.argmax(np.abs(axes), axis=1)
            big = np.abs(axes[np.arange(len(axes)), index])
            if np.all(big > 1 - _ALIGNED):
                channels = tuple(_AXIS_CHANNELS[i] for i in index)
                signs = tuple(float(np.sign(axes[k, i])) for k, i in enumerate(index))
            else:
                channels, signs = _EULER, None
        out.append(_Joint(s.name, s.parent, above @ np.array(s.origin), channels, columns,
                          signs, axes, end))
    return out


def _values(joint: _Joint, q: np.ndarray) -> np.ndarray:
    """A joint's channel values (n, len(channels)) for configurations ``q`` (n, nq)."""
    if joint.signs is not None:
        values = q[:, joint.columns] * np.array(joint.signs)
        if joint.parent is None:
            return np.column_stack([values[:, :3], np.degrees(values[:, 3:])])
        return np.degrees(values)
    rotation = Rotation.identity(len(q))
    for k, axis in enumerate(joint.axes):
        rotation = rotation * Rotation.from_rotvec(q[:, joint.columns[k], None] * axis)
    return rotation.as_euler("ZYX", degrees=True)


def to_bvh(body: BodyModel, q: np.ndarray, rate_hz: float) -> str:
    """BVH text of configurations ``q`` (n, body.dof; finite; the coordinate order of
    :mod:`motiondb.body.kinematics`: root x, y, z (m), yaw, pitch, roll (rad), then the joints
    of ``body.joint_names`` (rad)) at ``rate_hz`` on the skeleton of ``body`` (conventions:
    the module's docstring and :func:`conventions`)."""
    q = np.asarray(q, dtype=float).reshape(-1, body.dof)
    if not np.isfinite(q).all():
        raise ValueError("BVH has no missing values: q must be finite")
    joints = _joints(body)
    children: dict[str | None, list[_Joint]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint)
    lines = ["HIERARCHY"]

    def write(joint: _Joint, depth: int) -> None:
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if joint.parent is None else 'JOINT'} {joint.segment}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {_format(joint.offset)}")
        lines.append(f"{pad}  CHANNELS {len(joint.channels)} {' '.join(joint.channels)}".rstrip())
        for child in children.get(joint.segment, ()):
            write(child, depth + 1)
        if joint.end is not None:
            lines.extend([f"{pad}  End Site", f"{pad}  {{",
                          f"{pad}    OFFSET {_format(joint.end)}", f"{pad}  }}"])
        lines.append(pad + "}")

    write(joints[0], 0)
    values = np.column_stack([_values(joint, q) for joint in joints])
    lines += ["MOTION", f"Frames: {len(q)}", f"Frame Time: {1.0 / rate_hz:.10g}"]
    lines += [_format(row) for row in values]
    return "\n".join(lines) + "\n"


def conventions(body: BodyModel) -> dict:
    """The conventions of :func:`to_bvh`'s file for ``body`` as JSON-ready data: units, axes,
    composition, and per BVH joint its channels with the MMM coordinates they hold and their
    signs (``euler``: the channels are Euler angles of the listed joints' rotation)."""
    names = (*ROOT_JOINTS, *body.joint_names)
    return {
        "format": "BVH (Biovision Hierarchy)",
        "units": {"offsets": "m", "positions": "m", "rotations": "deg", "time": "s"},
        "up_axis": "z",
        "axes": "MotionDB lab frame: origin and horizontal axes x, y the capture's, z up, "
                "floor z = 0",
        "rest_pose": "every channel 0: the MMM model's zero pose, each joint frame parallel "
                     "to the lab frame (offsets are its bone vectors in lab axes)",
        "composition": "parent-to-joint transform = translation(OFFSET + position channels) "
                       "· R(channel 1) · R(channel 2) · …, rotations about the joint frame's "
                       "own axes in the listed order",
        "root": "pelvis: position (m) and yaw, pitch, roll (deg), R = Rz(yaw)·Ry(pitch)·"
                "Rx(roll), MMM's root rotation",
        "end_sites": "a leaf segment's length along its positive long axis",
        "joints": {
            joint.segment: {
                "channels": list(joint.channels),
                "coordinates": [names[c] for c in joint.columns],
                **({"signs": list(joint.signs)} if joint.signs is not None
                   else {"euler": "intrinsic z-y-x Euler angles of the coordinates' rotation "
                                  "in the rest-aligned frame"}),
            }
            for joint in _joints(body)
        },
    }
