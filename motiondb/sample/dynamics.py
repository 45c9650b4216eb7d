"""Ground reactions that are physically consistent with a synthetic motion, and its true
joint torques.

The legs of :func:`motiondb.sample.synthetic.synthesise` hold the stance feet exactly, which
leaves kinks in the joint accelerations (a knee reaching its stretch limit), and its pelvis
path ignores balance. A motion with force plates is therefore made in three steps:

1. the configurations are smoothed by a Gaussian of ``sigma`` frames, whose exact derivatives
   (the kernel's) give q̇ and q̈ of the smoothed motion (:func:`smooth`);
2. RNEA of that motion with no external force gives the wrench the ground must supply
   (:func:`needed_wrench`), and its centre of pressure; the pelvis path is shifted so that the
   CoP of single support moves under the stance foot (linear inverted pendulum: a shift δ of
   the body moves the CoP by δ − (z/g) δ̈; least squares over the single-support frames) and
   the motion is made again (:func:`balanced`);
3. the needed wrench is split over the stance feet (:func:`split`): all of it on a foot alone in
   contact; in double support the load passes linearly from the trailing to the leading foot,
   each foot's CoP at its planned CoP shifted by one common offset, and the free moment in the
   same shares — so the feet's wrenches sum to the needed one on every frame.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from motiondb.analysis.dynamics import External, centre_of_pressure, joint_torques, wrench_at
from motiondb.body.kinematics import Kinematics
from motiondb.body.model import GRAVITY

SHIFT_SIGMA_FRAMES = 6.0
"""Gaussian smoothing of each pelvis shift (frames): the shift stays below ~3 Hz, so that the
balanced motion's accelerations stay in the band an inverse-dynamics filter passes."""


