"""Subject calibration: per-segment length scale factors and virtual-marker offsets.

The seed paper scales the MMM model by body height only. :func:`calibrate` refines a scaled
model for one subject from a few frames of marker data: a static trial when one is given, else
``frames`` frames of the motion chosen for visibility and pose diversity
(:func:`select_frames`).

Unknowns
    - one length scale factor per *scale group* (:func:`scale_groups`); by default left and
      right segments share a factor (thigh, shank, foot, shoulder girdle, upper arm, forearm,
      hand) and the trunk has pelvis, trunk (lumbar + thorax) and head (neck + head) factors;
      ``symmetric=False`` gives each side its own factor. A segment's factor stretches its
      child joint origins, centre of mass and markers (:func:`motiondb.body.model.scale` with
      ``segment_lengths``); segments not named in the table (fingers, eyes, midfoot, toes)
      follow their parent's group.
    - a 3-D change δ (m, segment frame) of every virtual marker's position relative to the
      model's own placement *at the calibrated scale* (offset × segment.marker_scale);
    - the pose (root + the ``IKOptions.joint_set`` joints) of every calibration frame.

Cost (maximum a posteriori, all terms squared and summed)
    Σ wᵢ‖vᵢ(q, s, δ) − uᵢ‖²/σ² + r·Σ q_joint²/σ² + Σ (s − 1)²/σₛ² + Σ δ²/σ_δ²

with σ = ``marker_noise_m`` (marker and soft-tissue error), σₛ = ``scale_prior``,
σ_δ = ``offset_prior_m`` and r the IK regularisation; bounds: joint limits,
``scale_bounds`` and ±``offset_bound_m`` on each coordinate of δ.

Algorithm
    Bounded Levenberg–Marquardt on the global unknowns (s, δ) with the poses projected out
    (variable projection, as in bundle adjustment): the Gauss–Newton normal equations of all
    unknowns have one block per frame (its pose) coupled only through the global block, so a
    step eliminates the pose blocks by a Schur complement and solves a system of size
    n_groups + 3·n_markers; the poses are then re-fitted frame by frame (bounded LM) at the
    trial (s, δ), starting from the step's linear prediction, and the trial is kept if the
    total cost fell (else the damping grows). Derivatives are analytic: pose columns from
    pinocchio's joint Jacobians, δ columns are the segment rotations, and a scale factor moves
    every marker below a child joint origin of its group by R_parent·origin and the group's
    own markers by R_segment·offset. The scaled geometry is applied by rewriting the joint
    placements of one private pinocchio model (no rebuild per step). Variables at a bound whose
    step points outward are held there. Start: s = 1, δ = 0 and frame-by-frame IK on the input
    model (:class:`motiondb.recon.ik.Solver`); frames that IK leaves with ``outlier_factor`` × the
    median error (swapped labels, a failed start) are dropped. Stop: relative cost decrease
    below ``tolerance``. No randomness: the result is deterministic.

    The loops are hand-written on purpose: the same variable projection on
    ``scipy.optimize.least_squares`` (trf with bounds, these Jacobians, linearly predicted
    warm starts) reached the same held-out errors (within 1 %) in 2.4–9.5× the CPU time (an SVD
    and solver overhead in every iteration of the many small pose fits, and a trust region
    that approaches the bounds the offsets end on only slowly).

The result carries a body model built by :func:`motiondb.body.model.scale` (``segment_lengths``) and
a marker set with the usual offset semantics (fractions of body height in the segment frame,
multiplied by ``segment.marker_scale``), so ``kinematics.build(cal.body, cal.markers)`` and
:class:`motiondb.recon.ik.Solver` use them unchanged.

Identifiability: a scale factor is seen through the joint centres (child origins) it moves,
which needs the joints to rotate in the calibration frames; a static trial only constrains
scale and offsets together and leaves the split to the priors. The factor of a terminal
segment (head, hands) is seen only through the spread of its markers. Marker changes that a
change of joint angles reproduces in every frame are invisible and left to the prior (which
spreads them over the segment's markers): a common rotation of the markers of a segment
without marked children about its joint (head, hands, toes), and the lone marker of a segment
(LSHO/RSHO on the clavicles) moving about its joint.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.compute as pc

from motiondb.body import kinematics
from motiondb.body.model import BodyModel, MarkerSet, load_model, scale
from motiondb.errors import MotionDBError
from motiondb.recon.ik import IKOptions, Solver, active_coordinates, rigid_fit

GROUP_TABLE: Mapping[str, tuple[str, ...]] = {
    "pelvis": ("pelvis",),
    "trunk": ("abdomen", "thorax"),
    "head": ("neck", "head"),
    "shoulder": ("l_clavicle", "r_clavicle"),
    "upper_arm": ("l_upper_arm", "r_upper_arm"),
    "forearm": ("l_forearm", "r_forearm"),
    "hand": ("l_hand", "r_hand"),
    "thigh": ("l_thigh", "r_thigh"),
    "shank": ("l_shank", "r_shank"),
    "foot": ("l_hindfoot", "r_hindfoot"),
}
"""Default scale groups of the MMM model (symmetric); unnamed segments follow their parent."""

_SIDES = ("l_", "r_")


@dataclass(frozen=True)
class CalibrationOptions:
    """Settings of :func:`calibrate`; lengths in metres, scale factors dimensionless."""

    symmetric: bool = True
    groups: Mapping[str, Sequence[str]] | None = None  # explicit groups; others stay at 1
    fit_scales: bool = True
    fit_offsets: bool = True
    scale_bounds: tuple[float, float] = (0.85, 1.15)
    offset_bound_m: float = 0.04
    scale_prior: float = 0.05  # standard deviation of a factor around 1
    offset_prior_m: float = 0.02  # standard deviation of each offset coordinate change
    marker_noise_m: float = 0.005  # standard deviation of marker error (incl. soft tissue)
    max_iterations: int = 60
    tolerance: float = 1e-4  # relative cost decrease that ends the iterations
    min_visible: float = 0.9  # preferred fraction of visible markers in a calibration frame
    min_separation_s: float = 0.1  # least time between two calibration frames
    max_candidates: int = 3000  # frames scanned by the selection (evenly thinned beyond)
    outlier_factor: float = 3.0  # frames whose first IK error exceeds this × median are dropped
    ik: IKOptions = field(default_factory=IKOptions)


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate`.

    ``scale_factors``: by scale group; ``segment_scales``: the factor of every segment (1 for
    segments in no group). ``offset_changes_m``: per marker, the change δ (m, segment frame) of
    its position relative to the input marker's placement at the calibrated scale; the total
    change of the marker position is ``local_shift_m``. ``error_before_m`` and
    ``error_after_m``: mean marker error of frame-by-frame IK (:class:`~motiondb.recon.ik.Solver`)
    on the calibration frames with the input and the calibrated model. ``frames``: indices of
    the calibration frames in ``static`` (``source == "static"``) or in the motion;
    ``poses``: their configurations on the calibrated model (len(frames), nq).
    ``at_bounds``: scale groups and markers (any coordinate of δ) stopped by a bound — the
    data asked for more than the bounds allow.
    """

    body: BodyModel
    markers: MarkerSet
    scale_factors: Mapping[str, float]
    segment_scales: Mapping[str, float]
    offset_changes_m: Mapping[str, tuple[float, float, float]]
    local_shift_m: Mapping[str, tuple[float, float, float]]
    groups: Mapping[str, tuple[str, ...]]
    error_before_m: float
    error_after_m: float
    frames: tuple[int, ...]
    source: str
    poses: np.ndarray
    iterations: int
    at_bounds: tuple[str, ...]


