"""Inverse dynamics (motiondb.analysis.dynamics): gravity torques by hand, units of the
residuals, and the reconstructed sample walk over force plates against the generator's truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from motiondb.analysis import dynamics
from motiondb.analysis.analyse import analyse
from motiondb.body.kinematics import build
from motiondb.body.model import load_model, scale
from motiondb.manifest import read_manifest

MOTION = "walk_medium_forceplates"
MAJOR = ("LHx", "RHx", "LHy", "RHy", "LKx", "RKx", "LAx", "RAx")
"""Hip flexion and ab/adduction, knee and ankle flexion."""


@pytest.fixture(scope="module")
def kin():
    return build(scale(load_model(), 1.78, 76.0))


def test_static_knee_torque_equals_hand_computation(kin) -> None:
    """Shank held horizontal (knee bent 90° with the thigh vertical): the knee torque is the
    weight of shank and foot times their CoMs' horizontal distance from the knee axis."""
    q = kin.neutral()
    knee = kin.coordinate_names.index("RKx")
    q[knee] = -np.pi / 2
    zero = np.zeros((1, kin.nq))
    tau = dynamics.joint_torques(kin, q[None], zero, zero)[0]
    body = kin.body
    rotation = pin.rpy.rpyToMatrix(-np.pi / 2, 0.0, 0.0)  # about the knee's x axis
    shank, foot = body.segment("r_shank"), body.segment("r_hindfoot")
    ankle = np.array(foot.origin)  # in the shank frame
    lever = sum(m * (rotation @ p)[1] for m, p in (
        (shank.mass, np.array(shank.com)), (foot.mass, ankle + np.array(foot.com))))
    assert tau[knee] == pytest.approx(dynamics.GRAVITY * lever, rel=1e-9)
    assert abs(tau[knee]) > 5.0  # N·m: a real load, not a zero that matches anything


def test_residual_units_of_a_body_at_rest(kin) -> None:
    """Standing still with no measured force: the root must supply the body weight, m·g in N
    (100 % of body weight), and the weight's moment about the pelvis origin."""
    q = kin.neutral()[None]
    zero = np.zeros((1, kin.nq))
    tau = dynamics.joint_torques(kin, q, zero, zero)
    residual = dynamics.root_residuals(kin, q, tau)
    weight = kin.body.mass * dynamics.GRAVITY
    assert residual[0, :3] == pytest.approx([0.0, 0.0, weight], abs=1e-9)
    com = pin.centerOfMass(kin.model, kin.new_data(), q[0])
    expected = np.cross(com - q[0, :3], [0.0, 0.0, weight])
    assert residual[0, 3:] == pytest.approx(expected, abs=1e-9)
    summary = dynamics.summarise(residual, [], np.ones(1, dtype=bool), kin.body.mass)
    assert summary.force_rms_pct_weight == pytest.approx(100.0)
    # a measured force equal to the weight under the CoM leaves nothing
    wrench = dynamics.wrench_at(np.array([[0.0, 0.0, weight]]), com[None] * [1, 1, 0],
                                np.zeros((1, 3)))
    plate = dynamics.External("plate1", wrench, np.array(["r_hindfoot"], dtype=object))
    tau = dynamics.joint_torques(kin, q, zero, zero, [plate])
    assert np.abs(dynamics.root_residuals(kin, q, tau)).max() < 1e-9


def _truth(results: Path, name: str):
    return pq.read_table(results / "sample" / "ground_truth" / MOTION / f"{name}.parquet")


