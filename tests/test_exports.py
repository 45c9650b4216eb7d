"""Per-motion exports (motiondb.export, motiondb.formats.opensim, .bvh, .arrays) read back by
other software: OpenSim 4.6's own readers and IK tool, an independent BVH parser (PyPI
``bvh``) composed here, NumPy. Inputs are synthetic: a subject-calibrated model, poses within
the joint limits, markers by forward kinematics."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motiondb.analysis import dynamics, mechanics
from motiondb.body.kinematics import (
    build,
    marker_positions,
    segment_origins,
    segment_poses,
)
from motiondb.body.model import ROOT_JOINTS, load_marker_sets
from motiondb.db import tables
from motiondb.export import FORMATS, export_motion, ground_reactions, held, plate_loads
from motiondb.formats.arrays import to_npz
from motiondb.formats.bvh import conventions, to_bvh
from motiondb.formats.opensim import (
    coordinate_columns,
    external_loads_xml,
    grf_mot,
    to_mot,
    to_trc,
)
from motiondb.formats.osim import to_osim
from motiondb.layout import Layout
from motiondb.manifest import Manifest, SubjectEntry, write_manifest
from motiondb.recon.calibration import subject_model

MARKERS = load_marker_sets()["kit"]
SCALES = {"thigh": 1.06, "forearm": 0.94, "hand": 1.1, "trunk": 1.03}
"""Calibrated segment scale factors: the exports use the model as reconstructed."""
RATE_HZ = 100.0


def _calibration(subject_id: str, motion_id: str = "m1") -> object:
    return tables.to_arrow("subject_calibration", {
        "motion_id": [motion_id] * len(SCALES), "subject_id": [subject_id] * len(SCALES),
        "quantity": ["segment_scale"] * len(SCALES), "name": list(SCALES),
        "value": list(SCALES.values())})


BODY = subject_model(1.78, 72.0, _calibration("s1"), "s1")
KIN = build(BODY, MARKERS)


def _poses(kin, n: int, seed: int, spread: float = 1.0) -> np.ndarray:
    """``n`` configurations: joints uniform within ``spread`` × their range about the
    nearest-to-zero angle in it, root yaw/pitch/roll within ±π/±0.4/±0.4 and position near
    standing height."""
    rng = np.random.default_rng(seed)
    lo, hi = kin.lower, kin.upper
    mid = np.clip(0.0, lo, hi)
    q = mid + spread * (rng.uniform(lo, hi, (n, kin.nq)) - mid)
    q[:, :3] = rng.uniform((-1.0, -1.0, 0.9), (1.0, 1.0, 1.1), (n, 3))
    q[:, 3:6] = rng.uniform((-np.pi, -0.4, -0.4), (np.pi, 0.4, 0.4), (n, 3))
    return q


# --- OpenSim files ------------------------------------------------------------------------------


def test_trc_reads_back_in_opensim(tmp_path: Path) -> None:
    osim = pytest.importorskip("opensim")
    q = _poses(KIN, 4, seed=1)
    positions = np.array([marker_positions(KIN, row) for row in q])
    positions[1, 3] = np.nan
    positions[2, -1] = np.nan  # a missing last marker: the rows' trailing tab keeps it
    times = 2.5 + np.arange(4) / RATE_HZ
    path = tmp_path / "m.trc"
    path.write_text(to_trc(times, KIN.marker_names, positions, RATE_HZ, path.name))
    table = osim.TimeSeriesTableVec3(str(path))
    assert table.getColumnLabels() == KIN.marker_names
    assert table.getTableMetaDataAsString("Units") == "mm"
    assert float(table.getTableMetaDataAsString("DataRate")) == RATE_HZ
    assert "z up" in table.getTableMetaDataAsString("header")
    assert np.allclose(table.getIndependentColumn(), times, atol=1e-12)
    read = np.array([[list(table.getRowAtIndex(k)[m].to_numpy()) for m in
                      range(len(KIN.marker_names))] for k in range(4)]) / 1e3
    assert np.array_equal(np.isnan(read), np.isnan(positions))
    assert np.nanmax(np.abs(read - positions)) < 1e-9  # 6 decimals of a mm


def test_coordinates_mot_reads_back_in_opensim_with_the_models_coordinates(
        tmp_path: Path) -> None:
    osim = pytest.importorskip("opensim")
    q = _poses(KIN, 5, seed=2)
    times = np.arange(5) / RATE_HZ
    path = tmp_path / "m.mot"
    path.write_text(to_mot(times, coordinate_columns(KIN.coordinate_names, q), True, "m"))
    (tmp_path / "model.osim").write_text(to_osim(BODY, MARKERS))
    model = osim.Model(str(tmp_path / "model.osim"))
    coordinates = model.getCoordinateSet()
    assert {coordinates.get(i).getName() for i in range(coordinates.getSize())} == set(
        KIN.coordinate_names)
    storage = osim.Storage(str(path))
    assert storage.isInDegrees() and storage.getSize() == 5
    labels = storage.getColumnLabels()
    assert [labels.get(i) for i in range(labels.getSize())] == ["time", *KIN.coordinate_names]
    for i, name in enumerate(KIN.coordinate_names):
        column = osim.ArrayDouble()
        storage.getDataColumn(name, column)
        values = np.array([column.get(k) for k in range(5)])
        expected = q[:, i] if name in ROOT_JOINTS[:3] else np.degrees(q[:, i])
        assert np.abs(values - expected).max() <= 1e-9 * max(1.0, np.abs(expected).max())
    with pytest.raises(ValueError, match="NaN"):
        to_mot(times, {"a": np.array([0, np.nan, 0, 0, 0])}, False)


def test_ground_reactions_load_in_opensim(tmp_path: Path) -> None:
    osim = pytest.importorskip("opensim")
    rng = np.random.default_rng(3)
    n = 6
    times = np.arange(n) / RATE_HZ
    force = rng.uniform((-80, -80, 300), (80, 80, 800), (n, 3))
    cop = np.column_stack([rng.uniform(0.2, 0.6, (n, 2)), np.zeros(n)])
    free = np.column_stack([np.zeros((n, 2)), rng.uniform(-5, 5, n)])
    wrench = dynamics.wrench_at(force, cop, free)
    wrench[4] = 0.0  # unloaded frame
    segment = np.array(["r_hindfoot"] * 3 + [None] * 2 + ["l_hindfoot"], dtype=object)
    loads = plate_loads([dynamics.External("plate1", wrench, segment)])
    assert {k: v[0] for k, v in loads.items()} == {"plate1_l_hindfoot": "l_hindfoot",
                                                    "plate1_r_hindfoot": "r_hindfoot"}
    reactions = {name: ground_reactions(w) for name, (_, w) in loads.items()}
    right = reactions["plate1_r_hindfoot"]
    assert np.allclose(right[0][:3], force[:3]) and np.allclose(right[1][:3], cop[:3])
    assert np.allclose(right[2][:3], free[:3]) and not np.any([r[3:] for r in right])
    (tmp_path / "grf.mot").write_text(grf_mot(times, reactions, "grf"))
    xml = tmp_path / "grf.xml"
    xml.write_text(external_loads_xml({k: v[0] for k, v in loads.items()}, "grf.mot", "grf"))
    _model, forces = _external_forces(osim, xml, tmp_path)
    assert sorted(forces) == sorted(loads)
    for name, load in forces.items():
        assert load.getAppliedToBodyName() == loads[name][0]
        assert load.getForceExpressedInBodyName() == "ground"
        expected = reactions[name]
        for k, t in enumerate(times):
            got = [[v.get(a) for a in range(3)] for v in (
                load.getForceAtTime(t), load.getPointAtTime(t), load.getTorqueAtTime(t))]
            assert np.allclose(got, [e[k] for e in expected], atol=1e-9)


def _external_forces(osim, xml: Path, folder: Path) -> tuple[object, dict]:
    """The ExternalForces of an ExternalLoads file as OpenSim's tools use them: added to the
    exported model, which reads the data file (named relative to the .xml's folder); and the
    model, which owns them (keep it while they are used)."""
    (folder / "model.osim").write_text(to_osim(BODY))
    model = osim.Model(str(folder / "model.osim"))
    external = osim.ExternalLoads(str(xml), True)
    model.addModelComponent(external)
    model.initSystem()
    forces = [osim.ExternalForce.safeDownCast(external.get(i)) for i in range(external.getSize())]
    return model, {force.getName(): force for force in forces}


def _locked(text: str, free: set[str], defaults: dict[str, float]) -> str:
    """An .osim with the coordinates outside ``free`` locked and ``defaults`` set."""
    declaration, _, body = text.partition("\n")
    document = ET.fromstring(body)
    for coordinate in document.iter("Coordinate"):
        name = coordinate.get("name")
        coordinate.find("locked").text = "false" if name in free else "true"
        if name in defaults:
            coordinate.find("default_value").text = repr(defaults[name])
    return declaration + "\n" + ET.tostring(document, "unicode") + "\n"


def test_opensim_ik_on_exported_markers_reproduces_the_known_angles(tmp_path: Path) -> None:
    """OpenSim's InverseKinematicsTool (accuracy 1e-8) on the .trc of markers placed by our FK
    at known poses, with the .osim of ``to_osim``, finds the poses again: measured max 0.007°
    over the 42 free joints and 0.004 mm marker error in 3 frames (5 s); asserted 0.05° and
    0.05 mm. The thorax and upper neck joints (BT*, BUN*) are locked at their true 0: the
    markers see the trunk's and neck's splits between parallel axes only weakly (README,
    Reconstruction), and OpenSim's convergence test stops there up to 13° off."""
    osim = pytest.importorskip("opensim")
    osim.Logger.setLevelString("error")
    fitted = {n for n in BODY.joint_set("markers") if not n.startswith(("BT", "BUN"))}
    q = _poses(KIN, 3, seed=5, spread=0.3)
    q[:, [i for i, n in enumerate(KIN.coordinate_names[6:], 6) if n not in fitted]] = 0.0
    q[1:] = q[0] + 0.05 * (q[1:] - q[0])  # neighbouring frames: IK starts from the last
    q[:, 3:6] = q[0, 3:6]  # the root's angles at the defaults set below
    markers = np.array([marker_positions(KIN, row) for row in q])
    times = np.arange(len(q)) / RATE_HZ
    (tmp_path / "m.trc").write_text(to_trc(times, KIN.marker_names, markers, RATE_HZ, "m.trc"))
    root = dict(zip(KIN.coordinate_names[:6], q[0, :6], strict=True))
    (tmp_path / "m.osim").write_text(_locked(to_osim(BODY, MARKERS), set(ROOT_JOINTS) | fitted,
                                             root))
    tasks = osim.IKTaskSet()
    for label in KIN.marker_names:
        task = osim.IKMarkerTask()
        task.setName(label)
        task.setApply(True)
        task.setWeight(1.0)
        tasks.cloneAndAppend(task)
    tool = osim.InverseKinematicsTool()
    tool.set_model_file(str(tmp_path / "m.osim"))
    tool.set_marker_file(str(tmp_path / "m.trc"))
    tool.set_IKTaskSet(tasks)
    tool.set_accuracy(1e-8)
    tool.setStartTime(0.0)
    tool.setEndTime(float(times[-1]))
    tool.set_output_motion_file(str(tmp_path / "ik.mot"))
    tool.set_results_directory(str(tmp_path))
    tool.set_report_errors(False)
    assert tool.run()
    result = osim.TimeSeriesTable(str(tmp_path / "ik.mot"))
    assert result.getNumRows() == len(q)
    found = np.column_stack([result.getDependentColumn(n).to_numpy()
                             for n in KIN.coordinate_names])
    found[:, 3:] = np.radians(found[:, 3:])
    joints = [i for i, n in enumerate(KIN.coordinate_names) if n in fitted]
    error = np.degrees(np.abs(found[:, joints] - q[:, joints])).max()
    placed = np.array([marker_positions(KIN, row) for row in found])
    distance = np.linalg.norm(placed - markers, axis=2).max()
    print(f"OpenSim IK on the exported .trc: max joint error {error:.2g}° over {len(joints)} "
          f"joints, max marker error {distance * 1e3:.2g} mm, {len(q)} frames")
    assert error < 0.05 and distance < 0.05e-3


# --- BVH ----------------------------------------------------------------------------------------

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _bvh_world(mocap, frame: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """World positions of every BVH joint and of the End Sites (by their joint) in one frame,
    composed from the parsed hierarchy and channels as BVH defines them."""
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    ends = {}
    for node in mocap.get_joints():
        name = node.name
        parent = mocap.joint_parent(name)
        channels = mocap.joint_channels(name)
        values = mocap.frame_joint_channels(frame, name, channels)
        position = np.array(mocap.joint_offset(name))
        rotation = np.eye(3)
        for channel, value in zip(channels, values, strict=True):
            axis = _AXES[channel[0]]
            if channel.endswith("position"):
                position[axis] += value
            else:
                rotation = rotation @ Rotation.from_euler("xyz"[axis], value,
                                                          degrees=True).as_matrix()
        if parent is not None:
            above, origin = poses[parent.name]
            rotation, position = above @ rotation, origin + above @ position
        poses[name] = (rotation, position)
        for end in node.filter("End"):
            ends[name] = position + rotation @ np.array([float(v) for v in end["OFFSET"]])
    return {n: p for n, (_, p) in poses.items()}, ends


def test_bvh_read_back_puts_every_joint_where_our_kinematics_does(tmp_path: Path) -> None:
    parser = pytest.importorskip("bvh")
    q = _poses(KIN, 5, seed=6)
    text = to_bvh(BODY, q, RATE_HZ)
    mocap = parser.Bvh(text)
    names = [s.name for s in BODY.segments]
    assert mocap.get_joints_names() == names and mocap.nframes == 5
    assert mocap.frame_time == pytest.approx(1 / RATE_HZ)
    notes = conventions(BODY)
    assert list(notes["joints"]) == names
    assert all(mocap.joint_channels(n) == notes["joints"][n]["channels"] for n in names)
    assert {n for n, j in notes["joints"].items() if "euler" in j} == {
        "l_midfoot", "l_toes", "r_midfoot", "r_toes"}  # tilted axes; the others: MMM's angles
    origins = segment_origins(KIN, q, names)
    leaves = {s.name for s in BODY.segments} - {s.parent for s in BODY.segments}
    worst = worst_end = 0.0
    for k, row in enumerate(q):
        joints, ends = _bvh_world(mocap, k)
        worst = max(worst, np.abs(np.array([joints[n] for n in names]) - origins[k]).max())
        poses = segment_poses(KIN, row)
        assert set(ends) == leaves
        for name in leaves:
            segment = BODY.segment(name)
            tip = np.zeros(3)
            tip["xyz".index(segment.long_axis)] = segment.length
            worst_end = max(worst_end, np.abs(ends[name] - poses[name].act(tip)).max())
    print(f"BVH FK vs pinocchio: joints {worst:.2g} m, end sites {worst_end:.2g} m")
    assert worst < 1e-6 and worst_end < 1e-6  # measured: 6e-10 m (10 significant digits)
    with pytest.raises(ValueError, match="finite"):
        to_bvh(BODY, np.full((1, BODY.dof), np.nan), RATE_HZ)


def test_held_frames_fill_gaps_from_the_last_fitted_frame() -> None:
    q = np.arange(10.0).reshape(5, 2)
    q[[0, 2, 3]] = np.nan
    filled, frames = held(q)
    assert filled[:, 0].tolist() == [2.0, 2.0, 2.0, 2.0, 8.0]
    assert frames.tolist() == [True, False, True, True, False]


# --- arrays -------------------------------------------------------------------------------------


def _bundle(q: np.ndarray) -> bytes:
    segments = ["pelvis", "l_thigh", "r_shank"]
    positions = segment_origins(KIN, q, segments)
    return to_npz(np.arange(len(q)) / RATE_HZ, q, KIN.coordinate_names, BODY.joint_set("markers"),
                  positions, list(zip(segments, ["root", "LH", "RK"], strict=True)), RATE_HZ,
                  BODY.height, BODY.mass)


def test_npz_round_trip_and_deterministic_bytes() -> None:
    q = _poses(KIN, 6, seed=7)
    q[2] = np.nan
    data = _bundle(q)
    assert _bundle(q.copy()) == data
    assert {i.date_time for i in zipfile.ZipFile(io.BytesIO(data)).infolist()} == {
        (1980, 1, 1, 0, 0, 0)}  # no timestamp in the archive
    bundle = np.load(io.BytesIO(data), allow_pickle=False)
    assert bundle["fitted"].tolist() == [True, True, False, True, True, True]
    assert np.array_equal(bundle["root_translation_m"], q[:, :3], equal_nan=True)
    assert np.array_equal(bundle["root_rpy_rad"], q[:, [5, 4, 3]], equal_nan=True)
    assert np.array_equal(bundle["joint_angles_rad"], q[:, 6:], equal_nan=True)
    assert bundle["joint_names"].tolist() == list(BODY.joint_names)
    assert bundle["reconstructed"].sum() == len(BODY.joint_set("markers"))
    assert float(bundle["rate_hz"]) == RATE_HZ and float(bundle["mass_kg"]) == BODY.mass
    pelvis = np.array([segment_poses(KIN, row)["pelvis"].rotation for row in q[[0, 1, 3]]])
    assert np.abs(bundle["root_rotation"][[0, 1, 3]] - pelvis).max() < 1e-12
    assert np.isnan(bundle["root_rotation"][2]).all()
    assert bundle["joint_positions_m"].shape == (6, 3, 3)
    assert bundle["joint_position_joints"].tolist() == ["root", "LH", "RK"]
    notes = json.loads(str(bundle["conventions"]))
    assert "z up" in notes["axes"] and "Rz(yaw)" in notes["root"]


# --- export_motion on a results folder ----------------------------------------------------------

N_FRAMES = 12
SUBJECTS = {"s1": (1.78, 72.0), "s2": (1.62, 55.0)}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """A results folder with one motion of two subjects (s1 calibrated, one frame of s1 not
    fitted) and a force plate under s1's right foot; and each subject's true configurations."""
    root = tmp_path_factory.mktemp("results")
    layout = Layout(root)
    times = np.arange(N_FRAMES) / RATE_HZ
    rows: dict[str, list[dict]] = {name: [] for name in ("root_poses", "joint_angles",
                                                           "markers", "sensor_frames")}
    truth = {}
    calibration = _calibration("s1")
    for number, (subject, (height, mass)) in enumerate(SUBJECTS.items()):
        kin = build(subject_model(height, mass, calibration, subject), MARKERS)
        q = _poses(kin, 1, seed=10 + number, spread=0.2)[0] + np.zeros((N_FRAMES, 1))
        q[:, 0] += np.linspace(0.0, 0.2, N_FRAMES) + 2.0 * number
        q[:, 3:6] = (0.3, 0.0, 0.0)
        q[:, 2] = kin.neutral()[2]
        fitted = set(kin.body.joint_set("markers"))
        q[:, [i for i, n in enumerate(kin.coordinate_names[6:], 6) if n not in fitted]] = 0.0
        if subject == "s1":
            q[5] = np.nan
        truth[subject] = q
        for k in range(N_FRAMES):
            values = (*q[k, :3], q[k, 5], q[k, 4], q[k, 3])
            rows["root_poses"].append(dict(zip(
                ("subject_id", "frame", "time_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad",
                 "yaw_rad"), (subject, k, times[k], *values), strict=True)))
            for joint in kin.body.joint_set("markers"):
                rows["joint_angles"].append({"subject_id": subject, "frame": k, "time_s": times[k],
                                             "joint": joint,
                                             "angle_rad": q[k, kin.coordinate_names.index(joint)]})
            placed = (marker_positions(kin, np.nan_to_num(q[k])) if k != 5
                      else np.full((len(kin.marker_names), 3), np.nan))
            for label, point in zip(kin.marker_names, placed, strict=True):
                rows["markers"].append({"entity_id": subject, "frame": k, "time_s": times[k],
                                        "marker": label, "x_m": point[0], "y_m": point[1],
                                        "z_m": point[2]})
        if subject == "s1":
            feet = mechanics.contact_points(kin, q)["r_foot"].mean(axis=1)
            rng = np.random.default_rng(4)
            centre = np.array([0.4, 0.3, 0.0])
            for k in range(N_FRAMES):
                force = rng.uniform((-60, -60, 400), (60, 60, 700))
                cop = np.array([*feet[k if k != 5 else 4, :2], 0.0])
                moment = np.cross(cop - centre, force) + np.array([0, 0, 2.0])
                values = (*force, *moment, *cop[:2], 2.0)
                for quantity, value in zip(("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm",
                                            "cop_x_m", "cop_y_m", "tz_nm"), values, strict=True):
                    rows["sensor_frames"].append({"kind": "force_plate", "source": "plate1",
                                                  "quantity": quantity, "frame": k,
                                                  "time_s": times[k], "value": float(value)})
    for name, found in rows.items():
        columns = {key: [r[key] for r in found] for key in found[0]}
        columns["motion_id"] = ["m1"] * len(found)
        tables.write_table(str(layout.motion_table("m1", name)), tables.to_arrow(name, columns))
    tables.write_table(str(layout.motion_table("m1", "subject_calibration")), calibration)
    subjects = tuple(SubjectEntry(s, h, m, "kit") for s, (h, m) in SUBJECTS.items())
    write_manifest(layout.manifest("m1"), Manifest("m1", "ok", subjects=subjects,
                                                   rate_hz=RATE_HZ, n_frames=N_FRAMES))
    return root, truth


def test_export_motion_writes_each_format_per_subject(results: tuple[Path, dict],
                                                      tmp_path: Path) -> None:
    root, truth = results
    files = {fmt: export_motion(root, "m1", fmt) for fmt in FORMATS}
    assert {fmt: sorted(f) for fmt, f in files.items()} == {
        "trc": ["m1_s1.trc", "m1_s2.trc"],
        "mot": ["m1_s1.mot", "m1_s1.osim", "m1_s2.mot", "m1_s2.osim"],
        "grf": ["m1_s1_grf.mot", "m1_s1_grf.xml", "m1_s2_grf.mot", "m1_s2_grf.xml"],
        "bvh": ["m1_s1.bvh", "m1_s1.bvh.json", "m1_s2.bvh", "m1_s2.bvh.json"],
        "npz": ["m1_s1.npz", "m1_s2.npz"]}
    with pytest.raises(ValueError, match="unknown export format"):
        export_motion(root, "m1", "fbx")
    kin = build(BODY)
    q = truth["s1"]
    fitted = np.isfinite(q).all(axis=1)

    loads = ET.fromstring(files["grf"]["m1_s1_grf.xml"])
    assert [(f.get("name"), f.findtext("applied_to_body")) for f in loads.iter("ExternalForce")
            ] == [("plate1_r_hindfoot", "r_hindfoot")]
    assert loads.findtext(".//datafile") == "m1_s1_grf.mot"

    held_frames = json.loads(files["bvh"]["m1_s1.bvh.json"])["held_frames"]
    assert held_frames == [5]
    bundle = np.load(io.BytesIO(files["npz"]["m1_s1.npz"]), allow_pickle=False)
    assert bundle["fitted"].tolist() == fitted.tolist()
    assert np.allclose(bundle["joint_angles_rad"][fitted], q[fitted, 6:])
    centres = segment_origins(kin, q, bundle["joint_position_segments"].tolist())
    assert np.array_equal(bundle["joint_positions_m"], centres, equal_nan=True)
    assert bundle["height_m"] == 1.78 and len(bundle["joint_position_segments"]) == 23

    osim = pytest.importorskip("opensim")
    for name, content in (*files["trc"].items(), *files["mot"].items(), *files["grf"].items()):
        (tmp_path / name).write_bytes(content)
    markers = osim.TimeSeriesTableVec3(str(tmp_path / "m1_s1.trc"))
    assert markers.getNumRows() == N_FRAMES and markers.getColumnLabels() == KIN.marker_names
    assert np.allclose(markers.getRowAtIndex(0)[0].to_numpy(),
                       1e3 * marker_positions(KIN, q[0])[0], atol=1e-6)
    assert np.isnan(markers.getRowAtIndex(5)[0].to_numpy()).all()
    model = osim.Model(str(tmp_path / "m1_s1.osim"))  # the calibrated model
    state = model.initSystem()
    assert model.getTotalMass(state) == pytest.approx(72.0)
    knee = model.getJointSet().get("l_shank").get_frames(0).get_translation()
    assert knee.get(2) == pytest.approx(BODY.segment("l_shank").origin[2])
    assert BODY.segment("l_shank").origin[2] != subject_model(1.78, 72.0, tables.empty(
        "subject_calibration"), "s1").segment("l_shank").origin[2]
    storage = osim.Storage(str(tmp_path / "m1_s1.mot"))
    assert storage.getSize() == fitted.sum()  # the unfitted frame left out
    coordinates = osim.TimeSeriesTable(str(tmp_path / "m1_s1.mot"))
    assert np.allclose(coordinates.getDependentColumn("LKx").to_numpy(),
                       np.degrees(q[fitted, kin.coordinate_names.index("LKx")]))
    assert np.allclose(coordinates.getDependentColumn("root_x").to_numpy(), q[fitted, 0])
    _model, forces = _external_forces(osim, tmp_path / "m1_s1_grf.xml", tmp_path)
    (force,) = forces.values()
    assert force.getForceAtTime(0.0).get(2) > 400  # frame 0: the plate on the right foot
    assert abs(force.getForceAtTime(5 / RATE_HZ).get(2)) < 1e-9  # not fitted: on no foot


def test_the_export_command_writes_a_sample_motion(workflow_results: Path,
                                                  tmp_path: Path) -> None:
    """`motiondb export` on the workflow's sample results: the .trc holds every frame of the
    motion's markers, the .npz the reconstructed frames; an unknown motion is a clear error."""
    from motiondb.cli import main
    from motiondb.commands import export as command
    from motiondb.manifest import read_manifest

    assert command.FORMATS == FORMATS
    motion = "walk_slow"
    manifest = read_manifest(Layout(workflow_results).manifest(motion))
    for fmt in ("trc", "npz"):
        assert main(["export", motion, "--format", fmt, "--results", str(workflow_results),
                     "--out", str(tmp_path)]) == 0
    (trc,) = tmp_path.glob(f"{motion}_*.trc")
    lines = trc.read_text(encoding="utf-8").splitlines()
    header = dict(zip(lines[1].split("\t"), lines[2].split("\t"), strict=False))
    assert int(header["NumFrames"]) == manifest.n_frames
    (npz,) = tmp_path.glob(f"{motion}_*.npz")
    with np.load(npz) as bundle:
        assert bundle["joint_angles_rad"].shape[0] == manifest.n_frames
    assert main(["export", "no_such_motion", "--format", "trc", "--results",
                 str(workflow_results), "--out", str(tmp_path)]) == 2
