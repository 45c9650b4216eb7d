"""MMM XML reader and writers: real MMM 2.0 and legacy files, exact round trips, determinism,
the written element structure and errors that name the file."""

from __future__ import annotations

import doctest
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import fields, replace
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from motiondb.errors import InputError
from motiondb.formats import mmm
from motiondb.formats.mmm import MMMMotion, mmm_to_string, parse_mmm, read_mmm, write_mmm

CUT = "kit-bimanual/Cut_files_motions_3021_Cut1_c_0_05cm_03.xml"
POUR = "kit-bimanual/Pour_files_motions_2967_Pour1_cs_ms_0_20l_04.xml"
KITML = "motions/kitml_00001_mmm.xml"
COM_ANGMOM = "motions/legacy_with_com_angmom_mmm.xml"

# file, subject, frames, height m, mass kg, hand length, objects with markers
BIMANUAL = [
    (CUT, "true_1723", 107, 1.68, 62.0, 18.0, ("cucumber_attachment", "cutting_board_small")),
    (POUR, "true_1480", 78, 1.79, 78.0, 18.9, ("cup_small", "milk_small")),
]
# file, motion name, frames, joints, height m, mass kg, model file
LEGACY = [
    (KITML, "subject_id_4", 378, 44, 1.82, 100.0, "mmm.xml"),
    (COM_ANGMOM, "subject_id_314", 265, 40, 1.67, 100.0, "model/mmm.xml"),
]
ARRAYS = [f.name for f in fields(MMMMotion) if f.type == "np.ndarray"]


def assert_same(a: MMMMotion, b: MMMMotion) -> None:
    """Every field equal; arrays with the same shape and exactly equal floats (NaN = NaN)."""
    for f in fields(MMMMotion):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape, (a.name, f.name, x.shape, y.shape)
            assert np.array_equal(x, y, equal_nan=True), (a.name, f.name)
            same_zero_sign = np.signbit(x) == np.signbit(y)
            assert same_zero_sign[~np.isnan(x)].all(), (a.name, f.name)
        else:
            assert x == y, (a.name, f.name, x, y)


def round_trip(tmp_path: Path, motions: list[MMMMotion], version: str) -> list[MMMMotion]:
    path = tmp_path / f"round_trip_{version}.xml"
    write_mmm(path, motions, version=version)
    return read_mmm(path)


def raw_numbers(text: str | None) -> list[str]:
    return (text or "").split()


def mm_to_m(token: str) -> float:
    """The file's decimal millimetres / 1000, exactly, then rounded once."""
    return float(Decimal(token) / 1000)


# --------------------------------------------------------------------------- reading real files


