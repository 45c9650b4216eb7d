"""The MMM reference model: definition, scaling and kinematics against independent references."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from motiondb.body.kinematics import (
    build,
    center_of_mass,
    marker_jacobian,
    marker_positions,
    root_rotation,
    segment_poses,
)
from motiondb.body.model import ROOT_JOINTS, load_marker_sets, load_model, scale
from motiondb.errors import ModelError
from motiondb.formats.mmm import read_mmm

MODEL = load_model()

BODY_JOINTS = [
    *("BPx", "BPz", "BPy", "BTx", "BTz", "BTy", "BLNx", "BLNz", "BLNy", "BUNx", "BUNz", "BUNy"),
    *("LEyeX", "LEyeZ", "LSCz", "LSCy", "LSx", "LSz", "LSy", "LEx", "LEz", "LWx", "LWy"),
    *("REyeX", "REyeZ", "RSCz", "RSCy", "RSx", "RSz", "RSy", "REx", "REz", "RWx", "RWy"),
    *("LHx", "LHz", "LHy", "LKx", "LAx", "LAz", "LAy", "LMrot", "LFx"),
    *("RHx", "RHz", "RHy", "RKx", "RAx", "RAz", "RAy", "RMrot", "RFx"),
]


def test_dof_and_joint_names() -> None:
    assert MODEL.dof == 104
    assert len(MODEL.joint_set("body")) == 52
    assert sorted(MODEL.joint_set("body")) == sorted(BODY_JOINTS)
    assert len(MODEL.joint_set("hands")) == 46
    thumb = [n for n in MODEL.joint_names if n.startswith("LeftFingerJoint1")]
    ring = [n for n in MODEL.joint_names if n.startswith("LeftFingerJoint4")]
    index = [n for n in MODEL.joint_names if n.startswith("LeftFingerJoint2")]
    assert (len(thumb), len(index), len(ring)) == (5, 4, 5)
    assert len(set(MODEL.joint_names)) == len(MODEL.joint_names)


@pytest.mark.parametrize(
    ("name", "axis", "limits_deg"),
    [
        ("BPx", (1, 0, 0), (-50, 35)),
        ("BTy", (0, 1, 0), (-20, 20)),
        ("LSx", (1, 0, 0), (-70, 190)),
        ("LEz", (0, 0, 1), (-90, 90)),
        ("LKx", (1, 0, 0), (-130, 0)),
        ("RHy", (0, 1, 0), (-65, 20)),
        ("LMrot", (0, 1, 0), (-15, 15)),
        ("LFx", (1, 0, 0), (-45, 90)),
        ("LeftFingerJoint21x", (0, 1, 0), (-45, 45)),
    ],
)
def test_joint_axes_and_limits(name: str, axis: tuple, limits_deg: tuple) -> None:
    joint = next(j for j in MODEL.joints if j.name == name)
    assert joint.axis == tuple(float(a) for a in axis)
    assert math.degrees(joint.lower) == pytest.approx(limits_deg[0], abs=1e-9)
    assert math.degrees(joint.upper) == pytest.approx(limits_deg[1], abs=1e-9)


def test_rotation_order_of_three_dof_joints() -> None:
    """MMM applies x, then z, then y at the pelvis, torso, neck, hip, ankle and shoulder."""
    for segment, prefix in [
        ("abdomen", "BP"),
        ("l_thigh", "LH"),
        ("r_hindfoot", "RA"),
        ("l_upper_arm", "LS"),
    ]:
        names = [j.name for j in MODEL.segment(segment).joints]
        assert names == [f"{prefix}x", f"{prefix}z", f"{prefix}y"]


def test_mass_fractions_and_segments() -> None:
    assert sum(s.mass for s in MODEL.segments) == pytest.approx(1.0, abs=1e-12)
    assert len(MODEL.segments) == 59
    scalable = [s for s in MODEL.segments if not s.name.endswith("_eye")]
    assert len(scalable) == 57
    assert MODEL.segment("l_thigh").mass == pytest.approx(0.14)


def test_neutral_vertical_chain_adds_up_to_body_height() -> None:
    """Floor → ankle → knee → hip → pelvis → torso → neck → head vertex is the body height."""
    body = scale(MODEL, 1.83, 80.0)
    kin = build(body)
    poses = segment_poses(kin, kin.neutral())
    ankle = poses["l_hindfoot"].translation[2]
    vertex = poses["head"].translation[2] + body.segment("head").length
    assert ankle == pytest.approx(0.039 * 1.83)
    assert vertex == pytest.approx(1.83, abs=1e-12)
    chain = [0.039, 0.246, 0.245, 0.040, 0.060, 0.188, 0.022, 0.030, 0.130]
    assert sum(chain) == pytest.approx(1.0)
    assert poses["head"].translation[2] == pytest.approx(sum(chain[:-1]) * 1.83)


def test_scaling_by_hand_computation() -> None:
    body = scale(MODEL, 1.75, 70.0)
    thigh = body.segment("l_thigh")
    assert body.segment("l_shank").origin == pytest.approx((0, 0, -0.245 * 1.75))
    assert thigh.length == pytest.approx(0.245 * 1.75)
    assert thigh.mass == pytest.approx(0.14 * 70.0)
    assert body.segment("l_upper_arm").length == pytest.approx(0.188 * 1.75)  # 32.9 cm
    ixx, _, izz = thigh.principal_inertia()
    assert ixx == pytest.approx(9.8 * (0.329 * 0.42875) ** 2)
    assert izz == pytest.approx(9.8 * (0.149 * 0.42875) ** 2)
    foot = body.segment("l_hindfoot")  # long axis y: longitudinal radius about y
    assert foot.principal_inertia()[1] == pytest.approx(0.91 * (0.124 * 0.152 * 1.75) ** 2)
    assert sum(s.mass for s in body.segments) == pytest.approx(70.0)


def test_custom_segment_length_overrides() -> None:
    body = scale(MODEL, 1.75, 70.0, {"l_thigh": 0.50})
    assert body.segment("l_thigh").length == pytest.approx(0.50)
    assert body.segment("l_shank").origin[2] == pytest.approx(-0.50)
    assert body.segment("r_shank").origin[2] == pytest.approx(-0.245 * 1.75)
    assert body.segment("l_thigh").com[2] == pytest.approx(-0.1234 * 0.50 / 0.245)
    with pytest.raises(ModelError, match="unknown segments"):
        scale(MODEL, 1.75, 70.0, {"l_tail": 0.2})


def test_centre_of_mass_is_mass_weighted_mean_of_segment_coms() -> None:
    body = scale(MODEL, 1.75, 70.0)
    kin = build(body)
    rng = np.random.default_rng(1)
    q = kin.neutral() + rng.uniform(-0.3, 0.3, kin.nq)
    q = np.clip(q, kin.lower, kin.upper)
    poses = segment_poses(kin, q)
    by_hand = sum(s.mass * poses[s.name].act(np.array(s.com)) for s in body.segments) / 70.0
    assert center_of_mass(kin, q) == pytest.approx(by_hand, abs=1e-12)


def test_marker_jacobian_matches_finite_differences() -> None:
    kin = build(scale(MODEL, 1.7, 65.0), load_marker_sets()["kit"])
    rng = np.random.default_rng(2)
    q = np.clip(kin.neutral() + rng.uniform(-0.4, 0.4, kin.nq), kin.lower, kin.upper)
    jac = marker_jacobian(kin, q)
    eps = 1e-7
    numeric = np.empty_like(jac)
    for i in range(kin.nq):
        dq = np.zeros(kin.nq)
        dq[i] = eps
        numeric[:, i] = (marker_positions(kin, q + dq) - marker_positions(kin, q - dq)).ravel()
    assert jac == pytest.approx(numeric / (2 * eps), abs=1e-6)


def test_root_rotation_convention() -> None:
    kin = build(scale(MODEL, 1.7, 65.0))
    q = kin.neutral()
    q[3:6] = (0.3, -0.2, 0.1)  # yaw, pitch, roll
    pelvis = segment_poses(kin, q)["pelvis"]
    rz = np.array(
        [[math.cos(0.3), -math.sin(0.3), 0], [math.sin(0.3), math.cos(0.3), 0], [0, 0, 1]]
    )
    ry = np.array(
        [[math.cos(-0.2), 0, math.sin(-0.2)], [0, 1, 0], [-math.sin(-0.2), 0, math.cos(-0.2)]]
    )
    rx = np.array(
        [[1, 0, 0], [0, math.cos(0.1), -math.sin(0.1)], [0, math.sin(0.1), math.cos(0.1)]]
    )
    assert pelvis.rotation == pytest.approx(rz @ ry @ rx, abs=1e-12)
    assert root_rotation(0.3, -0.2, 0.1) == pytest.approx(rz @ ry @ rx, abs=1e-12)
    assert kin.coordinate_names[:6] == ROOT_JOINTS


# --- Independent reference: forward kinematics of the MMMTools Simox model file itself --------


def _simox_neutral_markers(path: Path) -> dict[str, np.ndarray]:
    """Marker positions (m, at 1 m height) of the MMMTools model at zero joint angles."""
    root = ET.parse(path).getroot()
    nodes = {n.get("name"): n for n in root.findall("RobotNode")}
    children = {name: [c.get("name") for c in n.findall("Child")] for name, n in nodes.items()}

    def matrix(element: ET.Element | None) -> np.ndarray:
        if element is None:
            return np.eye(4)
        rows = [element.find(f"row{i}") for i in range(1, 5)]
        return np.array([[float(r.get(f"c{j}")) for j in range(1, 5)] for r in rows])

    markers: dict[str, np.ndarray] = {}

    def walk(name: str, parent: np.ndarray) -> None:
        node = nodes[name]
        world = parent @ matrix(node.find("Transform/Matrix4x4"))
        for sensor in node.findall("Sensor"):
            offset = matrix(sensor.find("Transform/Matrix4x4"))
            markers[sensor.get("name").removeprefix("MARKER_")] = (world @ offset)[:3, 3] / 1000
        for child in children[name]:
            walk(child, world)

    walk(root.get("RootNode"), np.eye(4))
    return markers


def test_neutral_kit_markers_match_mmmtools_model(shared_data: Path) -> None:
    reference = _simox_neutral_markers(shared_data / "mmm/model/mmm_reference_model.simox.xml")
    kin = build(MODEL, load_marker_sets()["kit"])
    q = np.zeros(kin.nq)  # root at the origin, as in the Simox file
    ours = dict(zip(kin.marker_names, marker_positions(kin, q), strict=True))
    assert set(ours) == set(reference)
    worst = max(float(np.linalg.norm(ours[n] - reference[n])) for n in ours)
    assert worst < 1e-3


def _kit_fit_errors(motion, body_model, markers) -> np.ndarray:
    kin = build(body_model, markers)
    index = {n: i for i, n in enumerate(kin.coordinate_names)}
    observed = {n: i for i, n in enumerate(motion.marker_names)}
    errors = []
    data = kin.new_data()
    for t in range(len(motion.pose_times_s)):
        q = np.zeros(kin.nq)
        q[:3] = motion.root_position_m[t]
        roll, pitch, yaw = motion.root_rpy_rad[t]  # MMM stores roll-pitch-yaw
        q[3:6] = (yaw, pitch, roll)
        for name, value in zip(motion.joint_names, motion.joint_angles_rad[t], strict=True):
            q[index[name]] = value
        predicted = marker_positions(kin, q, data)
        for i, name in enumerate(kin.marker_names):
            errors.append(np.linalg.norm(predicted[i] - motion.markers_m[t, observed[name]]))
    errors = np.array(errors)
    return errors[np.isfinite(errors)]


@pytest.mark.parametrize(
    "stem",
    ["Cut_files_motions_3021_Cut1_c_0_05cm_03", "Pour_files_motions_2967_Pour1_cs_ms_0_20l_04"],
)
def test_kinematic_equivalence_with_mmmtools_fit(shared_data: Path, stem: str) -> None:
    """FK of MMMTools' own fitted angles reproduces the observed KIT markers.

    The residual is MMMTools' fit error (the seed paper reports about 34 mm on average); a wrong
    axis order or root convention gives errors an order of magnitude larger.
    """
    motions = read_mmm(shared_data / f"mmm/kit-bimanual/{stem}.xml")
    subject = next(m for m in motions if m.name.startswith("true_") and m.joint_names)
    body = scale(MODEL, subject.height_m, subject.mass_kg)
    markers = load_marker_sets()["kit"]
    errors = _kit_fit_errors(subject, body, markers)
    assert errors.size > 0.9 * 53 * len(subject.pose_times_s)
    assert 0.020 < np.median(errors) < 0.045

    swapped = subject.__class__(
        **{**subject.__dict__, "root_rpy_rad": subject.root_rpy_rad[:, ::-1]}
    )
    assert np.median(_kit_fit_errors(swapped, body, markers)) > 0.2