@dataclass(frozen=True)
class Motion:
    """A smoothed motion: configurations (n, nq) and their exact q̇, q̈ (n, nv)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class FootLoad:
    """One foot's ground reaction per frame: force (n, 3) N, CoP (n, 3) m on the floor, free
    moment about +z (n,) N·m."""

    force_n: np.ndarray
    cop_m: np.ndarray
    tz_nm: np.ndarray

    @property
    def wrench(self) -> np.ndarray:
        """Wrench (n, 6) about the lab origin."""
        free = np.zeros_like(self.force_n)
        free[:, 2] = self.tz_nm
        return wrench_at(self.force_n, self.cop_m, free)


def smooth(q: np.ndarray, rate_hz: float, sigma_frames: float) -> Motion:
    """Gaussian smoothing of ``q`` (edges padded with the end values) and its exact first and
    second time derivatives (the kernel's derivatives)."""
    radius = int(4 * sigma_frames)
    x = np.arange(-radius, radius + 1, dtype=float)
    g = np.exp(-0.5 * (x / sigma_frames) ** 2)
    g /= g.sum()
    d1 = -x / sigma_frames**2 * g
    d2 = (x**2 / sigma_frames**4 - 1.0 / sigma_frames**2) * g
    d2 -= g * d2.sum()  # the truncated kernels made exact on lines and parabolas: a walk's
    kernels = (g, d1 * (-rate_hz / (x * d1).sum()),  # metres of travel would leak into q̈
               d2 * (2.0 * rate_hz**2 / (x**2 * d2).sum()))
    padded = np.pad(q, ((radius, radius), (0, 0)), mode="edge")
    q, v, a = (np.stack([np.convolve(padded[:, i], k, mode="valid") for i in range(q.shape[1])],
                        axis=1) for k in kernels)
    return Motion(q, v, a)


def needed_wrench(kin: Kinematics, motion: Motion) -> np.ndarray:
    """Per frame, the wrench (n, 6) about the lab origin that the motion needs from outside:
    RNEA with no external force, the spatial force its root joint transmits (RNEA leaves
    ``data.oMi`` as it was: forward kinematics places the joint)."""
    model, data = kin.model, kin.new_data()
    out = np.zeros((len(motion.q), 6))
    for k in range(len(motion.q)):
        pin.forwardKinematics(model, data, motion.q[k])
        pin.rnea(model, data, motion.q[k], motion.v[k], motion.a[k])
        out[k] = data.oMi[1].act(data.f[1]).vector
    return out


def _balance_shift(error: np.ndarray, single: np.ndarray, com_height_m: float,
                   rate_hz: float) -> np.ndarray:
    """Pelvis shift (n, 2) that moves the CoP by −``error`` (n, 2) on the ``single`` frames
    (linear inverted pendulum), small and smooth elsewhere."""
    n = len(error)
    d2 = (np.eye(n, k=1) + np.eye(n, k=-1) - 2.0 * np.eye(n)) * rate_hz**2
    d2[0, 0] = d2[-1, -1] = -rate_hz**2
    d1 = (np.eye(n, k=1) - np.eye(n))[:-1] * rate_hz
    pendulum = np.eye(n) - com_height_m / GRAVITY * d2
    weight = single.astype(float)
    lhs = pendulum.T @ (weight[:, None] * pendulum) + 1e-3 * (np.eye(n) + d1.T @ d1)
    return np.linalg.solve(lhs, -pendulum.T @ (weight[:, None] * error))


def balanced(kin: Kinematics, make: Callable[[np.ndarray], tuple[np.ndarray, dict]],
             xy: np.ndarray, planned_cop: Callable[[np.ndarray, str], np.ndarray],
             rate_hz: float, sigma_frames: float = 4.0, iterations: int = 2,
             ) -> tuple[Motion, dict[str, np.ndarray]]:
    """The smoothed motion ``make(xy)`` (configurations, contacts by side) after ``iterations``
    shifts of the pelvis path ``xy`` (n, 2) that bring the CoP of single support onto the
    ``planned_cop(q, side)`` (n, 3) of the stance foot; the motion and its contacts."""
    for iteration in range(iterations + 1):
        q, contacts = make(xy)
        motion = smooth(q, rate_hz, sigma_frames)
        if iteration == iterations:
            return motion, contacts
        cop = centre_of_pressure(needed_wrench(kin, motion))[:, :2]
        error = np.zeros_like(cop)
        single = np.zeros(len(cop), dtype=bool)
        for side, other in (("l", "r"), ("r", "l")):
            alone = contacts[side] & ~contacts[other]
            error[alone] = (cop - planned_cop(motion.q, side)[:, :2])[alone]
            single |= alone
        error[~np.isfinite(error)] = 0.0
        data = kin.new_data()
        height = float(np.mean([pin.centerOfMass(kin.model, data, row)[2] for row in motion.q]))
        xy = xy + smooth(_balance_shift(error, single, height, rate_hz), rate_hz,
                         SHIFT_SIGMA_FRAMES).q
    raise AssertionError("unreachable")


def split(wrench: np.ndarray, contacts: Mapping[str, np.ndarray],
          share: Mapping[str, np.ndarray], planned_cop: Mapping[str, np.ndarray],
          ) -> dict[str, FootLoad]:
    """Each foot's share of the ``wrench`` (n, 6) the motion needs: force ``share[side]``
    (n,) of the total; CoP the foot's ``planned_cop`` (n, 3) plus the offset common to both
    feet that makes their moments sum to the total's; free moment in the same shares."""
    cop = centre_of_pressure(wrench)
    weighted = sum(share[s][:, None] * planned_cop[s] for s in contacts)
    offset = np.nan_to_num(cop - weighted)
    offset[:, 2] = 0.0
    force = wrench[:, :3]
    tz = wrench[:, 5] - np.cross(np.nan_to_num(cop), force)[:, 2]
    return {side: FootLoad(share[side][:, None] * force, planned_cop[side] + offset,
                           share[side] * tz) for side in contacts}


def true_torques(kin: Kinematics, motion: Motion, loads: Mapping[str, FootLoad]) -> np.ndarray:
    """Generalised forces (n, nv) of the motion with every foot's load on its hindfoot: the
    joint torques, and a root residual of rounding size."""
    external = [External(side, load.wrench, np.full(len(motion.q), f"{side}_hindfoot",
                                                    dtype=object))
                for side, load in loads.items()]
    return joint_torques(kin, motion.q, motion.v, motion.a, external)