# --- scale groups and the calibrated model ------------------------------------------------------


def scale_groups(body: BodyModel, symmetric: bool = True) -> dict[str, tuple[str, ...]]:
    """Scale groups of ``body``: :data:`GROUP_TABLE` with every unnamed segment in its parent's
    group; with ``symmetric=False`` the left/right groups split into ``l_<group>`` and
    ``r_<group>`` (the eyes stay with the head)."""
    named = {s: g for g, segments in GROUP_TABLE.items() for s in segments}
    group_of: dict[str, str] = {}
    for segment in body.segments:
        group = named.get(segment.name)
        if group is None:
            if segment.parent is None or segment.parent not in group_of:
                continue
            group = group_of[segment.parent]
        group_of[segment.name] = group
    sided = {g for g, members in GROUP_TABLE.items() if all(s.startswith(_SIDES) for s in members)}
    groups: dict[str, list[str]] = {}
    for segment in body.segments:
        group = group_of.get(segment.name)
        if group is None:
            continue
        if not symmetric and group in sided:
            group = segment.name[:2] + group
        groups.setdefault(group, []).append(segment.name)
    return {g: tuple(s) for g, s in groups.items()}


def _normalised(body: BodyModel) -> BodyModel:
    """The reference model (height 1, mass 1) that :func:`scale` maps onto ``body``."""
    own = {s.name: s.marker_scale for s in body.segments}
    segments = []
    for s in body.segments:
        parent = own[s.parent] if s.parent else body.height
        segments.append(
            replace(
                s,
                origin=tuple(v / parent for v in s.origin),
                length=s.length / own[s.name],
                gyration_length=s.gyration_length / own[s.name],
                mass=s.mass / body.mass,
                com=tuple(v / own[s.name] for v in s.com),
                marker_scale=1.0,
            )
        )
    return replace(body, segments=tuple(segments), height=1.0, mass=1.0)