@pytest.mark.parametrize(
    ("rel", "subject", "frames", "height", "mass", "hand", "objects"), BIMANUAL
)
def test_reads_kit_bimanual(
    shared_data: Path,
    rel: str,
    subject: str,
    frames: int,
    height: float,
    mass: float,
    hand: float,
    objects: tuple[str, ...],
) -> None:
    path = shared_data / "mmm" / rel
    motions = read_mmm(path)
    by_name = {m.name: m for m in motions}
    assert len(by_name) == len(motions)
    assert {n.removeprefix("true_") for n in by_name if n.startswith("true_")} >= {
        subject.removeprefix("true_"),
        *objects,
        "kitchen_sideboard",
    }
    m = by_name[subject]
    assert m.model_path.endswith("Model/Winter/mmm.xml")
    assert (m.height_m, m.mass_kg) == (height, mass)
    assert m.processor == {"Height": height, "Mass": mass, "HandLength": hand}
    assert (m.motion_type, m.synchronized, m.processor_type) == ("object", True, "Winter")

    assert m.pose_times_s.shape == m.joint_times_s.shape == m.marker_times_s.shape == (frames,)
    assert m.pose_times_s[0] == 0.0
    np.testing.assert_allclose(np.diff(m.pose_times_s), 0.1, atol=1e-9)
    np.testing.assert_array_equal(m.joint_times_s, m.pose_times_s)
    assert m.root_position_m.shape == m.root_rpy_rad.shape == (frames, 3)

    assert m.kinematic_sensors == (44, 19, 19)
    assert len(m.joint_names) == 82 and m.joint_angles_rad.shape == (frames, 82)
    assert m.joint_names[:4] == ("BLNx", "BLNy", "BLNz", "BPx")
    assert m.joint_names[44] == "LeftFingerJoint11z" and m.joint_names[63] == "RightFingerJoint11z"
    assert not any(n.endswith("_joint") for n in m.joint_names)

    assert len(m.marker_names) == 53 and m.markers_m.shape == (frames, 53, 3)
    assert {"C7", "CLAV", "STRN", "T10", "LASI", "RWTS"} <= set(m.marker_names)
    assert m.joint_velocities_rad_s.shape == (0, 82) and m.com_m.shape == (0, 3)

    # the same figures straight from the XML text
    root = ET.parse(path).getroot()
    xml_motion = next(e for e in root.findall("Motion") if e.get("name") == subject)
    pose = xml_motion.find("Sensors/Sensor[@type='ModelPose']/Data/Measurement")
    first = raw_numbers(pose.findtext("RootPosition"))
    assert m.root_position_m[0].tolist() == [mm_to_m(v) for v in first]
    np.testing.assert_allclose(m.root_position_m[0], [float(v) / 1000 for v in first], rtol=1e-15)
    assert m.root_rpy_rad[0].tolist() == [
        float(v) for v in raw_numbers(pose.findtext("RootRotation"))
    ]
    kin = xml_motion.find("Sensors/Sensor[@type='Kinematic']/Data/Measurement")
    joints = raw_numbers(kin.findtext("JointPosition"))
    assert m.joint_angles_rad[0, :44].tolist() == [float(v) for v in joints]
    marker = xml_motion.find("Sensors/Sensor[@type='MoCapMarker']/Data/Measurement/MarkerPosition")
    i = m.marker_names.index(marker.get("name"))
    assert m.markers_m[0, i].tolist() == [mm_to_m(v) for v in raw_numbers(marker.text)]

    for name in objects:
        obj = by_name[f"true_{name}"]
        assert obj.joint_names == () and obj.height_m is None and obj.processor == {}
        assert obj.marker_names and obj.markers_m.shape == (frames, len(obj.marker_names), 3)
    sideboard = by_name["true_kitchen_sideboard"]
    assert sideboard.synchronized is None  # the file has no synchronized attribute
    assert sideboard.marker_names == () and sideboard.marker_times_s.shape == (0,)
    assert sideboard.pose_times_s.shape == (frames,)


@pytest.mark.parametrize(("rel", "name", "frames", "joints", "height", "mass", "model"), LEGACY)
def test_reads_legacy(
    shared_data: Path,
    rel: str,
    name: str,
    frames: int,
    joints: int,
    height: float,
    mass: float,
    model: str,
) -> None:
    path = shared_data / "mmm" / rel
    (m,) = read_mmm(path)
    assert (m.name, m.model_path, m.height_m, m.mass_kg) == (name, model, height, mass)
    assert m.processor == {"Height": height, "Mass": mass}
    assert m.pose_times_s.shape == (frames,) and m.pose_times_s[0] == 0.0
    np.testing.assert_allclose(np.diff(m.pose_times_s), 0.01, atol=1e-9)  # 100 Hz
    np.testing.assert_array_equal(m.joint_times_s, m.pose_times_s)
    assert len(m.joint_names) == joints and m.joint_names[0] == "BLNx"
    assert m.joint_angles_rad.shape == (frames, joints)
    assert m.joint_velocities_rad_s.shape == m.joint_accelerations_rad_s2.shape == (frames, joints)
    assert not m.joint_velocities_rad_s.any() and not m.joint_accelerations_rad_s2.any()
    assert m.marker_names == () and m.markers_m.shape == (0, 0, 3)

    frame = ET.parse(path).getroot().find("Motion/MotionFrames/MotionFrame")
    first = raw_numbers(frame.findtext("RootPosition"))
    assert m.root_position_m[0].tolist() == [mm_to_m(v) for v in first]
    np.testing.assert_allclose(m.root_position_m[0], [float(v) / 1000 for v in first], rtol=1e-15)
    assert m.joint_angles_rad[0].tolist() == [
        float(v) for v in raw_numbers(frame.findtext("JointPosition"))
    ]