def test_torques_match_the_sample_truth_on_measured_frames(workflow_results: Path) -> None:
    folder = workflow_results / "motions" / MOTION
    measured = pq.read_table(folder / "root_residuals.parquet").to_pandas()
    used = measured.frame[measured.is_measured].to_numpy()
    assert len(used) > 50  # one stance on each plate and the double support between them
    ours = pq.read_table(folder / "joint_torques.parquet").to_pandas()
    truth = _truth(workflow_results, "joint_torques").to_pandas()
    for joint in MAJOR:
        est = ours[ours.joint == joint].set_index("frame").torque_nm.loc[used].to_numpy()
        true = truth[truth.joint == joint].set_index("frame").torque_nm.loc[used].to_numpy()
        error = np.sqrt(np.mean((est - true) ** 2)) / np.sqrt(np.mean(true**2))
        assert error < 0.05, f"{joint}: RMS error {100 * error:.1f} % of the true RMS"
    true_residual = _truth(workflow_results, "root_residuals").to_pandas()
    assert true_residual[["fx_n", "fy_n", "fz_n"]].abs().to_numpy().max() < 1e-6
    summary = pq.read_table(folder / "dynamics_residuals.parquet").to_pylist()[0]
    assert summary["frames_used"] == len(used)
    assert summary["residual_force_rms_pct_weight"] < 5.0
    assert summary["residual_moment_rms_nm"] < 10.0


def test_removing_a_plate_leaves_a_large_residual(workflow_results: Path) -> None:
    folder = workflow_results / "motions" / MOTION
    manifest = read_manifest(folder / "manifest.json")
    tables = {name: pq.read_table(folder / f"{name}.parquet")
              for name in ("root_poses", "joint_angles", "object_poses", "subject_calibration",
                           "sensor_frames")}
    _, (full,) = analyse(manifest, tables)
    frames = tables["sensor_frames"]
    tables["sensor_frames"] = frames.filter(pc.not_equal(frames["source"], "plate1"))
    _, (missing,) = analyse(manifest, tables)
    used = full.measured
    weight = full.mass_kg * dynamics.GRAVITY
    force = np.linalg.norm(full.residual[used, :3], axis=1)
    without = np.linalg.norm(missing.residual[used, :3], axis=1)
    assert np.sqrt(np.mean(force**2)) < 0.05 * weight
    assert np.sqrt(np.mean(without**2)) > 0.3 * weight
    assert missing.measured.sum() < 0.7 * used.sum()


def test_torques_equal_opensims_inverse_dynamics(shared_data: Path, tmp_path: Path) -> None:
    """OpenSim's InverseDynamicsTool on OpenSim's walking2.c3d (bench/dynamics.py): the exported
    .osim, our smoothed angles and each foot's assigned plate wrenches. Given OpenSim's own q̇
    and q̈, our RNEA gives its generalised forces to 1e-6 of their RMS (measured ≤ 5e-8: round
    off; a gravity of 9.81 against the export's 9.80665 alone was 1.2e-4, a swapped axis or
    sign is of order 1). As each tool differentiates the angles, the ankle flexion torques,
    set by the measured ground reaction more than by the foot's small inertia, agree within
    3 % (measured 0.9 and 1.1 %); hips and knees depend on q̈ of the body above and differ by
    32–156 % on this reconstruction (README, Motion analysis), so they are not asserted."""
    pytest.importorskip("opensim")
    from bench.dynamics import compare

    comparison = compare(tmp_path)
    assert comparison.frames_used > 400  # both stances on the plates and the steps between
    for row in comparison.rows:
        assert row.rnea_diff_rms < 1e-6 * row.opensim_rms, row
    for row in comparison.rows:
        if row.name in ("LAx", "RAx"):
            assert row.stage_diff_rms < 0.03 * row.opensim_rms, row


def test_a_plate_goes_to_the_foot_standing_on_it() -> None:
    """The foot whose sole is nearest the centre of pressure in 3-D, not a swing foot passing
    above the plate closer in plan (contact detection is not asked)."""
    n = 3
    wrench = np.zeros((n, 6))
    wrench[:, 2] = 600.0  # 600 N straight up at the origin: the CoP is (0, 0, 0)
    wrench[1] = 0.0  # an unloaded frame carries none
    stance = np.tile([[0.06, 0.0, 0.0], [0.10, 0.0, 0.0]], (n, 1, 1))  # on the floor, 6 cm off
    swing = np.tile([[0.0, 0.01, 0.12], [0.04, 0.01, 0.12]], (n, 1, 1))  # above it, 1 cm off
    (plate,) = dynamics.assign_plates({"plate": wrench}, {"l_foot": stance, "r_foot": swing})
    assert plate.segment.tolist() == ["l_hindfoot", None, "l_hindfoot"]
