"""Compiled kinematic chain: forward kinematics, marker Jacobians and bounded LM in one kernel.

Every coordinate of a MotionDB model is a 1-DoF joint (the root's three prismatic and three
revolute joints, then the body's revolute joints), so the chain is fully described by arrays:
each joint's parent, its fixed placement in the parent, its kind (prismatic or revolute) and
its unit axis. :class:`Chain` extracts them from a pinocchio model; the numba-compiled kernels
below evaluate marker positions and solve the per-frame IK problem without Python overhead.
pinocchio stays the reference: tests compare the kernel's positions and Jacobians with it.

The marker Jacobian uses the structure of the tree: a marker moves only with the joints on its
path to the root, so each marker carries the (short) list of active coordinates that move it,
and JᵀJ is accumulated marker by marker over those lists only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from motiondb.body.kinematics import Kinematics
from motiondb.errors import MotionDBError

_PRISMATIC, _REVOLUTE = 0, 1
Arr = np.ndarray
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Chain:
    """Array form of a kinematic tree of 1-DoF joints (joint k drives coordinate q[k])."""

    parent: np.ndarray  # (nq,) parent joint index, -1 for the first joint
    rotation: np.ndarray  # (nq, 3, 3) placement rotation in the parent joint frame
    translation: np.ndarray  # (nq, 3) placement translation (m)
    kind: np.ndarray  # (nq,) 0 prismatic, 1 revolute
    axis: np.ndarray  # (nq, 3) unit axis in the joint frame
    marker_joint: np.ndarray  # (n_markers,) joint carrying each marker
    marker_local: np.ndarray  # (n_markers, 3) marker offset in that joint's frame (m)

    @classmethod
    def from_kinematics(cls, kin: Kinematics) -> Chain:
        """Extract the chain of ``kin``'s pinocchio model (1-DoF joints only)."""
        model = kin.model
        n = model.njoints - 1
        parent = np.empty(n, dtype=np.int64)
        rotation = np.empty((n, 3, 3))
        translation = np.empty((n, 3))
        kind = np.empty(n, dtype=np.int64)
        axis = np.empty((n, 3))
        for k in range(n):
            joint = model.joints[k + 1]
            if joint.nq != 1 or joint.idx_q != k:
                raise MotionDBError(f"joint {model.names[k + 1]!r} is not a 1-DoF joint in order")
            parent[k] = model.parents[k + 1] - 1
            placement = model.jointPlacements[k + 1]
            rotation[k], translation[k] = placement.rotation, placement.translation
            kind[k], axis[k] = _joint_kind(joint, model.names[k + 1])
        joints = [model.frames[f].parentJoint - 1 for f in kin.marker_frames]
        local = [model.frames[f].placement.translation for f in kin.marker_frames]
        return cls(
            parent,
            rotation,
            translation,
            kind,
            axis,
            np.array(joints, dtype=np.int64),
            np.array(local, dtype=float).reshape(-1, 3),
        )

    def positions(self, q: np.ndarray) -> np.ndarray:
        """World marker positions (n_markers, 3) at q."""
        frames_r, frames_p = _forward(self.parent, self.rotation, self.translation,
                                      self.kind, self.axis, q)
        return _markers(frames_r, frames_p, self.marker_joint, self.marker_local)

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The chain as the tuple of arrays the compiled kernels take."""
        return (self.parent, self.rotation, self.translation, self.kind, self.axis,
                self.marker_joint, self.marker_local)

    def jacobian(self, q: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """Marker Jacobian (n_markers, 3, len(columns)) with respect to q[columns]."""
        return _jacobian(self.arrays(), q, columns, self.marker_columns(columns))

    def marker_columns(self, columns: np.ndarray) -> np.ndarray:
        """Per marker, the indices into ``columns`` of the coordinates that move it (-1 padded)."""
        position = np.full(len(self.parent), -1, dtype=np.int64)
        position[columns] = np.arange(len(columns))
        chains = []
        for joint in self.marker_joint:
            found = []
            while joint >= 0:
                if position[joint] >= 0:
                    found.append(position[joint])
                joint = self.parent[joint]
            chains.append(sorted(found))
        width = max((len(c) for c in chains), default=0)
        out = np.full((len(chains), max(width, 1)), -1, dtype=np.int64)
        for m, chain in enumerate(chains):
            out[m, : len(chain)] = chain
        return out


def _joint_kind(joint: object, name: str) -> tuple[int, tuple[float, float, float]]:
    short = joint.shortname()  # type: ignore[attr-defined]
    if short.startswith("JointModelP") and short[-1] in _AXES:
        return _PRISMATIC, _AXES[short[-1]]
    if short.startswith("JointModelR") and short[-1] in _AXES:
        return _REVOLUTE, _AXES[short[-1]]
    if short == "JointModelRevoluteUnaligned":
        return _REVOLUTE, tuple(joint.extract().axis)  # type: ignore[attr-defined]
    raise MotionDBError(f"joint {name!r}: unsupported joint type {short}")


# --- compiled kernels -------------------------------------------------------------------------


@numba.njit(cache=True)
def _forward_into(
    parent: Arr, rotation: Arr, translation: Arr, kind: Arr, axis: Arr, q: Arr,
    frames_r: Arr, frames_p: Arr,
) -> None:
    """World rotation (n, 3, 3) and origin (n, 3) of every joint frame after its motion,
    written into ``frames_r`` and ``frames_p`` (scalar loops: no temporaries)."""
    base = np.empty((3, 3))
    motion = np.empty((3, 3))
    for k in range(parent.shape[0]):
        j = parent[k]
        for r in range(3):
            for c in range(3):
                if j < 0:
                    base[r, c] = rotation[k, r, c]
                else:
                    base[r, c] = (frames_r[j, r, 0] * rotation[k, 0, c]
                                  + frames_r[j, r, 1] * rotation[k, 1, c]
                                  + frames_r[j, r, 2] * rotation[k, 2, c])
            if j < 0:
                frames_p[k, r] = translation[k, r]
            else:
                frames_p[k, r] = (frames_r[j, r, 0] * translation[k, 0]
                                  + frames_r[j, r, 1] * translation[k, 1]
                                  + frames_r[j, r, 2] * translation[k, 2] + frames_p[j, r])
        x, y, z = axis[k, 0], axis[k, 1], axis[k, 2]
        if kind[k] == _REVOLUTE:  # Rodrigues: rotation by q[k] about the axis
            co, si = np.cos(q[k]), np.sin(q[k])
            t = 1.0 - co
            motion[0, 0], motion[0, 1], motion[0, 2] = co + x * x * t, x * y * t - z * si, \
                x * z * t + y * si
            motion[1, 0], motion[1, 1], motion[1, 2] = y * x * t + z * si, co + y * y * t, \
                y * z * t - x * si
            motion[2, 0], motion[2, 1], motion[2, 2] = z * x * t - y * si, z * y * t + x * si, \
                co + z * z * t
            for r in range(3):
                for c in range(3):
                    frames_r[k, r, c] = (base[r, 0] * motion[0, c] + base[r, 1] * motion[1, c]
                                         + base[r, 2] * motion[2, c])
        else:
            for r in range(3):
                frames_p[k, r] += (base[r, 0] * x + base[r, 1] * y + base[r, 2] * z) * q[k]
                for c in range(3):
                    frames_r[k, r, c] = base[r, c]


@numba.njit(cache=True)
def _forward(
    parent: Arr, rotation: Arr, translation: Arr, kind: Arr, axis: Arr, q: Arr
) -> tuple[Arr, Arr]:
    """World rotation (n, 3, 3) and origin (n, 3) of every joint frame after its motion."""
    frames_r = np.empty((parent.shape[0], 3, 3))
    frames_p = np.empty((parent.shape[0], 3))
    _forward_into(parent, rotation, translation, kind, axis, q, frames_r, frames_p)
    return frames_r, frames_p


@numba.njit(cache=True)
def _marker_into(frames_r: Arr, frames_p: Arr, joint: int, local: Arr, out: Arr) -> None:
    for r in range(3):
        out[r] = (frames_r[joint, r, 0] * local[0] + frames_r[joint, r, 1] * local[1]
                  + frames_r[joint, r, 2] * local[2] + frames_p[joint, r])


@numba.njit(cache=True)
def _markers(frames_r: Arr, frames_p: Arr, marker_joint: Arr, marker_local: Arr) -> Arr:
    out = np.empty((marker_joint.shape[0], 3))
    for m in range(marker_joint.shape[0]):
        _marker_into(frames_r, frames_p, marker_joint[m], marker_local[m], out[m])
    return out


@numba.njit(cache=True)
def _motion_axes(
    frames_r: Arr, frames_p: Arr, kind: Arr, axis: Arr, columns: Arr, world: Arr, origin: Arr
) -> None:
    """World axis and origin of each coordinate in ``columns`` (origin unused if prismatic)."""
    for c in range(columns.shape[0]):
        k = columns[c]
        for r in range(3):
            world[c, r] = (frames_r[k, r, 0] * axis[k, 0] + frames_r[k, r, 1] * axis[k, 1]
                           + frames_r[k, r, 2] * axis[k, 2])
            origin[c, r] = frames_p[k, r]


@numba.njit(cache=True)
def _column(kind: int, world: Arr, origin: Arr, point: Arr, out: Arr) -> None:
    """d(point)/dq for a coordinate with world axis ``world`` through ``origin``."""
    if kind != _REVOLUTE:
        out[0], out[1], out[2] = world[0], world[1], world[2]
        return
    dx, dy, dz = point[0] - origin[0], point[1] - origin[1], point[2] - origin[2]
    out[0] = world[1] * dz - world[2] * dy
    out[1] = world[2] * dx - world[0] * dz
    out[2] = world[0] * dy - world[1] * dx


@numba.njit(cache=True)
def _jacobian(
    chain_arrays: tuple[Arr, ...], q: Arr, columns: Arr, chains: Arr
) -> Arr:
    """Marker Jacobian (n_markers, 3, len(columns)) with respect to q[columns]."""
    parent, rotation, translation, kind, axis, marker_joint, marker_local = chain_arrays
    frames_r, frames_p = _forward(parent, rotation, translation, kind, axis, q)
    world = np.empty((columns.shape[0], 3))
    origin = np.empty((columns.shape[0], 3))
    _motion_axes(frames_r, frames_p, kind, axis, columns, world, origin)
    jac = np.zeros((marker_joint.shape[0], 3, columns.shape[0]))
    point = np.empty(3)
    column = np.empty(3)
    for m in range(marker_joint.shape[0]):
        _marker_into(frames_r, frames_p, marker_joint[m], marker_local[m], point)
        for c in chains[m]:
            if c < 0:
                break
            _column(kind[columns[c]], world[c], origin[c], point, column)
            jac[m, :, c] = column
    return jac


@numba.njit(cache=True)
def _column_ancestors(parent: Arr, columns: Arr) -> Arr:
    """Per coordinate in ``columns`` (ascending), the indices into ``columns`` of the other
    coordinates on its path to the root, descending (-1 padded)."""
    n = columns.shape[0]
    position = np.full(parent.shape[0], -1, dtype=np.int64)
    for c in range(n):
        position[columns[c]] = c
    out = np.full((n, max(n - 1, 1)), -1, dtype=np.int64)
    for c in range(n):
        count = 0
        joint = parent[columns[c]]
        while joint >= 0:
            if position[joint] >= 0:
                out[c, count] = position[joint]
                count += 1
            joint = parent[joint]
    return out


@numba.njit(cache=True)
def _tree_cholesky_solve(a: Arr, b: Arr, ancestors: Arr) -> tuple[Arr, bool]:
    """Solve a·x = b for symmetric positive definite a whose entry (i, j) is zero unless one
    of i, j is an ancestor of the other (a Gauss–Newton Hessian of a kinematic tree, ancestors
    at lower indices); (x, False) when a is not PD.

    a = U·Uᵀ with U upper triangular, eliminated from the leaves to the root: eliminating a
    coordinate only couples its ancestors, which already are, so U keeps the pattern of a and
    the work is Σ (number of ancestors)² instead of n³/6. ``a`` is overwritten.
    """
    n = a.shape[0]
    x = b.copy()
    for j in range(n - 1, -1, -1):  # U column j, the Schur update of its ancestors; U·y = b
        if a[j, j] <= 0.0:
            return np.zeros(n), False
        pivot = np.sqrt(a[j, j])
        a[j, j] = pivot
        for p in range(ancestors.shape[1]):
            i = ancestors[j, p]
            if i < 0:
                break
            a[j, i] /= pivot  # U[i, j], stored in the lower triangle
        x[j] /= pivot
        for p in range(ancestors.shape[1]):
            i = ancestors[j, p]
            if i < 0:
                break
            u = a[j, i]
            x[i] -= u * x[j]
            for r in range(p, ancestors.shape[1]):
                k = ancestors[j, r]
                if k < 0:
                    break
                a[i, k] -= u * a[j, k]  # i > k: the lower triangle
    for j in range(n):  # Uᵀ·x = y
        s = x[j]
        for p in range(ancestors.shape[1]):
            i = ancestors[j, p]
            if i < 0:
                break
            s -= a[j, i] * x[i]
        x[j] = s / a[j, j]
    return x, True


@numba.njit(cache=True)
def _linearise(
    chain_arrays: tuple[Arr, ...], q: Arr, columns: Arr, chains: Arr, rows: Arr, target: Arr,
    sqrt_w: Arr, prior: Arr, frames_r: Arr, frames_p: Arr, hessian: Arr, gradient: Arr,
) -> float:
    """Cost at q; fills the Gauss–Newton Hessian JᵀWJ + P and the gradient JᵀW r − P x."""
    parent, rotation, translation, kind, axis, marker_joint, marker_local = chain_arrays
    _forward_into(parent, rotation, translation, kind, axis, q, frames_r, frames_p)
    n = columns.shape[0]
    world = np.empty((n, 3))
    origin = np.empty((n, 3))
    _motion_axes(frames_r, frames_p, kind, axis, columns, world, origin)
    hessian[:] = 0.0
    gradient[:] = 0.0
    cost = 0.0
    block = np.empty((chains.shape[1], 3))
    point = np.empty(3)
    residual = np.empty(3)
    for r in range(rows.shape[0]):
        m = rows[r]
        _marker_into(frames_r, frames_p, marker_joint[m], marker_local[m], point)
        w = sqrt_w[r]
        for i in range(3):
            residual[i] = (target[r, i] - point[i]) * w
        cost += residual[0] ** 2 + residual[1] ** 2 + residual[2] ** 2
        count = 0
        for c in chains[m]:
            if c < 0:
                break
            _column(kind[columns[c]], world[c], origin[c], point, block[count])
            for i in range(3):
                block[count, i] *= w
            count += 1
        for a in range(count):
            ca = chains[m, a]
            gradient[ca] += (block[a, 0] * residual[0] + block[a, 1] * residual[1]
                             + block[a, 2] * residual[2])
            for b in range(a + 1):
                hessian[ca, chains[m, b]] += (block[a, 0] * block[b, 0]
                                              + block[a, 1] * block[b, 1]
                                              + block[a, 2] * block[b, 2])
    for a in range(n):  # chains are sorted: the lower triangle is filled; mirror it
        for b in range(a):
            hessian[b, a] = hessian[a, b]
        x = q[columns[a]]
        cost += prior[a] * x * x
        hessian[a, a] += prior[a]
        gradient[a] -= prior[a] * x
    return cost


@numba.njit(cache=True)
def lm_solve(
    chain_arrays: tuple[Arr, ...], q0: Arr, columns: Arr, chains: Arr, rows: Arr, target: Arr,
    sqrt_w: Arr, prior: Arr, lower: Arr, upper: Arr, max_iterations: int,
    step_tolerance: float, cost_tolerance: float, damping: float,
) -> tuple[Arr, int, float]:
    """Bounded Levenberg–Marquardt on q[columns] (see :meth:`motiondb.recon.ik.Solver.solve_lm`).

    ``rows`` are the visible markers, ``target`` their observed positions (len(rows), 3),
    ``sqrt_w`` their square-root weights, ``damping`` Marquardt's initial λ. ``columns`` are
    ascending (a joint's parent before it). Returns (q, iterations done, λ at the end).
    """
    n = columns.shape[0]
    q = q0.copy()
    for c in range(n):
        q[columns[c]] = min(max(q[columns[c]], lower[c]), upper[c])
    best_q = q.copy()
    best_cost = np.inf
    best_h, hessian = np.zeros((n, n)), np.zeros((n, n))
    best_g, gradient = np.zeros(n), np.zeros(n)
    frames_r = np.empty((chain_arrays[0].shape[0], 3, 3))
    frames_p = np.empty((chain_arrays[0].shape[0], 3))
    system, factor, rhs = np.empty((n, n)), np.empty((n, n)), np.empty(n)
    ancestors = _column_ancestors(chain_arrays[0], columns)
    done = 0
    for _ in range(max_iterations):
        done += 1
        cost = _linearise(chain_arrays, q, columns, chains, rows, target, sqrt_w, prior,
                          frames_r, frames_p, hessian, gradient)
        if cost < best_cost:
            converged = best_cost - cost < cost_tolerance * cost
            best_q[:] = q
            best_cost = cost
            best_h, hessian = hessian, best_h
            best_g, gradient = gradient, best_g
            damping = max(damping / 3.0, 1e-9)
            if converged:
                break
        else:
            damping *= 10.0
            if damping > 1e8:
                break
        system[:] = best_h
        for c in range(n):
            rhs[c] = best_g[c]
            system[c, c] *= 1.0 + damping  # Marquardt: damp the diagonal
        for c in range(n):  # a variable held at its bound: a unit row and column, no step
            x = best_q[columns[c]]
            if (x <= lower[c] and best_g[c] < 0.0) or (x >= upper[c] and best_g[c] > 0.0):
                system[c, :] = 0.0
                system[:, c] = 0.0
                system[c, c] = 1.0
                rhs[c] = 0.0
        factor[:] = system
        step, ok = _tree_cholesky_solve(factor, rhs, ancestors)
        if not ok:  # not positive definite (too few markers for these coordinates)
            step = np.linalg.lstsq(system, rhs)[0]
        q[:] = best_q
        largest = 0.0
        for c in range(n):
            x = best_q[columns[c]]
            q[columns[c]] = min(max(x + step[c], lower[c]), upper[c])
            largest = max(largest, abs(step[c]))
        predicted = best_g @ step - 0.5 * step @ (best_h @ step)
        if largest < step_tolerance or predicted < cost_tolerance * best_cost:
            return q, done, damping  # the last step is too small to be worth checking
    return best_q, done, damping
