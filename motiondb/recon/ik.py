"""Marker-based inverse kinematics on a scaled body model.

Per frame, minimise f(x) = Σ wᵢ ‖uᵢ − vᵢ(x)‖² over x = (root position, root rotation, the
active joints), with joint limits as box constraints; markers missing in a frame drop out of
the sum. Two solvers:

- ``lm`` (default): bounded Levenberg–Marquardt with the analytic marker Jacobian, warm-started
  from a (damped) velocity prediction of the frame from the two before; variables at a bound
  whose step points outward are held there.
- ``subplex``: NLopt's LN_SBPLX (derivative-free), the seed paper's method, kept as reference.

The first frame, and every frame after a gap longer than ``reinit_gap_s``, starts from a rigid
fit of the root to the pelvis markers (Kabsch), then a staged solve (root and trunk, then all);
both solvers share this initialisation, and each then tracks from its own previous frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import nlopt
import numpy as np
import pinocchio as pin

from motiondb.body.chain import Chain, lm_solve
from motiondb.body.kinematics import Kinematics
from motiondb.errors import MotionDBError
from motiondb.resources import default_config

SOLVERS = ("lm", "subplex")
WARM_STARTS = ("previous", "velocity")
_TRUNK_PREFIXES = ("BP", "BT", "LH", "RH")
INITIAL_DAMPING = 1e-3  # Marquardt's λ (the diagonal scaled by 1 + λ) of a cold start
MAX_CARRIED_DAMPING = 1.0


@dataclass(frozen=True)
class IKOptions:
    """Solver settings; tolerances in metres (marker error) and radians (step). Defaults of
    the configurable ones: ``ik`` in config/config.yaml."""

    solver: str = default_config()["ik"]["solver"]
    joint_set: str = default_config()["ik"]["joint_set"]
    weights: Mapping[str, float] = field(
        default_factory=lambda: dict(default_config()["ik"]["marker_weights"]))
    max_iterations: int = 30
    regularisation: float = 1e-6  # m² per rad²: pulls joints that markers cannot see to zero
    step_tolerance: float = 1e-5
    cost_tolerance: float = 1e-4
    min_markers_fraction: float = 0.5
    reinit_gap_s: float = 0.25
    warm_start: str = "velocity"  # see Solver.fit
    # share of the last frame-to-frame change the velocity warm start extrapolates: at 1 the
    # split of a trunk twist between BP and BT (which markers cannot see) drifts to the limits
    velocity_gain: float = 0.5
    subplex_max_evaluations: int = 20000
    subplex_xtol: float = 1e-5


@dataclass(frozen=True)
class FrameFit:
    """Per-frame result of a fit: configurations (n, nq; NaN rows where not fitted) and quality."""

    q: np.ndarray
    mean_error_m: np.ndarray
    max_error_m: np.ndarray
    markers_used: np.ndarray
    iterations: np.ndarray
    errors_m: np.ndarray  # (n, n_markers), NaN where the marker was missing or frame not fitted

    @property
    def fitted(self) -> np.ndarray:
        """Frames with a solution."""
        return np.isfinite(self.q[:, 0])


def active_coordinates(kin: Kinematics, joint_set: Sequence[str]) -> np.ndarray:
    """Indices in q of the root coordinates and the named joints."""
    index = {n: i for i, n in enumerate(kin.coordinate_names)}
    return np.array(list(range(6)) + sorted(index[n] for n in joint_set))


def rigid_fit(
    model_points: np.ndarray, observed: np.ndarray, weights: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R and translation t minimising Σ w ‖R·a + t − b‖² (weighted Kabsch)."""
    w = np.ones(len(model_points)) if weights is None else weights
    w = w / w.sum()
    ca, cb = w @ model_points, w @ observed
    h = (model_points - ca).T @ ((observed - cb) * w[:, None])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, cb - rotation @ ca