def calibrated_model(
    body: BodyModel,
    markers: MarkerSet,
    segment_scales: Mapping[str, float],
    offset_changes_m: Mapping[str, Sequence[float]] | None = None,
) -> tuple[BodyModel, MarkerSet]:
    """``body`` with segment lengths × ``segment_scales`` (through :func:`scale`) and ``markers``
    moved by ``offset_changes_m`` (m, segment frame, on top of the scaled placement)."""
    lengths = {s.name: s.length * float(segment_scales.get(s.name, 1.0)) for s in body.segments}
    calibrated = scale(_normalised(body), body.height, body.mass, segment_lengths=lengths)
    changes = offset_changes_m or {}
    moved = []
    for marker in markers.markers:
        delta = np.asarray(changes.get(marker.name, (0.0, 0.0, 0.0)), dtype=float)
        metres = calibrated.segment(marker.segment).marker_scale
        offset = np.asarray(marker.offset) + delta / metres
        moved.append(replace(marker, offset=tuple(float(v) for v in offset)))
    description = f"{markers.description} (subject-calibrated)".strip()
    return calibrated, replace(markers, description=description, markers=tuple(moved))


# --- frame selection ----------------------------------------------------------------------------


def select_frames(
    kin: kinematics.Kinematics,
    observed: np.ndarray,
    count: int,
    rate_hz: float,
    options: CalibrationOptions | None = None,
) -> np.ndarray:
    """Indices (ascending) of up to ``count`` frames for calibration.

    Candidates see at least 3 pelvis markers and ``min_visible`` of all markers (relaxed to the
    IK minimum when too few do). The markers are expressed in the pelvis frame (rigid fit of
    the model's pelvis markers), which removes the root motion; then greedy farthest-point
    sampling picks frames whose pose differs most from those already chosen (RMS distance over
    markers seen in both, times the visible fraction), starting from the best-visible frame and
    keeping ``min_separation_s`` between chosen frames while enough frames allow it.
    """
    options = options or CalibrationOptions()
    observed = np.asarray(observed, dtype=float)
    n, m = observed.shape[:2]
    solver = Solver(kin, options.ik)
    visible = np.isfinite(observed).all(axis=2)
    counts = visible.sum(axis=1)
    pelvis = solver.pelvis_markers
    stride = max(1, int(np.ceil(n / options.max_candidates)))
    scanned = np.arange(0, n, stride)
    pelvis_ok = visible[scanned][:, pelvis].sum(axis=1) >= 3
    needed = max(3, int(np.ceil(options.ik.min_markers_fraction * m)))
    preferred = max(needed, int(np.ceil(options.min_visible * m)))
    candidates = scanned[pelvis_ok & (counts[scanned] >= preferred)]
    if len(candidates) < count:
        candidates = scanned[pelvis_ok & (counts[scanned] >= needed)]
    if len(candidates) == 0:
        best = int(counts.max(initial=0))
        raise MotionDBError(
            f"no frame sees enough markers for calibration: at least {needed} of the {m} "
            f"markers including 3 of the pelvis are needed, the best of {n} frames sees {best}")
    local = np.full((len(candidates), m, 3), np.nan)
    for i, k in enumerate(candidates):
        seen = visible[k, pelvis]
        rotation, translation = rigid_fit(solver.pelvis_local[seen], observed[k, pelvis[seen]])
        local[i] = (observed[k] - translation) @ rotation
    seen = np.isfinite(local[:, :, 0])
    filled = np.where(seen[:, :, None], local, 0.0)
    quality = counts[candidates] / m
    separation = options.min_separation_s * rate_hz
    chosen = [int(np.argmax(counts[candidates]))]
    nearest = np.full(len(candidates), np.inf)
    while len(chosen) < min(count, len(candidates)):
        last = chosen[-1]
        both = seen & seen[last]
        squared = (((filled - filled[last]) ** 2).sum(axis=2) * both).sum(axis=1)
        distance = np.sqrt(squared / np.maximum(both.sum(axis=1), 1))
        distance[both.sum(axis=1) < 3] = np.inf
        nearest = np.minimum(nearest, distance)
        score = nearest * quality
        score[chosen] = -np.inf
        close = np.abs(candidates[:, None] - candidates[chosen][None, :]).min(axis=1)
        spaced = np.where(close < separation, -np.inf, score)
        best = int(np.argmax(spaced if (spaced > -np.inf).any() else score))
        chosen.append(best)
    return np.sort(candidates[chosen])


