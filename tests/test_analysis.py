"""Motion analysis: CoM, angular momentum (eq. 1) against pinocchio's centroidal momentum and
finite differences, contacts against the synthetic ground truth, support polygon, tables."""

from __future__ import annotations

from pathlib import Path

import duckdb
import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from motiondb.analysis import mechanics
from motiondb.analysis.analyse import analyse, analyse_motion, mmm_configurations
from motiondb.body.kinematics import build
from motiondb.body.model import ROOT_JOINTS, load_model, scale
from motiondb.db import tables
from motiondb.formats.mmm import read_mmm
from motiondb.manifest import Manifest
from motiondb.sample import writer

RATE = writer.RATE_HZ


@pytest.fixture(scope="module")
def kin():
    return build(scale(load_model(), 1.78, 76.0))


def _random_state(kin, rng):
    lower, upper = kin.lower, kin.upper
    q = rng.uniform(np.maximum(lower, -1.0), np.minimum(upper, 1.0))
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    return q, rng.normal(0.0, 1.0, kin.nq)


def _eq1(kin, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 1 (Mandery et al. 2016) summed segment by segment from pinocchio's joint poses and
    velocities: CoM, CoM velocity, Σ mᵢ (rᵢ − c) × (ṙᵢ − ċ) + Rᵢ Iᵢ ωᵢ."""
    model, data = kin.model, kin.new_data()
    pin.forwardKinematics(model, data, q, v)
    joints = [i for i in range(1, model.njoints) if model.inertias[i].mass > 0.0]
    mass = np.array([model.inertias[i].mass for i in joints])
    lever = np.array([model.inertias[i].lever for i in joints])
    inertia = np.array([model.inertias[i].inertia for i in joints])
    rotation = np.array([data.oMi[i].rotation for i in joints])
    origin = np.array([data.oMi[i].translation for i in joints])
    linear = np.array([data.v[i].linear for i in joints])
    angular = np.array([data.v[i].angular for i in joints])  # local (joint) frame
    r = origin + np.einsum("kij,kj->ki", rotation, lever)
    rdot = np.einsum("kij,kj->ki", rotation, linear + np.cross(angular, lever))
    spin = np.einsum("kij,kjl,kl->i", rotation, inertia, angular)
    com, com_velocity = mass @ r / mass.sum(), mass @ rdot / mass.sum()
    orbital = (mass[:, None] * np.cross(r - com, rdot - com_velocity)).sum(axis=0)
    return com, com_velocity, orbital + spin


def test_momentum_matches_eq1_segment_by_segment(kin) -> None:
    rng = np.random.default_rng(7)
    data = kin.new_data()
    for _ in range(20):
        q, v = _random_state(kin, rng)
        com, com_velocity, momentum = mechanics.body_momentum(kin, q, v, data)
        expected = _eq1(kin, q, v)
        assert np.allclose(com, expected[0], atol=1e-12)
        assert np.allclose(com_velocity, expected[1], atol=1e-10)
        assert np.allclose(momentum, expected[2], rtol=1e-9, atol=1e-10)
        ag = pin.ccrba(kin.model, data, q, v)  # A_g(q) q̇, the centroidal momentum matrix
        assert np.allclose(momentum, (ag @ v)[3:], rtol=1e-9, atol=1e-10)


def test_eq1_matches_finite_differences_of_segment_poses(kin) -> None:
    """Eq. 1 with ṙᵢ and ωᵢ differenced from segment poses alone (no pinocchio velocities)."""
    rng = np.random.default_rng(3)
    q0, v = _random_state(kin, rng)
    model, data = kin.model, kin.new_data()
    joints = [i for i in range(1, model.njoints) if model.inertias[i].mass > 0]
    h = 1e-6

    def poses(q):
        pin.forwardKinematics(model, data, q)
        return [data.oMi[i].copy() for i in joints]

    before, after, now = poses(q0 - h * v), poses(q0 + h * v), poses(q0)
    mass = np.array([model.inertias[i].mass for i in joints])
    lever = [model.inertias[i].lever for i in joints]
    r = np.array([p.act(c) for p, c in zip(now, lever, strict=True)])
    rdot = np.array(
        [(b.act(c) - a.act(c)) / (2 * h) for a, b, c in zip(before, after, lever, strict=True)]
    )
    com, com_velocity = mass @ r / mass.sum(), mass @ rdot / mass.sum()
    expected = (mass[:, None] * np.cross(r - com, rdot - com_velocity)).sum(axis=0)
    for p, a, b, i in zip(now, before, after, joints, strict=True):
        omega = pin.log3(b.rotation @ a.rotation.T) / (2 * h)
        expected += p.rotation @ model.inertias[i].inertia @ p.rotation.T @ omega
    assert np.allclose(mechanics.body_momentum(kin, q0, v)[2], expected, rtol=1e-5, atol=1e-6)


def test_smoothed_derivative_exact_for_quadratics_and_respects_gaps() -> None:
    t = np.arange(50) / RATE
    values = np.stack([3.0 * t**2 - t, np.sin(0 * t) + 2.0], axis=1)
    values[20:23] = np.nan
    derivative = mechanics.smoothed_derivative(values, RATE)
    fitted = np.isfinite(values).all(axis=1)
    assert np.isnan(derivative[~fitted]).all()
    assert np.allclose(derivative[fitted, 0], 6.0 * t[fitted] - 1.0, atol=1e-9)
    assert np.allclose(derivative[fitted, 1], 0.0, atol=1e-12)


def test_joint_velocities_unwrap_the_root_yaw() -> None:
    t = np.arange(40) / RATE
    q = np.zeros((t.size, 7))
    q[:, 3] = np.angle(np.exp(1j * (3.0 + 2.0 * t)))  # yaw crossing ±π
    assert np.allclose(mechanics.joint_velocities(q, RATE)[:, 3], 2.0, atol=1e-9)


def test_polygon_margin_and_hull() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [1, 0]], dtype=float)
    hull = mechanics.convex_hull(square)
    assert len(hull) == 4
    assert mechanics.polygon_margin(np.array([0.5, 0.5]), hull) == pytest.approx(0.5)
    assert mechanics.polygon_margin(np.array([0.9, 0.5]), hull) == pytest.approx(0.1)
    assert mechanics.polygon_margin(np.array([2.0, 0.5]), hull) == pytest.approx(-1.0)
    assert mechanics.polygon_margin(np.array([0.0, 1.0]), hull[:2]) < 0
    assert np.isnan(mechanics.polygon_margin(np.zeros(2), np.zeros((0, 2))))


def test_box_distance_and_floor() -> None:
    n = 2
    box = mechanics.Box(
        "step", np.array([0.0, 0.0, 0.1]), np.array([0.5, 0.5, 0.1]),
        np.repeat(np.eye(3)[None], n, 0), np.array([[0.0, 2.0, 0.0], [np.nan] * 3]),
    )
    points = np.array([[[0.0, 2.0, 0.21], [0.0, 0.0, 0.05], [0.0, 2.0, 0.1]]] * n)
    distance, surface = mechanics.surface_distance(points, [box])
    assert distance[0] == pytest.approx([0.01, 0.05, 0.0])
    assert surface[0].tolist() == ["step", "floor", "step"]
    assert surface[1].tolist() == ["floor"] * 3  # the box is not tracked in frame 1


def _truth_take(index: int) -> writer.Take:
    make, _ = writer._motions()[index]
    return make()


def _motion_tables(take: writer.Take) -> dict[str, pa.Table]:
    """root_poses / joint_angles tables of a synthetic take's true configurations."""
    roots, joints = [], []
    for subject in take.subjects:
        q, times, kin = subject.synthesis.q, subject.synthesis.times, subject.kin
        n = len(times)
        base = {"motion_id": [take.motion_id] * n, "subject_id": [subject.subject] * n,
                "frame": np.arange(n, dtype=np.int32), "time_s": times}
        roots.append(tables.to_arrow("root_poses", {
            **base, "x_m": q[:, 0], "y_m": q[:, 1], "z_m": q[:, 2],
            "yaw_rad": q[:, 3], "pitch_rad": q[:, 4], "roll_rad": q[:, 5]}))
        names = kin.coordinate_names[len(ROOT_JOINTS):]
        joints.append(tables.to_arrow("joint_angles", {
            "motion_id": [take.motion_id] * (n * len(names)),
            "subject_id": [subject.subject] * (n * len(names)),
            "frame": np.repeat(base["frame"], len(names)),
            "time_s": np.repeat(times, len(names)),
            "joint": list(names) * n,
            "angle_rad": q[:, len(ROOT_JOINTS):].reshape(-1)}))
    return {"root_poses": pa.concat_tables(roots), "joint_angles": pa.concat_tables(joints),
            "object_poses": tables.empty("object_poses")}


def _analyse(take: writer.Take) -> dict[str, pa.Table]:
    n = len(take.subjects[0].synthesis.times)
    models = {s.subject: s.kin.body for s in take.subjects}
    out, _ = analyse_motion(take.motion_id, RATE, n, _motion_tables(take), models, {})
    return out


@pytest.fixture(scope="module")
def walk() -> tuple[writer.Take, dict[str, pa.Table]]:
    take = _truth_take(0)  # walk_slow
    return take, _analyse(take)


@pytest.fixture(scope="module")
def run() -> tuple[writer.Take, dict[str, pa.Table]]:
    take = _truth_take(5)  # run_forward: flight phases
    return take, _analyse(take)


def _foot_rates(take: writer.Take, contacts: pa.Table) -> tuple[float, float]:
    """(missed, wrong): true contact frames not detected over true contact frames, and
    detected contacts that are not true over detected ones."""
    table = contacts.to_pandas()
    missed = wrong = true = detected = 0
    syn = take.subjects[0].synthesis
    for side in ("l", "r"):
        truth = syn.contacts[side]
        found = table[table.segment == f"{side}_foot"].sort_values("frame")["in_contact"]
        found = found.to_numpy()
        missed += int((truth & ~found).sum())
        wrong += int((~truth & found).sum())
        true += int(truth.sum())
        detected += int(found.sum())
    return missed / true, wrong / detected


@pytest.mark.parametrize("motion", ["walk", "run"])
def test_foot_contacts_against_ground_truth(motion: str, request) -> None:
    take, out = request.getfixturevalue(motion)
    missed, wrong = _foot_rates(take, out["contacts"])
    assert missed < 0.10 and wrong < 0.05, (missed, wrong)
    others = out["contacts"].to_pandas().query("not segment.str.endswith('foot')")
    assert not others["in_contact"].any()  # walking and running: only the feet support


def test_support_phases_walk_and_run(walk, run) -> None:
    poses = walk[1]["support_poses"].to_pandas()
    assert set(poses.kind) == {"double_support", "single_support"}
    assert (poses.duration_s > 0).all()
    assert np.isclose(poses.duration_s.sum(), len(walk[0].subjects[0].synthesis.times) / RATE)
    assert (poses.previous_support.iloc[1:].to_numpy() != poses.support.iloc[1:].to_numpy()).all()
    assert "flight" in set(run[1]["support_poses"].to_pandas().kind)


def test_double_support_query_on_written_tables(walk, tmp_path: Path) -> None:
    path = tmp_path / "support_poses.parquet"
    tables.write_table(str(path), walk[1]["support_poses"])
    first = path.read_bytes()
    tables.write_table(str(path), _analyse(walk[0])["support_poses"])
    assert path.read_bytes() == first  # deterministic
    rows = duckdb.sql(
        f"SELECT DISTINCT motion_id FROM '{path}' "
        "WHERE kind = 'double_support' AND duration_s > 0.3"
    ).fetchall()
    poses = pq.read_table(path).to_pandas()
    long = poses[(poses.kind == "double_support") & (poses.duration_s > 0.3)]
    assert rows == ([("walk_slow",)] if len(long) else [])
    contacts = walk[0].subjects[0].synthesis.contacts
    both = contacts["l"] & contacts["r"]
    assert len(long) == sum(stop - start > 0.3 * RATE
                            for start, stop in mechanics.finite_runs(both))


def test_com_inside_support_polygon_in_quiet_standing() -> None:
    out = _analyse(_truth_take(10))  # pour_cup: standing while pouring
    margin = out["com"]["support_margin_m"].to_numpy()
    assert (margin > 0.02).all(), margin.min()
    poses = out["support_poses"].to_pandas()
    assert poses.support.tolist() == ["l_foot+r_foot"]


def test_com_velocity_matches_com_differences(walk) -> None:
    com = walk[1]["com"].to_pandas()
    xyz = com[["x_m", "y_m", "z_m"]].to_numpy()
    velocity = com[["vx_mps", "vy_mps", "vz_mps"]].to_numpy()
    central = (xyz[2:] - xyz[:-2]) * RATE / 2
    error = np.abs(velocity[1:-1] - central)
    assert error.mean() < 0.002 and error.max() < 0.05  # smoothing: peaks are rounded
    kin = walk[0].subjects[0].kin
    q = walk[0].subjects[0].synthesis.q
    assert np.allclose(xyz[100], pin.centerOfMass(kin.model, kin.new_data(), q[100]), atol=1e-12)


def test_failed_or_unfitted_motions_give_empty_or_unknown_rows(walk) -> None:
    models = {s.subject: s.kin.body for s in walk[0].subjects}
    empty, _ = analyse(Manifest("x", "failed"), {})
    assert all(t.num_rows == 0 and t.schema == tables.TABLES[n].schema for n, t in empty.items())
    recon = _motion_tables(walk[0])
    root = recon["root_poses"]
    x = root["x_m"].to_numpy().copy()
    x[200:230] = np.nan
    recon["root_poses"] = root.set_column(root.schema.get_field_index("x_m"), "x_m", pa.array(x))
    out, _ = analyse_motion("walk_slow", RATE, len(x), recon, models, {})
    poses = out["support_poses"].to_pandas()
    unknown = poses[poses.kind == "unknown"]
    assert unknown[["start_frame", "end_frame"]].values.tolist() == [[200, 229]]
    com = out["com"].to_pandas()
    assert com.x_m.isna().sum() == 30 and com.vx_mps.isna().sum() >= 30


def test_ground_truth_contacts_file(sample_dataset: Path) -> None:
    truth = pq.read_table(sample_dataset / "ground_truth/walk_slow/contacts.parquet").to_pandas()
    angles = pq.read_table(sample_dataset / "ground_truth/walk_slow/joint_angles.parquet")
    left = truth[truth.segment == "l_foot"].sort_values("frame")["in_contact"].to_numpy()
    assert (left == angles["l_foot_contact"].to_numpy()).all()
    assert 0.5 < left.mean() < 0.9


def test_against_mmmtools_stored_com_and_angular_momentum(shared_data: Path) -> None:
    """MMMTools' per-frame CoM and angular momentum (legacy file): CoM trajectories agree up to a
    constant vertical offset; angular momentum is stored in 10⁻³ kg·m²/s (see README)."""
    motion = read_mmm(shared_data / "mmm/motions/legacy_with_com_angmom_mmm.xml")[0]
    kin = build(scale(load_model(), motion.height_m, motion.mass_kg))
    q = mmm_configurations(motion, kin)
    rate = 1.0 / np.diff(motion.pose_times_s).mean()
    dyn = mechanics.dynamics(kin, q, mechanics.joint_velocities(q, rate))
    difference = dyn.com_m - motion.com_m
    assert np.abs(difference[:, :2].mean(axis=0)).max() < 0.005
    assert 0.045 < difference[:, 2].mean() < 0.060  # ours higher: see README
    assert difference.std(axis=0).max() < 0.008
    inner = slice(5, -5)
    ours, stored = dyn.angular_momentum[inner], motion.angular_momentum[inner]
    ratio = np.sqrt((stored**2).mean(axis=0) / (ours**2).mean(axis=0))
    assert ((ratio > 400) & (ratio < 2500)).all(), ratio  # ×1000: 10⁻³ kg·m²/s, plus noise
    correlation = [np.corrcoef(ours[:, i], stored[:, i])[0, 1] for i in range(3)]
    assert correlation[0] > 0.3 and correlation[1] > 0.3 and correlation[2] < -0.3, correlation


def test_joint_positions_are_the_segment_origins(walk) -> None:
    """Joint centres: the pelvis at the root, each child at its segment's origin from its
    parent's (the scaled model's lengths), on the ground truth walk."""
    take, out = walk
    body = take.subjects[0].kin.body
    q = take.subjects[0].synthesis.q
    positions = out["joint_positions"].to_pandas()
    joints = dict(zip(positions.segment, positions.joint, strict=False))
    assert joints["pelvis"] == "root" and joints["l_shank"] == "LK" and joints["r_thigh"] == "RH"
    assert not positions.segment.str.contains("index|thumb|eye").any()
    xyz = {s: g.sort_values("frame")[["x_m", "y_m", "z_m"]].to_numpy()
           for s, g in positions.groupby("segment")}
    assert len(xyz) == 23 and all(len(v) == len(q) for v in xyz.values())
    assert np.allclose(xyz["pelvis"], q[:, :3], atol=1e-12)
    for child in ("l_shank", "r_shank", "l_thigh", "l_forearm", "head"):
        segment = body.segment(child)
        distance = np.linalg.norm(xyz[child] - xyz[segment.parent], axis=1)
        assert np.allclose(distance, np.linalg.norm(segment.origin), atol=1e-9), child
    knee, ankle = xyz["l_shank"], xyz["l_hindfoot"]
    assert (knee[:, 2] > ankle[:, 2]).all() and (ankle[:, 2] > 0).all()  # z up, above the floor
