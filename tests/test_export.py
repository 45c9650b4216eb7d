"""URDF and OpenSim exports reproduce the model's kinematics exactly (the MMM export:
tests/test_simox_export.py)."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from motiondb.body.kinematics import build, center_of_mass, marker_positions
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.formats.osim import to_osim
from motiondb.formats.urdf import to_urdf

BODY = scale(load_model(), 1.75, 70.0)
MARKERS = load_marker_sets()["kit"]
KIN = build(BODY, MARKERS)


def _random_poses(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = KIN.lower, KIN.upper
    lo[:3], hi[:3] = -2.0, 2.0
    return [rng.uniform(lo, hi) for _ in range(n)]


def test_urdf_round_trip_gives_identical_forward_kinematics() -> None:
    model = pin.buildModelFromXML(to_urdf(BODY, MARKERS))
    assert model.nq == 104
    assert tuple(model.names[1:]) == KIN.coordinate_names
    assert np.array_equal(model.lowerPositionLimit, KIN.lower)
    assert pin.computeTotalMass(model) == pytest.approx(70.0)
    data = model.createData()
    frames = [model.getFrameId(f"marker_{n}") for n in KIN.marker_names]
    for q in _random_poses(20, seed=3):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        loaded = np.array([data.oMf[f].translation for f in frames])
        assert np.abs(loaded - marker_positions(KIN, q)).max() < 1e-9
        assert np.abs(pin.centerOfMass(model, data, q) - center_of_mass(KIN, q)).max() < 1e-9


def test_urdf_is_well_formed_with_one_link_per_segment() -> None:
    robot = ET.fromstring(to_urdf(BODY, MARKERS))
    links = {link.get("name") for link in robot.iter("link")}
    assert {s.name for s in BODY.segments} <= links
    assert sum(1 for j in robot.iter("joint") if j.get("type") != "fixed") == 104


def test_osim_model_loads_in_opensim_with_identical_markers(tmp_path: Path) -> None:
    osim = pytest.importorskip("opensim")
    path = tmp_path / "mmm.osim"
    path.write_text(to_osim(BODY, MARKERS))
    model = osim.Model(str(path))
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    assert coordinates.getSize() == 104
    markers = model.getMarkerSet()
    assert markers.getSize() == len(MARKERS.markers)
    assert model.getTotalMass(state) == pytest.approx(70.0, abs=1e-6)
    for q in _random_poses(5, seed=4):
        for name, value in zip(KIN.coordinate_names, q, strict=True):
            coordinates.get(name).setValue(state, float(value), False)
        model.realizePosition(state)
        theirs = np.array([[markers.get(n).getLocationInGround(state).get(i) for i in range(3)]
                           for n in KIN.marker_names])
        assert np.abs(theirs - marker_positions(KIN, q)).max() < 1e-9


def test_model_cli_and_workflow_exports(workflow_results: Path) -> None:
    exe = Path(sys.executable).parent
    info = subprocess.run([str(exe / "motiondb"), "model", "info", "--height", "1.75", "--mass",
                           "70", "--json"], capture_output=True, text=True, check=True)
    report = json.loads(info.stdout)
    assert report["dof"] == 104 and report["total_mass_kg"] == pytest.approx(70.0)
    thigh = next(r for r in report["segments_table"] if r["segment"] == "l_thigh")
    assert thigh["length_m"] == pytest.approx(0.245 * 1.75)

    model = pin.buildModelFromUrdf(str(workflow_results / "model" / "mmm.urdf"))
    assert model.nq == 104
    assert json.loads((workflow_results / "model" / "mmm_report.json").read_text())["dof"] == 104
    mmm = ET.parse(workflow_results / "model" / "mmm.xml").getroot()  # tests/test_simox_export.py
    assert len(mmm.findall("RobotNode/Joint")) == 98 and mmm.get("RootNode") == "pelvis"