# --- the joint least-squares problem ------------------------------------------------------------


class _Problem:
    """Residuals and Gauss–Newton blocks of the calibration cost on one pinocchio model."""

    def __init__(
        self,
        kin: kinematics.Kinematics,
        marker_segment: Sequence[str],
        groups: Mapping[str, tuple[str, ...]],
        observed: np.ndarray,
        poses: np.ndarray,
        options: CalibrationOptions,
    ) -> None:
        body = kin.body
        model = kinematics.build(body, None).model  # private copy: its placements get rewritten
        self.model, self.data = model, model.createData()
        self.options = options
        self.observed = observed
        self.visible = np.isfinite(observed).all(axis=2)
        self.template = poses.copy()
        self.active = active_coordinates(kin, body.joint_set(options.ik.joint_set))
        self.lower_q = kin.lower[self.active]
        self.upper_q = kin.upper[self.active]
        self.sigma = options.marker_noise_m
        regularisation = np.where(self.active >= 6, options.ik.regularisation, 0.0)
        self.joint_prior = regularisation / self.sigma**2
        weights = np.array([options.ik.weights.get(n, 1.0) for n in kin.marker_names])
        self.marker_weight = np.sqrt(weights) / self.sigma

        names = [s.name for s in body.segments]
        index = {name: i for i, name in enumerate(names)}
        group_names = list(groups) if options.fit_scales else []
        self.n_groups = len(group_names)
        group_of = np.full(len(names), -1)
        for g, name in enumerate(group_names):
            for segment in groups[name]:
                group_of[index[segment]] = g
        # child joint origins that a scale factor stretches: those of non-root segments
        self.children = []  # (first joint id, parent joint id, rotation, origin, parent group)
        for s in body.segments:
            if s.parent is None:
                continue
            if not s.joints:
                raise MotionDBError(f"segment {s.name!r} has no joint: cannot scale its origin")
            first = model.getJointId(s.joints[0].name)
            placement = model.jointPlacements[first]
            self.children.append(
                (first, model.parents[first], placement.rotation.copy(),
                 placement.translation.copy(), group_of[index[s.parent]])
            )
        self.n_markers = len(kin.marker_names)
        frames = kin.marker_frames
        self.marker_joint = np.array([kin.model.frames[f].parentJoint for f in frames])
        self.base_local = np.array([kin.model.frames[f].placement.translation for f in frames])
        self.marker_group = np.array([group_of[index[n]] for n in marker_segment])
        # chain[m, c]: child c's origin lies between the root and marker m
        ancestors = {}
        for s in body.segments:
            ancestors[s.name] = ({s.name} | ancestors[s.parent]) if s.parent else set()
        child_names = [s.name for s in body.segments if s.parent is not None]
        self.chain = np.array(
            [[c in ancestors[n] for c in child_names] for n in marker_segment], dtype=float
        )
        child_group = np.array([c[4] for c in self.children])
        self.child_origins = np.array([c[3] for c in self.children])
        self.child_onehot = np.zeros((len(self.children), self.n_groups))
        self.own_onehot = np.zeros((self.n_markers, self.n_groups))
        for c, g in enumerate(child_group):
            if g >= 0:
                self.child_onehot[c, g] = 1.0
        for i, g in enumerate(self.marker_group):
            if g >= 0:
                self.own_onehot[i, g] = 1.0
        joints = {int(j) for j in self.marker_joint} | {c[1] for c in self.children}
        self.needed_joints = sorted(joints)
        slot = {j: i for i, j in enumerate(self.needed_joints)}
        self.marker_slot = np.array([slot[int(j)] for j in self.marker_joint])
        self.parent_slot = np.array([slot[c[1]] for c in self.children])
        support = np.zeros((self.n_markers, model.nv), dtype=bool)
        for i, joint in enumerate(self.marker_joint):
            for j in model.supports[int(joint)]:
                if j > 0:
                    support[i, model.joints[j].idx_v] = True
        self.support = support[:, self.active]
        self.n_offsets = 3 * self.n_markers if options.fit_offsets else 0
        self.n_global = self.n_groups + self.n_offsets
        lo, hi = options.scale_bounds
        b = options.offset_bound_m
        self.lower_y = np.concatenate([np.full(self.n_groups, lo), np.full(self.n_offsets, -b)])
        self.upper_y = np.concatenate([np.full(self.n_groups, hi), np.full(self.n_offsets, b)])
        self.prior_y = np.concatenate([
            np.full(self.n_groups, options.scale_prior**-2.0),
            np.full(self.n_offsets, options.offset_prior_m**-2.0),
        ])
        self.centre_y = np.concatenate([np.ones(self.n_groups), np.zeros(self.n_offsets)])

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scale factor per segment group (with a trailing 1 for "no group") and δ (m, 3)."""
        factors = np.append(y[: self.n_groups], 1.0)
        delta = (
            y[self.n_groups :].reshape(-1, 3)
            if self.n_offsets
            else np.zeros((self.n_markers, 3))
        )
        return factors, delta

    def _apply(self, factors: np.ndarray) -> None:
        for first, _parent, rotation, origin, group in self.children:
            self.model.jointPlacements[first] = pin.SE3(rotation, origin * factors[group])

    def local(self, y: np.ndarray) -> np.ndarray:
        """Marker positions in their segment frames (m, 3) for the global unknowns y."""
        factors, delta = self.split(y)
        return self.base_local * factors[self.marker_group][:, None] + delta

    def _frame(
        self, k: int, z: np.ndarray, local: np.ndarray, jacobian: bool, pose_only: bool = False
    ) -> tuple[np.ndarray, float, tuple[np.ndarray, ...] | None]:
        """Weighted residuals (v, 3) of frame k's visible markers, its cost (with the joint
        prior) and, with ``jacobian``, their derivatives (weighted): poses (v, 3, n_active),
        then unless ``pose_only`` scale factors (v, 3, n_groups) and marker offsets (v, 3, 3:
        the segment rotations)."""
        q = self.template[k].copy()
        q[self.active] = z
        visible = self.visible[k]
        if jacobian:
            pin.computeJointJacobians(self.model, self.data, q)
        else:
            pin.forwardKinematics(self.model, self.data, q)
        frames = np.array([self.data.oMi[j].homogeneous for j in self.needed_joints])
        rotation = frames[self.marker_slot, :3, :3][visible]
        translation = frames[self.marker_slot, :3, 3][visible]
        points = np.einsum("mij,mj->mi", rotation, local[visible]) + translation
        weight = self.marker_weight[visible][:, None]
        residual = (points - self.observed[k, visible]) * weight
        cost = float((residual**2).sum() + self.joint_prior @ z**2)
        if not jacobian:
            return residual, cost, None
        twist = np.asarray(self.data.J)[:, self.active]
        (vx, vy, vz), (wx, wy, wz) = twist[:3], twist[3:]
        px, py, pz = (points[:, i, None] for i in range(3))
        j_q = np.stack(
            [vx + wy * pz - wz * py, vy + wz * px - wx * pz, vz + wx * py - wy * px], axis=1
        ) * (self.support[visible] * weight)[:, None, :]
        if pose_only:
            return residual, cost, (j_q,)
        d_scale = np.zeros((visible.sum(), 3, self.n_groups))
        if self.n_groups:
            parents = frames[self.parent_slot, :3, :3]
            moved = np.einsum("cij,cj->ci", parents, self.child_origins)
            by_group = np.einsum("ci,cg->cgi", moved, self.child_onehot)
            d_scale = np.einsum("mc,cgi->mig", self.chain[visible], by_group)
            own = np.einsum("mij,mj->mi", rotation, self.base_local[visible])
            d_scale += own[:, :, None] * self.own_onehot[visible][:, None, :]
            d_scale *= weight[:, :, None]
        return residual, cost, (j_q, d_scale, rotation * weight[:, :, None])

    def fit_poses(
        self, z: np.ndarray, y: np.ndarray, iterations: int = 25
    ) -> tuple[np.ndarray, float]:
        """Frame-by-frame bounded Levenberg–Marquardt of the poses for fixed (s, δ) from z;
        returns the poses and the total cost (with the priors on s and δ)."""
        factors, _ = self.split(y)
        self._apply(factors)
        local = self.local(y)
        fitted = np.empty_like(z)
        total = float(((y - self.centre_y) ** 2 * self.prior_y).sum())
        for k in range(len(z)):
            x = np.clip(z[k], self.lower_q, self.upper_q)
            best_x, best_cost, best = x, np.inf, None
            damping = 1e-3
            for _ in range(iterations):
                residual, cost, jac = self._frame(k, x, local, True, pose_only=True)
                if cost < best_cost:
                    converged = best_cost - cost < 0.1 * self.options.tolerance * cost
                    best_x, best_cost, best = x, cost, (residual, jac[0])
                    damping = max(damping / 3.0, 1e-9)
                    if converged:
                        break
                else:
                    damping *= 10.0
                    if damping > 1e8:
                        break
                residual, j_q = best
                j = j_q.reshape(-1, j_q.shape[2])
                hessian = j.T @ j + np.diag(self.joint_prior)
                gradient = -(j.T @ residual.reshape(-1)) - self.joint_prior * best_x
                step = _bounded_step(hessian, gradient, best_x, self.lower_q, self.upper_q,
                                     damping)
                if np.abs(step).max() < 1e-9:
                    break
                x = np.clip(best_x + step, self.lower_q, self.upper_q)
            fitted[k] = best_x
            total += best_cost
        return fitted, total

    def linearise(self, z: np.ndarray, y: np.ndarray) -> dict:
        """Gauss–Newton blocks at (z, y): per frame (A, B, g) of the poses, and the global
        block C and gradient g_y (descent direction, i.e. −½∇cost)."""
        factors, _ = self.split(y)
        self._apply(factors)
        local = self.local(y)
        n_s, n_y = self.n_groups, self.n_global
        c_yy = np.diag(self.prior_y)
        g_y = -(y - self.centre_y) * self.prior_y
        frames = []
        for k in range(len(z)):
            residual, _, (j_q, d_scale, rotation) = self._frame(k, z[k], local, True)
            seen = np.flatnonzero(self.visible[k])
            columns = n_s + 3 * seen[:, None] + np.arange(3)[None, :]  # δ columns (v, 3)
            j = j_q.reshape(-1, j_q.shape[2])
            a = j.T @ j + np.diag(self.joint_prior)
            b = np.zeros((j.shape[1], n_y))
            g_q = -(j.T @ residual.reshape(-1)) - self.joint_prior * z[k]
            if n_s:
                b[:, :n_s] = np.einsum("mia,mig->ag", j_q, d_scale)
                c_yy[:n_s, :n_s] += np.einsum("mig,mih->gh", d_scale, d_scale)
                g_y[:n_s] -= np.einsum("mig,mi->g", d_scale, residual)
            if self.n_offsets:
                b[:, columns] = np.einsum("mia,mij->amj", j_q, rotation)
                gram = np.einsum("mij,mik->mjk", rotation, rotation)
                rows = columns[:, :, None]
                c_yy[rows, columns[:, None, :]] += gram
                g_y[columns] -= np.einsum("mij,mi->mj", rotation, residual)
                if n_s:
                    cross = np.einsum("mig,mij->mgj", d_scale, rotation)
                    for g in range(n_s):
                        c_yy[g, columns] += cross[:, g, :]
                        c_yy[columns, g] += cross[:, g, :]
            frames.append((a, b, g_q))
        return {"frames": frames, "c_yy": c_yy, "g_y": g_y}

    def step(
        self, z: np.ndarray, y: np.ndarray, lin: dict, damping: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Damped, bound-respecting Gauss–Newton step of (z, y), the pose blocks eliminated
        by a Schur complement; returns the predicted poses and the new (s, δ)."""
        n_y = self.n_global
        c, g_y = lin["c_yy"], lin["g_y"]
        held_y = _held(y, g_y, self.lower_y, self.upper_y)
        blocks, solved = [], []
        for k, (a, b, g) in enumerate(lin["frames"]):
            held = _held(z[k], g, self.lower_q, self.upper_q)
            a = a + damping * np.diag(np.diag(a) + 1e-9)
            b, g = b.copy(), g.copy()
            a[held, :], a[:, held], b[held, :], g[held] = 0.0, 0.0, 0.0, 0.0
            a[held, held] = 1.0
            b[:, held_y] = 0.0
            block = np.column_stack([b, g])
            blocks.append(block)
            solved.append(np.linalg.solve(a, block))  # A⁻¹ [B g]
        # Σ Bᵀ A⁻¹ [B g] as one einsum: OpenBLAS threading makes many mid-size products slow
        reduced = np.einsum("kai,kaj->ij", np.array(blocks)[:, :, :n_y], np.array(solved))
        schur = c + damping * np.diag(np.diag(c) + 1e-9) - reduced[:, :n_y]
        rhs = g_y - reduced[:, n_y]
        schur[held_y, :], schur[:, held_y], rhs[held_y] = 0.0, 0.0, 0.0
        schur[held_y, held_y] = 1.0
        dy = np.linalg.solve(schur, rhs) if n_y else np.zeros(0)
        dz = np.array([x[:, n_y] - np.einsum("ai,i->a", x[:, :n_y], dy) for x in solved])
        return (
            np.clip(z + dz, self.lower_q, self.upper_q),
            np.clip(y + dy, self.lower_y, self.upper_y),
        )

    def solve(self, z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """Levenberg–Marquardt on (s, δ) with the poses re-fitted at every trial point
        (variable projection); returns the poses, (s, δ) and the outer iterations."""
        y = np.clip(y, self.lower_y, self.upper_y)
        z, cost = self.fit_poses(z, y)
        lin = self.linearise(z, y)
        damping = 1e-4
        iterations = 0
        for _ in range(self.options.max_iterations):
            iterations += 1
            predicted, new_y = self.step(z, y, lin, damping)
            if np.abs(new_y - y).max(initial=0.0) < 1e-10:
                break
            new_z, new_cost = self.fit_poses(predicted, new_y)
            if new_cost < cost:
                converged = cost - new_cost < self.options.tolerance * new_cost
                z, y, cost = new_z, new_y, new_cost
                damping = max(damping / 3.0, 1e-9)
                if converged:
                    break
                lin = self.linearise(z, y)
            else:
                damping *= 10.0
                if damping > 1e8:
                    break
        factors, _ = self.split(y)
        self._apply(factors)
        return z, y, iterations

    def at_bounds(
        self, y: np.ndarray, group_names: Sequence[str], labels: Sequence[str]
    ) -> tuple[str, ...]:
        """Names of the scale groups and markers with an unknown on a bound."""
        bound = (y <= self.lower_y) | (y >= self.upper_y)
        names = [g for g, hit in zip(group_names, bound[: self.n_groups], strict=False) if hit]
        if self.n_offsets:
            hits = bound[self.n_groups :].reshape(-1, 3).any(axis=1)
            names += [label for label, hit in zip(labels, hits, strict=True) if hit]
        return tuple(names)


def _held(x: np.ndarray, gradient: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Variables at a bound whose descent direction points out of the box."""
    return ((x <= lower) & (gradient < 0)) | ((x >= upper) & (gradient > 0))


def _bounded_step(
    hessian: np.ndarray,
    gradient: np.ndarray,
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    damping: float,
) -> np.ndarray:
    """Marquardt step (H + λ·diag H)·δ = g over the variables not held at a bound."""
    free = ~_held(x, gradient, lower, upper)
    step = np.zeros_like(x)
    h = hessian[np.ix_(free, free)]
    step[free] = np.linalg.solve(h + damping * np.diag(np.diag(h) + 1e-9), gradient[free])
    return step


# --- the calibration ----------------------------------------------------------------------------


def _mean_error(errors: np.ndarray) -> float:
    per_frame = np.nanmean(errors, axis=1)
    return float(np.mean(per_frame))


def _fit_frames(
    solver: Solver, observed: np.ndarray, starts: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Frame-by-frame IK of isolated frames: poses (n, nq) and marker errors (n, m)."""
    n, m = observed.shape[:2]
    poses = np.zeros((n, solver.kin.nq))
    errors = np.full((n, m), np.nan)
    for k in range(n):
        visible = np.isfinite(observed[k]).all(axis=1)
        if starts is None:
            q, _ = solver.solve_frame(observed[k], visible, None)
            if q is None:
                raise MotionDBError("a calibration frame cannot be initialised from the pelvis")
        else:
            q, _ = solver.solve_lm(starts[k], observed[k], visible, iterations=100)
        poses[k] = q
        distance = np.linalg.norm(solver.chain.positions(q) - observed[k], axis=1)
        errors[k, visible] = distance[visible]
    return poses, errors


def calibrate(
    body: BodyModel,
    markers: MarkerSet,
    observed: np.ndarray,
    rate_hz: float,
    *,
    frames: int = 20,
    static: np.ndarray | None = None,
    options: CalibrationOptions | None = None,
) -> Calibration:
    """Calibrate segment scale factors and marker offsets of ``body`` for one subject.

    ``observed``: marker positions (n, m, 3) in metres in ``markers``' order (NaN = missing) at
    ``rate_hz``; ``static``: an optional static trial (same layout), used instead of the motion;
    ``frames``: how many frames to calibrate on (fewer when the data has fewer usable ones).
    Frames whose first IK on ``body`` leaves ``outlier_factor`` × the median error (swapped
    labels, a failed pose initialisation) are left out. See the module docstring for the
    method.
    """
    options = options or CalibrationOptions()
    source_name = "motion" if static is None else "static"
    source = np.asarray(observed if static is None else static, dtype=float)
    if source.ndim != 3 or source.shape[1:] != (len(markers.markers), 3):
        raise MotionDBError(
            f"expected {source_name} markers of shape (n, {len(markers.markers)}, 3), "
            f"got {source.shape}"
        )
    if frames < 1:
        raise MotionDBError("calibration needs at least one frame")
    if not rate_hz > 0:
        raise MotionDBError(f"rate_hz must be positive, got {rate_hz}")
    if options.groups is not None:
        known = {s.name for s in body.segments}
        listed = [s for g in options.groups.values() for s in g]
        unknown = set(listed) - known
        if unknown:
            raise MotionDBError(f"calibration groups: unknown segments {sorted(unknown)}")
        if len(set(listed)) != len(listed):
            raise MotionDBError("calibration groups: a segment is in more than one group")
        groups = {g: tuple(s) for g, s in options.groups.items()}
    else:
        groups = scale_groups(body, options.symmetric)
    kin = kinematics.build(body, markers)
    chosen = select_frames(kin, source, frames, rate_hz, options)
    data = source[chosen]
    solver = Solver(kin, options.ik)
    poses, errors_before = _fit_frames(solver, data)
    per_frame = np.nanmean(errors_before, axis=1)
    keep = per_frame <= options.outlier_factor * np.median(per_frame)
    chosen, data, poses, errors_before = (a[keep] for a in (chosen, data, poses, errors_before))

    segments = [m.segment for m in markers.markers]
    problem = _Problem(kin, segments, groups, data, poses, options)
    z0 = poses[:, problem.active]
    y0 = problem.centre_y.copy()
    z, y, iterations = problem.solve(z0, y0)

    factors, delta = problem.split(y)
    group_scales = {
        name: float(factors[i]) if options.fit_scales else 1.0 for i, name in enumerate(groups)
    }
    segment_scales = {s.name: 1.0 for s in body.segments}
    for name, members in groups.items():
        for segment in members:
            segment_scales[segment] = group_scales[name]
    changes = {
        m.name: tuple(float(v) for v in delta[i]) for i, m in enumerate(markers.markers)
    }
    cal_body, cal_markers = calibrated_model(body, markers, segment_scales, changes)
    shifts = {}
    for i, m in enumerate(markers.markers):
        before = body.marker_offset(m)
        after = problem.local(y)[i]
        shifts[m.name] = tuple(float(v) for v in after - before)

    cal_kin = kinematics.build(cal_body, cal_markers)
    starts = poses.copy()
    starts[:, problem.active] = z
    cal_poses, errors_after = _fit_frames(Solver(cal_kin, options.ik), data, starts)
    return Calibration(
        body=cal_body,
        markers=cal_markers,
        scale_factors=group_scales,
        segment_scales=segment_scales,
        offset_changes_m=changes,
        local_shift_m=shifts,
        groups=groups,
        error_before_m=_mean_error(errors_before),
        error_after_m=_mean_error(errors_after),
        frames=tuple(int(k) for k in chosen),
        source=source_name,
        poses=cal_poses,
        iterations=iterations,
        at_bounds=problem.at_bounds(y, list(groups), markers.labels),
    )


def subject_model(
    height_m: float, mass_kg: float, calibration: pa.Table, subject_id: str
) -> BodyModel:
    """The subject's model as reconstructed: scaled, with the calibrated segment scale factors
    of the ``subject_calibration`` table applied when there are any."""
    body = scale(load_model(), height_m, mass_kg)
    rows = calibration.filter(
        pc.and_(pc.equal(calibration["subject_id"], subject_id),
                pc.equal(calibration["quantity"], "segment_scale"))
    ).to_pydict()
    if not rows["name"]:
        return body
    factors = dict(zip(rows["name"], rows["value"], strict=True))
    segment_scales = {
        segment: factors[group]
        for group, segments in scale_groups(body).items()
        if group in factors
        for segment in segments
    }
    calibrated, _ = calibrated_model(body, MarkerSet("none", "", ()), segment_scales)
    return calibrated
