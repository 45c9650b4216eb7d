"""The MMM model export (Simox robot XML, motiondb.formats.simox) read back by an independent
reader: its markers and centre of mass follow MotionDB's forward kinematics, its masses and
limits are the model's, and the unscaled export has the joints of the MMMTools reference model."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from motiondb import cli
from motiondb.body.kinematics import build, center_of_mass, marker_positions
from motiondb.body.model import BodyModel, MarkerSet, load_marker_sets, load_model, scale
from motiondb.formats.simox import to_simox
from motiondb.recon.calibration import calibrated_model

KIT = load_marker_sets()["kit"]
TOLERANCE_M = 1e-6
POSES = 8


def _calibrated() -> tuple[BodyModel, MarkerSet]:
    """A calibrated model: every segment rescaled on its own, every marker moved."""
    rng = np.random.default_rng(11)
    body = scale(load_model(), 1.64, 58.0)
    scales = {s.name: float(rng.uniform(0.88, 1.12)) for s in body.segments}
    offsets = {m.name: tuple(rng.normal(0.0, 0.01, 3).tolist()) for m in KIT.markers}
    return calibrated_model(body, KIT, scales, offsets)


MODELS = {"scaled": (scale(load_model(), 1.83, 81.0), KIT), "calibrated": _calibrated()}


# --- an independent reader: ElementTree, 4x4 transforms composed along the chain ---------------


def _local(element: ET.Element) -> np.ndarray:
    """An element's <Transform> as a 4x4 matrix in metres (identity without one)."""
    matrix = element.find("Transform/Matrix4x4")
    if matrix is None:
        return np.eye(4)
    assert matrix.get("units") == "mm"
    out = np.array([[float(matrix.find(f"row{i}").get(f"c{k}")) for k in range(1, 5)]
                    for i in range(1, 5)])
    out[:3, 3] /= 1000.0
    return out


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return out


def _axis(joint: ET.Element) -> np.ndarray:
    axis = joint.find("axis")
    return np.array([float(axis.get(c)) for c in "xyz"])


def _limits(joint: ET.Element) -> tuple[float, float]:
    limits = joint.find("limits")
    assert limits.get("units") == "radian"
    return float(limits.get("lo")), float(limits.get("hi"))


def _revolute(robot: ET.Element) -> dict[str, ET.Element]:
    """The <Joint type='revolute'> elements by node name."""
    return {n.get("name"): n.find("Joint") for n in robot.iter("RobotNode")
            if n.find("Joint") is not None and n.find("Joint").get("type") == "revolute"}


def _world(robot: ET.Element, angles: dict[str, float], root: np.ndarray) -> dict[str, np.ndarray]:
    """World pose (4x4, m) of every node: the root pose, then along the <Child> links each node's
    transform followed by its revolute joint's rotation (angles by node name, default 0; other
    joint types stay at their zero)."""
    nodes = {n.get("name"): n for n in robot.iter("RobotNode")}
    poses: dict[str, np.ndarray] = {}
    stack = [(robot.get("RootNode"), root)]
    while stack:
        name, parent = stack.pop()
        node = nodes[name]
        pose = parent @ _local(node)
        joint = node.find("Joint")
        if joint is not None and joint.get("type") == "revolute":
            pose = pose @ _rotation(_axis(joint), angles.get(name, 0.0))
        poses[name] = pose
        stack += [(child.get("name"), pose) for child in node.findall("Child")]
    assert len(poses) == len(nodes)  # one tree: every node reached once
    return poses