def test_legacy_com_and_angular_momentum(shared_data: Path) -> None:
    """``<CoM>`` (mm in the file, m here) and ``<AngularMomentum>`` (copied as stored)."""
    (m,) = read_mmm(shared_data / "mmm" / COM_ANGMOM)
    assert m.com_m.shape == m.angular_momentum.shape == (265, 3)
    assert m.com_m[0].tolist() == [1.03054, 1.22685, 0.877405]
    assert m.angular_momentum[0].tolist() == [-5469.02, -1892.24, -1348.96]
    assert m.angular_momentum[-1].tolist() == [813.257, 426.388, -345.92]
    assert m.pose_times_s[-1] == 2.64
    # the CoM stays near the pelvis root: the units agree with RootPosition's
    assert np.linalg.norm(m.com_m - m.root_position_m, axis=1).max() < 0.2
    assert np.isfinite(m.com_m).all() and np.isfinite(m.angular_momentum).all()

    (plain,) = read_mmm(shared_data / "mmm" / KITML)
    assert plain.com_m.shape == plain.angular_momentum.shape == (0, 3)


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("rel", [CUT, POUR])
def test_round_trip_mmm2_real(shared_data: Path, tmp_path: Path, rel: str) -> None:
    motions = read_mmm(shared_data / "mmm" / rel)
    back = round_trip(tmp_path, motions, "2.0")
    assert [m.name for m in back] == [m.name for m in motions]
    for a, b in zip(motions, back, strict=True):
        assert_same(a, b)


@pytest.mark.parametrize("rel", [KITML, COM_ANGMOM])
def test_round_trip_legacy_real(shared_data: Path, tmp_path: Path, rel: str) -> None:
    motions = read_mmm(shared_data / "mmm" / rel)
    back = round_trip(tmp_path, motions, "legacy")
    assert len(back) == len(motions) == 1
    assert_same(motions[0], back[0])


@pytest.mark.parametrize(("rel", "version"), [(CUT, "2.0"), (KITML, "legacy")])
def test_writes_real_numbers_as_the_file_has_them(
    shared_data: Path, tmp_path: Path, rel: str, version: str
) -> None:
    """m → mm gives back the file's own decimals: the numbers of every line match the original."""
    original = shared_data / "mmm" / rel
    path = tmp_path / "copy.xml"
    write_mmm(path, read_mmm(original), version=version)

    def numbers(p: Path) -> list[tuple[str, list[str]]]:
        """Every numeric element text, each number in float64's shortest form."""
        return [
            (e.tag, [repr(float(v)) for v in e.text.split()])
            for e in ET.parse(p).iter()
            if e.text and e.text.strip() and e.tag != "File"
        ]

    assert numbers(path) == numbers(original)


def test_round_trip_converts_between_formats(shared_data: Path, tmp_path: Path) -> None:
    subject = next(m for m in read_mmm(shared_data / "mmm" / CUT) if m.name == "true_1723")
    (legacy,) = round_trip(tmp_path, [subject], "legacy")
    for key in ("pose_times_s", "root_position_m", "root_rpy_rad", "joint_angles_rad"):
        np.testing.assert_array_equal(getattr(legacy, key), getattr(subject, key))
    assert legacy.joint_names == subject.joint_names and legacy.processor == subject.processor
    assert legacy.marker_names == ()  # the legacy format has no markers
    assert not legacy.joint_velocities_rad_s.any()  # written as zeros, as MMMTools does

    (kit,) = read_mmm(shared_data / "mmm" / COM_ANGMOM)
    (v2,) = round_trip(tmp_path, [kit], "2.0")
    for key in ("pose_times_s", "root_position_m", "root_rpy_rad", "joint_angles_rad"):
        np.testing.assert_array_equal(getattr(v2, key), getattr(kit, key))
    assert kit.kinematic_sensors == v2.kinematic_sensors == (40,) and v2.com_m.shape == (0, 3)


AWKWARD_M = [1.0, 0.5, -0.0, 1e-20, 123456.789, 1.9999999999999998, 0.1 + 0.2, 5e-324, 1.7e300]


