"""Kinematics of a (scaled) MMM body model through pinocchio.

:func:`build` turns a :class:`~motiondb.body.model.BodyModel` (and optionally a marker set) into a
pinocchio model whose configuration ``q`` has one entry per DoF (104 for the MMM model):
``q[0:3]`` root position (m), ``q[3:6]`` root yaw, pitch, roll (rad; R = Rz·Ry·Rx), then the
rotational joints in the order of :attr:`BodyModel.joint_names`. Segments are pinocchio bodies
(with a BODY frame of the segment's name); markers are OP_FRAMEs.

The model is immutable; pinocchio ``Data`` is scratch memory: pass one to avoid reallocation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from motiondb.body.model import GRAVITY, ROOT_JOINTS, BodyModel, MarkerSet

_UNIT_JOINTS = {
    (1.0, 0.0, 0.0): pin.JointModelRX,
    (0.0, 1.0, 0.0): pin.JointModelRY,
    (0.0, 0.0, 1.0): pin.JointModelRZ,
}
_ROOT_TRANSLATION_LIMIT_M = 100.0
_ROOT_ROTATION_LIMIT_RAD = 2.0 * np.pi


@dataclass(frozen=True)
class Kinematics:
    """A pinocchio model of a body model, with the frame ids of its markers and segments."""

    body: BodyModel
    model: pin.Model
    coordinate_names: tuple[str, ...]
    marker_names: tuple[str, ...]
    marker_frames: tuple[int, ...]
    segment_frames: dict[str, int]
    marker_weights: tuple[float, ...] = ()
    """The markers' weights in the IK (Marker.weight), in marker order."""

    @property
    def nq(self) -> int:
        """Number of configuration coordinates (= DoF)."""
        return self.model.nq

    def new_data(self) -> pin.Data:
        """Fresh scratch data for this model."""
        return self.model.createData()

    def neutral(self) -> np.ndarray:
        """Neutral pose: all joint angles zero, standing with the soles on z = 0."""
        q = np.zeros(self.nq)
        q[2] = self.body.floor_to_root * self.body.height
        return q

    @property
    def lower(self) -> np.ndarray:
        """Lower box limits of q."""
        return np.asarray(self.model.lowerPositionLimit).copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper box limits of q."""
        return np.asarray(self.model.upperPositionLimit).copy()


def _revolute(axis: tuple[float, float, float]) -> pin.JointModel:
    maker = _UNIT_JOINTS.get(tuple(float(a) for a in axis))
    return maker() if maker else pin.JointModelRevoluteUnaligned(*axis)


def build(body: BodyModel, markers: MarkerSet | None = None) -> Kinematics:
    """Build the pinocchio model of ``body`` (a scaled or the normalised model)."""
    model = pin.Model()
    model.name = body.name
    model.gravity = pin.Motion(np.array([0.0, 0.0, -GRAVITY]), np.zeros(3))
    limits: list[tuple[float, float]] = []
    joint_frames: dict[int, int] = {}

    def add(
        parent: int, joint: pin.JointModel, placement: pin.SE3, name: str, lo: float, hi: float
    ) -> int:
        limits.append((lo, hi))
        joint_id = model.addJoint(parent, joint, placement, name)
        joint_frames[joint_id] = model.addJointFrame(joint_id)
        return joint_id

    parent = 0
    t = _ROOT_TRANSLATION_LIMIT_M
    r = _ROOT_ROTATION_LIMIT_RAD
    root_models = (
        pin.JointModelPX(),
        pin.JointModelPY(),
        pin.JointModelPZ(),
        pin.JointModelRZ(),
        pin.JointModelRY(),
        pin.JointModelRX(),
    )
    for name, joint_model, bound in zip(ROOT_JOINTS, root_models, (t, t, t, r, r, r), strict=True):
        parent = add(parent, joint_model, pin.SE3.Identity(), name, -bound, bound)

    last_joint: dict[str, int] = {}
    segment_frames: dict[str, int] = {}
    for segment in body.segments:
        joint_id = parent if segment.parent is None else last_joint[segment.parent]
        placement = pin.SE3(np.array(segment.rotation), np.array(segment.origin))
        for joint in segment.joints:
            joint_id = add(
                joint_id, _revolute(joint.axis), placement, joint.name, joint.lower, joint.upper
            )
            placement = pin.SE3.Identity()
        inertia = pin.Inertia(
            segment.mass, np.array(segment.com), np.diag(segment.principal_inertia())
        )
        model.appendBodyToJoint(joint_id, inertia, pin.SE3.Identity())
        segment_frames[segment.name] = model.addBodyFrame(
            segment.name, joint_id, pin.SE3.Identity(), joint_frames[joint_id]
        )
        last_joint[segment.name] = joint_id

    lower, upper = np.array(limits).T
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper

    marker_names: list[str] = []
    marker_frames: list[int] = []
    for marker in markers.markers if markers else ():
        frame = pin.Frame(
            marker.name,
            last_joint[marker.segment],
            segment_frames[marker.segment],
            pin.SE3(np.eye(3), body.marker_offset(marker)),
            pin.FrameType.OP_FRAME,
        )
        marker_frames.append(model.addFrame(frame))
        marker_names.append(marker.name)

    names = tuple(model.names[1:])
    return Kinematics(body, model, names, tuple(marker_names), tuple(marker_frames), segment_frames,
                      tuple(m.weight for m in markers.markers) if markers else ())


def marker_positions(kin: Kinematics, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """World positions (n_markers, 3) in metres of the model's markers at configuration ``q``."""
    data = data or kin.new_data()
    pin.forwardKinematics(kin.model, data, q)
    return np.array(
        [pin.updateFramePlacement(kin.model, data, f).translation for f in kin.marker_frames]
    )