def _sensors(robot: ET.Element, poses: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """World position (m) of every position sensor, by name."""
    return {s.get("name"): (poses[n.get("name")] @ _local(s))[:3, 3]
            for n in robot.iter("RobotNode") for s in n.findall("Sensor")
            if s.get("type") == "position"}


def _root(q: np.ndarray) -> np.ndarray:
    """MMM's root pose: RootPosition, then R = Rz(yaw)·Ry(pitch)·Rx(roll)."""
    pose = (_rotation(np.array([0.0, 0.0, 1.0]), q[3]) @ _rotation(np.array([0.0, 1.0, 0.0]), q[4])
            @ _rotation(np.array([1.0, 0.0, 0.0]), q[5]))
    pose[:3, 3] = q[:3]
    return pose


# --- the export against MotionDB's own model -------------------------------------------------


@pytest.mark.parametrize("kind", list(MODELS))
def test_markers_and_com_follow_forward_kinematics(kind: str) -> None:
    body, markers = MODELS[kind]
    if kind == "calibrated":  # segments scaled on their own, markers off the scaled placement
        uniform = scale(load_model(), body.height, body.mass)
        assert any(abs(s.length / u.length - 1) > 0.05
                   for s, u in zip(body.segments, uniform.segments, strict=True))
        assert any(m.offset != k.offset for m, k in zip(markers.markers, KIT.markers, strict=True))
    robot = ET.fromstring(to_simox(body, markers))
    kin = build(body, markers)
    index = {name: i for i, name in enumerate(kin.coordinate_names)}
    rng = np.random.default_rng(5)
    lower, upper = kin.lower, kin.upper
    lower[:3], upper[:3] = -2.0, 2.0
    worst = worst_com = 0.0
    for _ in range(POSES):
        q = rng.uniform(lower, upper)
        angles = {name: q[index[name.removesuffix("_joint")]] for name in _revolute(robot)}
        poses = _world(robot, angles, _root(q))
        sensors = _sensors(robot, poses)
        read = np.array([sensors[f"MARKER_{name}"] for name in kin.marker_names])
        assert len(sensors) == len(kin.marker_names)
        worst = max(worst, float(np.abs(read - marker_positions(kin, q)).max()))
        weighted, total = np.zeros(3), 0.0
        for node in robot.iter("RobotNode"):
            physics = node.find("Physics")
            if physics is not None:
                mass = float(physics.find("Mass").get("value"))
                com = physics.find("CoM")
                local = np.array([float(com.get(c)) / 1000.0 for c in "xyz"] + [1.0])
                weighted += mass * (poses[node.get("name")] @ local)[:3]
                total += mass
        worst_com = max(worst_com, float(np.abs(weighted / total - center_of_mass(kin, q)).max()))
    print(f"{kind}: largest marker difference {worst:.2e} m, CoM {worst_com:.2e} m "
          f"over {POSES} poses")
    assert worst < TOLERANCE_M and worst_com < TOLERANCE_M


@pytest.mark.parametrize("kind", list(MODELS))
def test_masses_inertia_and_limits_are_the_models(kind: str) -> None:
    body, markers = MODELS[kind]
    robot = ET.fromstring(to_simox(body, markers))
    nodes = {n.get("name"): n for n in robot.iter("RobotNode")}
    masses = [float(m.get("value")) for m in robot.iter("Mass")]
    assert {m.get("unit") for m in robot.iter("Mass")} == {"kg"}
    assert sum(masses) == pytest.approx(body.mass, rel=1e-12)
    for segment in body.segments:
        physics = nodes[segment.name].find("Physics")
        assert (physics is not None) == (segment.mass > 0), segment.name
        if physics is not None:
            matrix = [[float(physics.find(f"InertiaMatrix/row{i}").get(f"c{k}"))
                       for k in range(1, 4)] for i in range(1, 4)]
            assert np.array_equal(matrix, np.diag(segment.principal_inertia()))
    joints = _revolute(robot)
    assert len(joints) == len(body.joints)
    for joint in body.joints:
        element = joints[f"{joint.name}_joint"]
        assert tuple(_axis(element)) == joint.axis
        assert _limits(element) == (joint.lower, joint.upper)
    sets = {s.get("name"): [n.get("name") for n in s.findall("Node")]
            for s in robot.iter("RobotNodeSet")}
    assert sets == {name: [f"{j}_joint" for j in joints] for name, joints in
                    body.joint_sets.items()}


def test_export_is_deterministic_and_the_cli_writes_it(tmp_path: Path) -> None:
    body, markers = MODELS["scaled"]
    assert to_simox(body, markers) == to_simox(body, markers)
    out = tmp_path / "mmm.xml"
    assert cli.main(["model", "export", "--format", "mmm", "--height", "1.83", "--mass", "81",
                     "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == to_simox(body, markers)


def test_unscaled_export_has_the_joints_of_the_mmmtools_reference(shared_data: Path) -> None:
    """The export at 1 m and 1 kg against MMMTools' model (figures in mm at 1 m height).

    What differs, by design (config/model/mmm.yaml): the reference's root is a locked revolute
    ``root_joint`` (limits [0, 0]), ours the pelvis segment's node without a joint; LSCx and RSCx
    (locked, [0, 0]) are the reference's only, the eye joints (LEyeX, LEyeZ, REyeX, REyeZ) and
    the thumb MCP abduction (LeftFingerJoint12x, RightFingerJoint12x) ours only. Segment nodes
    are named differently (the reference's ``BTSegment_joint`` etc. are prismatic nodes at the
    segment's distal joint, ours are fixed nodes named after our segments at its proximal
    joint), so the physics sit on other nodes. The reference's limits have 6 significant digits.
    Every other revolute joint has the same name, axis and limits, and at the neutral pose every
    marker is where the reference puts it (to the reference's rounding)."""
    path = shared_data / "mmm" / "model" / "mmm_reference_model.simox.xml"
    if not path.is_file():
        pytest.skip(f"MMMTools reference model not found at {path}")
    reference = ET.parse(path).getroot()
    ours = ET.fromstring(to_simox(scale(load_model(), 1.0, 1.0), KIT))
    theirs, mine = _revolute(reference), _revolute(ours)
    assert set(theirs) - set(mine) == {"root_joint", "LSCx_joint", "RSCx_joint"}
    assert set(mine) - set(theirs) == {"LEyeX_joint", "LEyeZ_joint", "REyeX_joint",
                                       "REyeZ_joint", "LeftFingerJoint12x_joint",
                                       "RightFingerJoint12x_joint"}
    assert all(_limits(theirs[n]) == (0.0, 0.0) for n in ("root_joint", "LSCx_joint",
                                                          "RSCx_joint"))
    for name in sorted(set(mine) & set(theirs)):
        assert np.array_equal(_axis(mine[name]), _axis(theirs[name])), name
        assert tuple(float(f"{v:.6g}") for v in _limits(mine[name])) == _limits(theirs[name]), \
            name
    neutral = _sensors(reference, _world(reference, {}, np.eye(4)))
    placed = _sensors(ours, _world(ours, {}, np.eye(4)))
    assert set(placed) == set(neutral)
    worst = max(float(np.linalg.norm(placed[n] - neutral[n])) for n in placed)
    print(f"neutral marker positions: largest difference to the reference {worst * 1e3:.4f} mm")
    assert worst < 2e-6  # m at 1 m height (0.002 mm): the reference's 6 significant digits