def synthetic(n: int = 6, seed: int = 7) -> MMMMotion:
    """A motion with random float64s, awkward values, unsorted markers and NaN gaps."""
    rng = np.random.default_rng(seed)
    times = np.arange(n) / 120.0
    position = rng.normal(0.0, 1.5, (n, 3))
    position[0] = AWKWARD_M[:3]
    position[1] = AWKWARD_M[3:6]
    position[2] = AWKWARD_M[6:]
    markers = rng.normal(0.0, 1.0, (n, 4, 3)) * 10.0 ** rng.integers(-3, 4, (n, 4, 1))
    markers[0, 0] = np.nan  # Z_first missing in the first frame: its place must survive
    markers[2, 1:3] = np.nan
    markers[3] = np.nan  # a frame without markers
    return MMMMotion.create(
        "true_synthetic & <co>",
        times_s=times,
        root_position_m=position,
        root_rpy_rad=rng.uniform(-np.pi, np.pi, (n, 3)),
        joint_names=["BPx", "BPy", "LeftFingerJoint11z", "RWx"],
        joint_angles_rad=rng.normal(0.0, 1.0, (n, 4)),
        kinematic_sensors=(2, 1, 1),
        marker_names=["Z_first", "C7", "A_last", "M\"quote'"],
        markers_m=markers,
        model_path="../model/mmm.xml",
        height_m=1.7300000000000002,
        mass_kg=71.3,
        processor={"HandLength": 18.9},
    )


def test_naive_unit_conversion_would_not_be_exact() -> None:
    """Why the writer shifts decimals: x·1000 written with repr and read ·1e-3 loses bits."""
    rng = np.random.default_rng(0)
    values = rng.uniform(-2.0, 2.0, 2000)
    naive = np.array([float(repr(v * 1000.0)) * 1e-3 for v in values.tolist()])
    assert (naive != values).sum() > 10
    exact = np.array([mmm._mm_to_m(mmm.format_mm(v)) for v in values.tolist()])
    np.testing.assert_array_equal(exact, values)


def test_millimetres_are_the_exact_decimal_shift() -> None:
    """The text shift of the writer equals Decimal's exact shift of the shortest decimal, over
    magnitudes from 1e-12 m to 1e19 m, signed zeros and non-finite values."""
    rng = np.random.default_rng(1)
    values = [*rng.normal(0.0, 1.0, 5000),
              *(rng.normal(0.0, 1.0, 5000) * 10.0 ** rng.integers(-12, 20, 5000)),
              0.0, -0.0, 1.0, 0.5, 1e-4, 1e-5, 1e15, 1e16, float("nan"), float("-inf")]
    for value in values:
        mm = Decimal(repr(float(value))).scaleb(3)
        if not math.isfinite(value):
            expected = repr(float(value))
        elif mm.is_zero():
            expected = "-0" if mm.is_signed() else "0"
        else:
            expected = format(mm, "f" if -7 <= mm.adjusted() <= 21 else "e")
        assert mmm.format_mm(value) == expected, value


def test_round_trip_synthetic_mmm2(tmp_path: Path) -> None:
    motion = synthetic()
    (back,) = round_trip(tmp_path, [motion], "2.0")
    assert_same(motion, back)
    assert back.marker_names == ("Z_first", "C7", "A_last", "M\"quote'")  # not sorted
    assert np.isnan(back.markers_m[3]).all()


def test_nan_markers_are_left_out(tmp_path: Path) -> None:
    motion = synthetic()
    root = ET.fromstring(mmm_to_string([motion]))
    frames = root.findall("Motion/Sensors/Sensor[@type='MoCapMarker']/Data/Measurement")
    assert [len(f.findall("MarkerPosition")) for f in frames] == [3, 4, 2, 0, 4, 4]
    assert [p.get("name") for p in frames[2]] == ["Z_first", "M\"quote'"]
    assert "nan" not in mmm_to_string([motion]).lower()

    partly = motion.markers_m.copy()
    partly[1, 1, 2] = np.nan  # one coordinate missing: the whole marker is missing
    (back,) = round_trip(tmp_path, [replace(motion, markers_m=partly)], "2.0")
    assert np.isnan(back.markers_m[1, 1]).all()
    np.testing.assert_array_equal(back.markers_m[1, 0], motion.markers_m[1, 0])