class Solver:
    """Frame-by-frame marker IK for one subject on one kinematic model."""

    def __init__(self, kin: Kinematics, options: IKOptions | None = None) -> None:
        self.kin = kin
        self.options = options or IKOptions()
        if self.options.solver not in SOLVERS:
            raise MotionDBError(
                f"unknown IK solver {self.options.solver!r}; known: {', '.join(SOLVERS)}"
            )
        if self.options.warm_start not in WARM_STARTS:
            raise MotionDBError(
                f"unknown IK warm start {self.options.warm_start!r}; "
                f"known: {', '.join(WARM_STARTS)}"
            )
        self.chain = Chain.from_kinematics(kin)
        self._chain_arrays = self.chain.arrays()
        self.active = active_coordinates(kin, kin.body.joint_set(self.options.joint_set))
        self.lower = kin.lower[self.active]
        self.upper = kin.upper[self.active]
        # the root's angles are unbounded: warm starts keep them continuous over full turns
        self.lower[3:6], self.upper[3:6] = -np.inf, np.inf
        own = kin.marker_weights or (1.0,) * len(kin.marker_names)
        self.weights = np.array([w * self.options.weights.get(n, 1.0)
                                 for n, w in zip(kin.marker_names, own, strict=True)])
        self._sqrt_weights = np.sqrt(self.weights)
        names = [kin.coordinate_names[i] for i in self.active]
        self.trunk = np.array(
            [i for i, n in enumerate(names) if i < 6 or n.startswith(_TRUNK_PREFIXES)]
        )
        pelvis = [
            i
            for i, m in enumerate(kin.marker_names)
            if kin.model.frames[kin.marker_frames[i]].parentJoint
            == kin.model.frames[kin.segment_frames["pelvis"]].parentJoint
        ]
        self.pelvis_markers = np.array(pelvis, dtype=int)
        neutral = kin.neutral()
        neutral[:6] = 0.0
        self.pelvis_local = self.chain.positions(neutral)[self.pelvis_markers]
        self.last_damping = INITIAL_DAMPING
        self._marker_columns = {
            "all": self.chain.marker_columns(self.active),
            "trunk": self.chain.marker_columns(self.active[self.trunk]),
        }

    # --- one frame ---------------------------------------------------------------------------

    def _cost(self, q: np.ndarray, observed: np.ndarray, visible: np.ndarray) -> float:
        residual = observed[visible] - self.chain.positions(q)[visible]
        return float(self.weights[visible] @ np.einsum("ij,ij->i", residual, residual))

    def initial_pose(self, observed: np.ndarray, visible: np.ndarray) -> np.ndarray | None:
        """Neutral pose with the root rigidly fitted to the visible pelvis markers."""
        seen = visible[self.pelvis_markers]
        if seen.sum() < 3:
            return None
        rotation, translation = rigid_fit(
            self.pelvis_local[seen], observed[self.pelvis_markers[seen]]
        )
        q = self.kin.neutral()
        q[:3] = translation
        roll, pitch, yaw = pin.rpy.matrixToRpy(rotation)
        q[3:6] = (yaw, pitch, roll)
        return q

    def solve_lm(
        self,
        q0: np.ndarray,
        observed: np.ndarray,
        visible: np.ndarray,
        trunk_only: bool = False,
        iterations: int | None = None,
        damping: float = INITIAL_DAMPING,
    ) -> tuple[np.ndarray, int]:
        """Bounded Levenberg–Marquardt from q0 on the active coordinates (or only the root
        and trunk ones), in the compiled kernel :func:`motiondb.body.chain.lm_solve`.

        One linearisation per iteration: the pass that evaluates a step also linearises for
        the next; a step that raises the cost is undone and the damping increased, one that
        lowers it divides the damping by 3. Variables at a bound whose gradient points outward
        are held there for the step. The damping it ends with is kept in ``last_damping``.
        """
        if trunk_only:
            columns, chains = self.active[self.trunk], self._marker_columns["trunk"]
            lower, upper = self.lower[self.trunk], self.upper[self.trunk]
        else:
            columns, chains = self.active, self._marker_columns["all"]
            lower, upper = self.lower, self.upper
        rows = np.flatnonzero(visible)
        prior = np.where(columns >= 6, self.options.regularisation, 0.0)
        q, done, self.last_damping = lm_solve(
            self._chain_arrays, np.asarray(q0, dtype=float), columns, chains, rows,
            np.ascontiguousarray(observed[rows]), self._sqrt_weights[rows], prior, lower, upper,
            iterations or self.options.max_iterations, self.options.step_tolerance,
            self.options.cost_tolerance, damping,
        )
        return q, int(done)

    def solve_subplex(
        self, q0: np.ndarray, observed: np.ndarray, visible: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """NLopt LN_SBPLX from q0 on the active coordinates (the seed paper's method)."""
        columns = self.active
        q = q0.copy()
        evaluations = 0

        def objective(x: np.ndarray, _grad: np.ndarray) -> float:
            nonlocal evaluations
            evaluations += 1
            q[columns] = x
            return self._cost(q, observed, visible)

        start = np.clip(q0[columns], self.lower, self.upper)
        opt = nlopt.opt(nlopt.LN_SBPLX, columns.size)
        # finite bounds (Subplex sizes its first steps from them): a turn either way at the root
        opt.set_lower_bounds(np.where(np.isfinite(self.lower), self.lower, start - np.pi))
        opt.set_upper_bounds(np.where(np.isfinite(self.upper), self.upper, start + np.pi))
        opt.set_min_objective(objective)
        opt.set_xtol_abs(self.options.subplex_xtol)
        opt.set_maxeval(self.options.subplex_max_evaluations)
        try:
            best = opt.optimize(start)
        except nlopt.RoundoffLimited:
            best = start if opt.last_optimum_value() is None else q[columns]
        q[columns] = best
        return q, evaluations

    def solve_frame(
        self,
        observed: np.ndarray,
        visible: np.ndarray,
        previous: np.ndarray | None,
        damping: float = INITIAL_DAMPING,
    ) -> tuple[np.ndarray | None, int]:
        """Fit one frame; ``previous`` is the warm start (None: initialise from the pelvis),
        ``damping`` LM's initial damping from it."""
        start = previous
        if start is None:
            start = self.initial_pose(observed, visible)
            if start is None:
                return None, 0
            start, _ = self.solve_lm(start, observed, visible, trunk_only=True, iterations=50)
            q, n = self.solve_lm(start, observed, visible, iterations=100)
            if self.options.solver == "lm":
                return q, n
            start = q  # both solvers share the initialisation; subplex then tracks on its own
        if self.options.solver == "subplex":
            return self.solve_subplex(start, observed, visible)
        return self.solve_lm(start, observed, visible, damping=damping)

    # --- a trajectory ------------------------------------------------------------------------

    def predict(self, before: np.ndarray, last: np.ndarray) -> np.ndarray:
        """Warm start for the frame after two consecutive fits: ``last + g·(last − before)``
        (g: ``IKOptions.velocity_gain``), the active joints clipped to their limits."""
        q = last + self.options.velocity_gain * (last - before)
        q[self.active] = np.clip(q[self.active], self.lower, self.upper)
        return q

    def fit(self, markers: np.ndarray, rate_hz: float) -> FrameFit:
        """Fit every frame of ``markers`` (n, n_markers, 3; NaN = missing), in the model's
        marker order.

        Tracking warm start (``IKOptions.warm_start``): ``previous`` starts each frame from the
        last fitted pose with LM's initial damping; ``velocity`` (default) from the pose
        :meth:`predict` extrapolates from the two frames before (the last pose if either was
        not fitted) and the damping LM last accepted a step with, so frames of large residuals
        (a model that does not fit the subject) do not repeat the same rejected steps. After a
        gap longer than ``reinit_gap_s`` both start cold (see :meth:`solve_frame`).
        """
        n, m = markers.shape[:2]
        if m != len(self.kin.marker_names):
            raise MotionDBError(f"expected {len(self.kin.marker_names)} marker columns, got {m}")
        q_out = np.full((n, self.kin.nq), np.nan)
        errors = np.full((n, m), np.nan)
        iterations = np.zeros(n, dtype=np.int32)
        used = np.zeros(n, dtype=np.int32)
        previous: np.ndarray | None = None
        last_fit = -np.inf
        needed = max(3, int(np.ceil(self.options.min_markers_fraction * m)))
        for k in range(n):
            visible = np.isfinite(markers[k]).all(axis=1)
            used[k] = visible.sum()
            if used[k] < needed:
                continue
            if previous is not None and (k - last_fit) / rate_hz > self.options.reinit_gap_s:
                previous = None
            start, damping = previous, INITIAL_DAMPING
            if previous is not None and self.options.warm_start == "velocity":
                # the last frame's damping before its final division by 3 (an accepted step)
                damping = min(3.0 * self.last_damping, MAX_CARRIED_DAMPING)
                if k >= 2 and last_fit == k - 1 and np.isfinite(q_out[k - 2, 0]):
                    start = self.predict(q_out[k - 2], previous)
            q, iterations[k] = self.solve_frame(markers[k], visible, start, damping)
            if q is None:
                continue
            q_out[k] = q
            distance = np.linalg.norm(markers[k] - self.chain.positions(q), axis=1)
            errors[k, visible] = distance[visible]
            previous, last_fit = q, k
        finite = np.isfinite(errors)
        count = finite.sum(axis=1)
        total = np.where(finite, errors, 0.0).sum(axis=1)
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        worst = np.where(count > 0, np.where(finite, errors, -np.inf).max(axis=1), np.nan)
        return FrameFit(q_out, mean, worst, used, iterations, errors)