def segment_origins(kin: Kinematics, q: np.ndarray, segments: Sequence[str],
                    data: pin.Data | None = None) -> np.ndarray:
    """World positions (n, len(segments), 3) in metres of the ``segments``' origins (their
    joint centres) for each configuration of ``q`` (n, nq); NaN rows where ``q`` is not."""
    data = data or kin.new_data()
    joints = [kin.model.frames[kin.segment_frames[s]].parentJoint for s in segments]
    out = np.full((len(q), len(segments), 3), np.nan)
    for k, row in enumerate(q):
        if np.isfinite(row).all():
            pin.forwardKinematics(kin.model, data, row)
            out[k] = [data.oMi[j].translation for j in joints]
    return out


def marker_jacobian(kin: Kinematics, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """Stacked world-frame position Jacobians (3·n_markers, nq) of the markers at ``q``.

    Every coordinate is a 1-DoF joint, so d(marker)/dq is exactly the translational part of the
    LOCAL_WORLD_ALIGNED frame Jacobian.
    """
    data = data or kin.new_data()
    pin.computeJointJacobians(kin.model, data, q)
    pin.updateFramePlacements(kin.model, data)
    rows = [
        pin.getFrameJacobian(kin.model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        for f in kin.marker_frames
    ]
    return np.vstack(rows)


def segment_poses(
    kin: Kinematics, q: np.ndarray, data: pin.Data | None = None
) -> dict[str, pin.SE3]:
    """World pose of every segment frame at ``q``."""
    data = data or kin.new_data()
    pin.forwardKinematics(kin.model, data, q)
    return {
        name: pin.updateFramePlacement(kin.model, data, f).copy()
        for name, f in kin.segment_frames.items()
    }


def center_of_mass(kin: Kinematics, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """Whole-body centre of mass (m) at ``q``."""
    data = data or kin.new_data()
    return np.asarray(pin.centerOfMass(kin.model, data, q)).copy()


def root_rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll), the MMM root rotation convention."""
    return pin.rpy.rpyToMatrix(roll, pitch, yaw)