def test_round_trip_synthetic_legacy(tmp_path: Path) -> None:
    base = synthetic()
    n, j = base.pose_times_s.shape[0], len(base.joint_names)
    rng = np.random.default_rng(3)
    com = rng.normal(0.0, 1.0, (n, 3))
    com[2] = np.nan  # a frame without <CoM>
    motion = replace(
        base,
        marker_times_s=np.empty(0),
        marker_names=(),
        markers_m=np.empty((0, 0, 3)),
        kinematic_sensors=(4,),
        com_m=com,
        angular_momentum=rng.normal(0.0, 3000.0, (n, 3)),
        joint_velocities_rad_s=rng.normal(0.0, 1.0, (n, j)),
        joint_accelerations_rad_s2=rng.normal(0.0, 10.0, (n, j)),
    )
    (back,) = round_trip(tmp_path, [motion], "legacy")
    assert_same(motion, back)
    frames = ET.parse(tmp_path / "round_trip_legacy.xml").getroot().iter("MotionFrame")
    assert [f.find("CoM") is None for f in frames] == [i == 2 for i in range(n)]


def test_legacy_writes_zero_rates_when_none_given() -> None:
    motion = replace(
        synthetic(), marker_times_s=np.empty(0), marker_names=(), markers_m=np.empty((0, 0, 3))
    )
    root = ET.fromstring(mmm_to_string([motion], version="legacy"))
    for frame in root.iter("MotionFrame"):
        assert frame.findtext("JointVelocity") == "0 0 0 0"
        assert frame.findtext("JointAcceleration") == "0 0 0 0"
        assert frame.find("CoM") is None and frame.find("AngularMomentum") is None
    (back,) = parse_mmm(mmm_to_string([motion], version="legacy"))
    assert back.joint_velocities_rad_s.shape == (6, 4) and not back.joint_velocities_rad_s.any()


def test_empty_and_object_motions_round_trip(tmp_path: Path) -> None:
    empty = MMMMotion.create("nothing")
    box = MMMMotion.create(
        "box",
        times_s=[0.0, 0.5],
        root_position_m=[[0.0, 0.0, 1.0], [0.25, 0.0, 1.0]],
        root_rpy_rad=np.zeros((2, 3)),
        marker_names=["b1"],
        markers_m=[[[0.1, 0.2, 0.3]], [[np.nan] * 3]],
        motion_type=None,
        synchronized=False,
    )
    for version in ("2.0", "legacy"):
        back = round_trip(tmp_path, [empty, box], version)
        assert_same(empty, back[0])
        if version == "2.0":
            assert_same(box, back[1])
        else:  # no markers in legacy files; an object's frames have no joint values
            assert_same(
                replace(
                    box,
                    marker_times_s=np.empty(0),
                    marker_names=(),
                    markers_m=np.empty((0, 0, 3)),
                    motion_type="object",
                    synchronized=True,
                ),
                back[1],
            )
    assert round_trip(tmp_path, [], "2.0") == []


# --------------------------------------------------------------------------- determinism, files


def test_output_is_deterministic(shared_data: Path, tmp_path: Path) -> None:
    motions = read_mmm(shared_data / "mmm" / CUT)
    first, second = tmp_path / "a.xml", tmp_path / "b.xml"
    write_mmm(first, motions, name="Cut")
    write_mmm(second, motions, name="Cut")
    assert first.read_bytes() == second.read_bytes()
    assert first.read_bytes() == mmm_to_string(motions, name="Cut").encode("utf-8")
    third = tmp_path / "c.xml"
    write_mmm(third, read_mmm(first), name="Cut")  # a fixed point
    assert third.read_bytes() == first.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["a.xml", "b.xml", "c.xml"]  # no temporary files


def test_synthetic_output_is_deterministic() -> None:
    for version in ("2.0", "legacy"):
        texts = {mmm_to_string([synthetic()], version=version) for _ in range(3)}
        assert len(texts) == 1


# --------------------------------------------------------------------------- written structure


