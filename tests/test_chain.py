"""The compiled kinematic chain against pinocchio (the reference) and the IK problem it solves."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from motiondb.body.chain import Chain, _column_ancestors, _tree_cholesky_solve, lm_solve
from motiondb.body.kinematics import Kinematics, build, marker_jacobian, marker_positions
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.errors import MotionDBError


@pytest.fixture(scope="module")
def kin() -> Kinematics:
    return build(scale(load_model(), 1.80, 80.0), load_marker_sets()["kit"])


def _random_poses(kin: Kinematics, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(kin.lower, -3.0), np.minimum(kin.upper, 3.0)
    return rng.uniform(lower, upper, size=(count, kin.nq))


def test_positions_and_jacobian_equal_pinocchio(kin: Kinematics) -> None:
    chain = Chain.from_kinematics(kin)
    columns = np.arange(kin.nq)
    for q in _random_poses(kin, 5, seed=1):
        np.testing.assert_allclose(chain.positions(q), marker_positions(kin, q), atol=1e-12)
        jac = chain.jacobian(q, columns).reshape(-1, kin.nq)
        np.testing.assert_allclose(jac, marker_jacobian(kin, q), atol=1e-12)


def test_jacobian_of_a_column_subset_is_the_matching_columns(kin: Kinematics) -> None:
    chain = Chain.from_kinematics(kin)
    q = _random_poses(kin, 1, seed=2)[0]
    subset = np.array([0, 4, 10, 33, 70])
    full = marker_jacobian(kin, q).reshape(len(kin.marker_names), 3, kin.nq)
    np.testing.assert_allclose(chain.jacobian(q, subset), full[:, :, subset], atol=1e-12)


def test_unaligned_revolute_axes_are_supported() -> None:
    model = pin.Model()
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    placement = pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.1, 0.0, 0.2]))
    first = model.addJoint(0, pin.JointModelRevoluteUnaligned(*axis), placement, "a")
    second = model.addJoint(first, pin.JointModelPY(), placement, "b")
    frame = model.addFrame(
        pin.Frame("m", second, 0, pin.SE3(np.eye(3), np.array([0.3, -0.1, 0.05])),
                  pin.FrameType.OP_FRAME)
    )
    kin = Kinematics(None, model, ("a", "b"), ("m",), (frame,), {})  # type: ignore[arg-type]
    chain = Chain.from_kinematics(kin)
    q = np.array([0.7, -0.25])
    np.testing.assert_allclose(chain.positions(q), marker_positions(kin, q), atol=1e-14)
    np.testing.assert_allclose(chain.jacobian(q, np.arange(2)).reshape(3, 2),
                               marker_jacobian(kin, q), atol=1e-14)


def test_spherical_joints_are_refused() -> None:
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    kin = Kinematics(None, model, ("ball",), (), (), {})  # type: ignore[arg-type]
    with pytest.raises(MotionDBError, match="ball"):
        Chain.from_kinematics(kin)


def test_lm_kernel_recovers_a_pose_within_bounds(kin: Kinematics) -> None:
    chain = Chain.from_kinematics(kin)
    truth = kin.neutral()
    truth[[0, 1, 3]] = 0.4, -0.2, 0.5
    columns = np.array([0, 1, 2, 3, 4, 5, *range(6, 30)])
    lower, upper = kin.lower[columns], kin.upper[columns]
    truth[columns[6:]] = np.clip(0.3 * np.sin(np.arange(24)), lower[6:], upper[6:])
    target = chain.positions(truth)
    rows = np.arange(len(target))
    q, iterations, _ = lm_solve(
        chain.arrays(), kin.neutral(), columns, chain.marker_columns(columns), rows, target,
        np.ones(len(rows)), np.zeros(len(columns)), lower, upper, 100, 1e-10, 1e-12, 1e-3,
    )
    assert iterations > 1
    assert np.abs(chain.positions(q) - target).max() < 1e-6
    # a bound the markers would pull past holds
    upper = upper.copy()
    upper[2] = truth[2] - 0.05
    q, _, _ = lm_solve(
        chain.arrays(), kin.neutral(), columns, chain.marker_columns(columns), rows, target,
        np.ones(len(rows)), np.zeros(len(columns)), lower, upper, 100, 1e-10, 1e-12, 1e-3,
    )
    assert q[2] == pytest.approx(upper[2])


def test_tree_cholesky_equals_a_dense_solve(kin: Kinematics) -> None:
    """JᵀJ of a tree couples a joint only with its ancestors: the fill-free factorisation from
    the leaves solves it exactly, with a held variable's unit row and column too."""
    chain = Chain.from_kinematics(kin)
    columns = np.array([0, 1, 2, 3, 4, 5, *range(6, 40)])
    ancestors = _column_ancestors(chain.parent, columns)
    q = _random_poses(kin, 1, seed=4)[0]
    jac = chain.jacobian(q, columns).reshape(-1, len(columns))
    hessian = jac.T @ jac + np.diag(np.full(len(columns), 1e-6))
    related = np.eye(len(columns), dtype=bool)
    for c, row in enumerate(ancestors):
        related[c, row[row >= 0]] = related[row[row >= 0], c] = True
    assert np.abs(hessian[~related]).max() == 0.0
    hessian[9, :] = hessian[:, 9] = 0.0
    hessian[9, 9] = 1.0
    rhs = np.random.default_rng(5).normal(size=len(columns))
    x, ok = _tree_cholesky_solve(hessian.copy(), rhs, ancestors)
    assert ok
    np.testing.assert_allclose(x, np.linalg.solve(hessian, rhs), rtol=1e-8, atol=1e-10)
    _, ok = _tree_cholesky_solve(-hessian, rhs, ancestors)
    assert not ok