def test_written_mmm2_structure(shared_data: Path) -> None:
    motions = read_mmm(shared_data / "mmm" / CUT)
    text = mmm_to_string(motions, name="Cut_files_motions_3021_Cut1_c_0_05cm_03")
    root = ET.fromstring(text)
    assert root.tag == "MMM" and root.attrib == {
        "version": "2.0",
        "name": "Cut_files_motions_3021_Cut1_c_0_05cm_03",
    }
    assert [e.tag for e in root] == ["Motion"] * len(motions)

    motion = root.find("Motion[@name='true_1723']")
    assert motion.attrib == {"name": "true_1723", "type": "object", "synchronized": "true"}
    assert [e.tag for e in motion] == ["Model", "Sensors"]
    model = motion.find("Model")
    assert model.get("path") == "/home/haziq/MMMTools/data/Model/Winter/mmm.xml"
    (config,) = model
    assert config.tag == "ModelProcessorConfig" and config.attrib == {"type": "Winter"}
    assert [(e.tag, e.text) for e in config] == [
        ("Height", "1.68"),
        ("Mass", "62"),
        ("HandLength", "18"),
    ]

    sensors = motion.find("Sensors")
    assert [(s.tag, s.get("type"), s.get("version")) for s in sensors] == [
        ("Sensor", "ModelPose", "1.0"),
        ("Sensor", "Kinematic", "1.0"),
        ("Sensor", "Kinematic", "1.0"),
        ("Sensor", "Kinematic", "1.0"),
        ("Sensor", "MoCapMarker", "1.0"),
    ]
    for sensor in sensors:
        assert [e.tag for e in sensor] == ["Configuration", "Data"]
        measurements = sensor.find("Data")
        assert {e.tag for e in measurements} == {"Measurement"} and len(measurements) == 107
        assert measurements[1].get("timestep") == "0.1"
        assert measurements[0].attrib == {"timestep": "0"}

    pose, body, left, _, mocap = sensors
    assert len(pose.find("Configuration")) == 0
    first = pose.find("Data/Measurement")
    assert [e.tag for e in first] == ["RootPosition", "RootRotation"]
    assert first.findtext("RootPosition") == "95.9494 -271.675 902.457"  # mm, as in the file
    assert first.findtext("RootRotation") == "-0.0708933 -0.0222704 1.53929"

    joints = body.find("Configuration")
    assert len(joints) == 44 and {e.tag for e in joints} == {"Joint"}
    assert joints[0].attrib == {"name": "BLNx_joint"}
    assert left.find("Configuration/Joint").get("name") == "LeftFingerJoint11z_joint"
    row = body.find("Data/Measurement/JointPosition").text.split()
    assert len(row) == 44 and row[0] == "-0.168013"

    markers = mocap.find("Data/Measurement")
    assert {e.tag for e in markers} == {"MarkerPosition"} and len(markers) == 53
    assert markers[0].attrib == {"name": "C7"}
    assert markers[0].text == "150.814 -285.529 1412.69"

    obj = root.find("Motion[@name='true_knife_black']")
    assert obj.find("Model").attrib["path"].endswith("knife_black.xml")
    assert len(obj.find("Model")) == 0  # objects have no ModelProcessorConfig
    assert [s.get("type") for s in obj.find("Sensors")] == ["ModelPose", "MoCapMarker"]
    assert root.find("Motion[@name='true_kitchen_sideboard']").attrib == {
        "name": "true_kitchen_sideboard",
        "type": "object",
    }


def test_written_legacy_structure(shared_data: Path) -> None:
    motions = read_mmm(shared_data / "mmm" / COM_ANGMOM)
    text = mmm_to_string(motions, version="legacy")
    assert text.startswith('<?xml version="1.0"?>\n<MMM>\n')
    root = ET.fromstring(text)
    assert root.tag == "MMM" and root.attrib == {}
    (motion,) = root
    assert motion.attrib == {"name": "subject_id_314"}
    assert [e.tag for e in motion] == [
        "Model",
        "ModelProcessorConfig",
        "JointOrder",
        "MotionFrames",
    ]
    assert motion.findtext("Model/File") == "model/mmm.xml"
    assert motion.find("ModelProcessorConfig").attrib == {"type": "Winter"}
    assert [(e.tag, e.text) for e in motion.find("ModelProcessorConfig")] == [
        ("Height", "1.67"),
        ("Mass", "100"),
    ]
    order = motion.find("JointOrder")
    assert len(order) == 40 and order[0].attrib == {"name": "BLNx_joint"}
    frames = motion.find("MotionFrames")
    assert len(frames) == 265 and {e.tag for e in frames} == {"MotionFrame"}
    assert [e.tag for e in frames[0]] == [
        "Timestep",
        "AngularMomentum",
        "CoM",
        "RootPosition",
        "RootRotation",
        "JointPosition",
        "JointVelocity",
        "JointAcceleration",
    ]
    assert frames[0].findtext("Timestep") == "0" and frames[1].findtext("Timestep") == "0.01"
    assert frames[0].findtext("CoM") == "1030.54 1226.85 877.405"
    assert frames[0].findtext("AngularMomentum") == "-5469.02 -1892.24 -1348.96"
    assert frames[0].findtext("RootPosition") == "1036.31 1225.51 880.37"
    assert frames[0].findtext("JointVelocity") == " ".join(["0"] * 40)


# --------------------------------------------------------------------------- bad input


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _corrupt(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


def _small() -> MMMMotion:
    return MMMMotion.create(
        "s",
        times_s=[0.0, 0.1],
        root_position_m=[[1.0, 2.0, 3.0]] * 2,
        root_rpy_rad=[[0.1, 0.2, 0.3]] * 2,
        joint_names=["BPx", "BPy"],
        joint_angles_rad=[[0.5, 0.25]] * 2,
        marker_names=["C7"],
        markers_m=[[[1.0, 2.0, 3.0]]] * 2,
        height_m=1.8,
        mass_kg=80.0,
    )


BAD_MMM2 = [
    (
        "joint count",
        "<JointPosition>0.5 0.25</JointPosition>",
        "<JointPosition>0.5</JointPosition>",
    ),
    ("position count", "<RootPosition>1000 2000 3000", "<RootPosition>1000 2000"),
    ("not a number", "<RootRotation>0.1", "<RootRotation>abc"),
    ("marker count", '"C7">1000 2000 3000', '"C7">1000 2000'),
    ("timestep", 'timestep="0.1"', 'timestep="soon"'),
    ("processor", "<Mass>80</Mass>", "<Mass></Mass>"),
]


@pytest.mark.parametrize(("case", "old", "new"), BAD_MMM2, ids=[c[0] for c in BAD_MMM2])
def test_bad_mmm2_files_name_the_file(tmp_path: Path, case: str, old: str, new: str) -> None:
    path = _write(
        tmp_path, f"{case.replace(' ', '_')}.xml", _corrupt(mmm_to_string([_small()]), old, new)
    )
    with pytest.raises(InputError) as info:
        read_mmm(path)
    assert str(path) in str(info.value) and info.value.path == str(path)


def test_bad_legacy_files_name_the_file(tmp_path: Path) -> None:
    text = mmm_to_string([_small()], version="legacy")
    assert len(parse_mmm(text)) == 1
    for i, (old, new) in enumerate(
        [
            ("<JointPosition>0.5 0.25<", "<JointPosition>0.5 0.25 1<"),
            ("<JointVelocity>0 0<", "<JointVelocity>0<"),
            ("<Timestep>0.1<", "<Timestep><"),
            ("<RootPosition>1000 2000 3000<", "<RootPosition>1000<"),
        ]
    ):
        path = _write(tmp_path, f"legacy_{i}.xml", _corrupt(text, old, new))
        with pytest.raises(InputError, match=str(path)):
            read_mmm(path)


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("not_xml.xml", "this is not XML"),
        ("empty.xml", ""),
        ("truncated.xml", '<MMM version="2.0"><Motion name="a">'),
        ("robot.xml", "<Robot/>"),
    ],
)
def test_unreadable_files_name_the_file(tmp_path: Path, name: str, content: str) -> None:
    path = _write(tmp_path, name, content)
    with pytest.raises(InputError) as info:
        read_mmm(path)
    assert str(info.value).startswith(str(path))
    if name == "robot.xml":
        assert "<MMM>" in str(info.value) and "<Robot>" in str(info.value)


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"missing\.xml"):
        read_mmm(tmp_path / "missing.xml")


def test_model_file_is_not_a_motion(shared_data: Path) -> None:
    path = shared_data / "mmm/model/mmm_reference_model.simox.xml"
    with pytest.raises(InputError, match="found <Robot>"):
        read_mmm(path)


def test_kinematic_sensors_with_different_times(tmp_path: Path) -> None:
    text = mmm_to_string([replace(_small(), kinematic_sensors=(1, 1))])
    second = text.index('<Sensor type="Kinematic"', text.index('<Sensor type="Kinematic"') + 1)
    text = text[:second] + text[second:].replace('timestep="0.1"', 'timestep="0.2"', 1)
    path = _write(tmp_path, "times.xml", text)
    with pytest.raises(InputError, match="different time steps"):
        read_mmm(path)


# --------------------------------------------------------------------------- bad motions


def test_writer_rejects_bad_motions_naming_file_and_field(tmp_path: Path) -> None:
    good = _small()
    path = tmp_path / "out.xml"
    cases = [
        (replace(good, joint_angles_rad=np.zeros((2, 3))), "joint_angles_rad"),
        (replace(good, root_position_m=np.zeros((3, 3))), "root_position_m"),
        (replace(good, markers_m=np.zeros((2, 2, 3))), "markers_m"),
        (replace(good, joint_names=("BPx", "BPx")), "joint_names"),
        (replace(good, kinematic_sensors=(1, 2)), "kinematic_sensors"),
        (replace(good, processor={"Height": 1.7, "Mass": 80.0}), "processor"),
        (replace(good, processor={"Hand Length": 1.0}), "processor"),
        (replace(good, name="bad\x00name"), "name"),
        (replace(good, com_m=np.zeros((5, 3))), "com_m"),
        (replace(good, root_rpy_rad=np.full((2, 3), "x")), "root_rpy_rad"),
        (replace(good, kinematic_sensors=(1.0, 1.0)), "kinematic_sensors"),
    ]
    for motion, field in cases:
        with pytest.raises(InputError) as info:
            write_mmm(path, [good, motion])
        message = str(info.value)
        assert message.startswith(str(path)) and f"motions[1] ({motion.name!r}).{field}" in message
        assert not path.exists()
    with pytest.raises(InputError, match="version"):
        mmm_to_string([good], version="3.0")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="MMMMotion"):
        mmm_to_string([good, "not a motion"])  # type: ignore[list-item]


def test_legacy_needs_one_time_axis() -> None:
    motion = replace(_small(), joint_times_s=np.array([0.0, 0.2]))
    assert parse_mmm(mmm_to_string([motion]))[0].joint_times_s.tolist() == [0.0, 0.2]
    with pytest.raises(InputError, match="joint_times_s"):
        mmm_to_string([motion], version="legacy")


def test_create_checks_and_merges() -> None:
    m = _small()
    assert m.processor == {"Height": 1.8, "Mass": 80.0} and m.height_m == 1.8
    assert m.kinematic_sensors == (2,) and m.com_m.shape == (0, 3)
    assert_same(m, parse_mmm(mmm_to_string(m))[0])
    with_hand = MMMMotion.create("h", processor={"HandLength": 18.0, "Height": 1.7})
    assert with_hand.height_m == 1.7 and list(with_hand.processor) == ["Height", "HandLength"]
    with pytest.raises(InputError, match="root_rpy_rad"):
        MMMMotion.create("x", times_s=[0.0], root_position_m=[[0.0, 0.0, 0.0]])
    with pytest.raises(InputError, match="joint_angles_rad"):
        MMMMotion.create("x", joint_angles_rad=[[0.0]], joint_names=["BPx"])
    with pytest.raises(InputError, match="joint_angles_rad: expected shape"):
        MMMMotion.create("x", times_s=[0.0], joint_names=["BPx"], joint_angles_rad=[[0.0, 1.0]])
    with pytest.raises(InputError, match="differs"):
        MMMMotion.create("x", height_m=1.8, processor={"Height": 1.7})


def test_docstring_examples() -> None:
    assert doctest.testmod(mmm, raise_on_error=False).failed == 0


def test_fields_listed() -> None:
    """The round-trip comparisons cover every array of MMMMotion."""
    assert set(ARRAYS) == {
        "pose_times_s",
        "root_position_m",
        "root_rpy_rad",
        "joint_times_s",
        "joint_angles_rad",
        "marker_times_s",
        "markers_m",
        "com_m",
        "angular_momentum",
        "joint_velocities_rad_s",
        "joint_accelerations_rad_s2",
    }
