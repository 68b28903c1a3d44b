"""Pose stage: track the target pose inside Table 4 (displacement, velocity, acceleration).

The target is clipped to the Table 4 box and tracked by a discrete second-order limiter:
feasible commands pass through exactly (dead-beat), otherwise the pose velocity is bounded by
Table 4's velocity, its change per step by Table 4's acceleration, and the distance to each box
face by a braking curve (:mod:`.braking`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from stewart_twin.core.limits import WorkspaceLimits
from stewart_twin.platform.safety.braking import (
    BoxLimiter,
    box_bounds,
    braking_speed_entry,
    clip_to_box,
)

F64 = NDArray[np.float64]

__all__ = ["TOL", "PoseStage", "pose_velocity"]

TOL = 1e-9
"""Relative tolerance for deciding that a bound was active."""


class PoseStage:
    """Table 4 tracking of a target pose (stateless: the pose state is passed in).

    Parameters
    ----------
    limits : WorkspaceLimits
        Table 4.
    dt_s : float
        Step (s).
    approach_fraction : float
        Fraction of the Table 4 acceleration used to catch up with a target not followed.
    """

    def __init__(self, limits: WorkspaceLimits, dt_s: float, approach_fraction: float) -> None:
        acc = np.array(limits.acc_max, dtype=float)
        self.box = BoxLimiter(limits.pos_min, limits.pos_max, limits.vel_max, acc, dt_s)
        self.inv_a = 1.0 / acc
        a_app = acc * approach_fraction
        n = acc.shape
        self._app_dv = np.broadcast_to(a_app * dt_s, n).copy()
        self._app_2a = np.broadcast_to(2.0 * a_app, n).copy()
        self._app_small = float((a_app * dt_s * dt_s).min())
        self._tol_v = np.broadcast_to(TOL * self.box.v_max, n).copy()
        self._dv_tol = np.broadcast_to(self.box.dv * (1.0 + TOL), n).copy()
        self.kernel_args = (
            *self.box.kernel_args,
            self._app_small,
            self._app_dv,
            self._app_2a,
            self._tol_v,
            self._dv_tol,
        )
        """The arguments of :func:`pose_velocity` after the step's state."""

    def clip(self, pose: F64) -> tuple[F64, bool]:
        """``pose`` clipped to the Table 4 box, and whether it was outside."""
        return clip_to_box(pose, self.box.lo, self.box.hi)

    def velocity(
        self, x: F64, v: F64, target_prev: F64, target: F64
    ) -> tuple[F64, tuple[bool, bool, bool], F64, F64]:
        """Pose velocity of the next step towards ``target`` from pose ``x``, velocity ``v``.

        ``target_prev`` is the previous step's target (the error is measured against it).

        Returns
        -------
        v_new : ndarray (6,)
            Pose velocity (m/s, rad/s).
        flags : (pos, vel, acc)
            Which Table 4 bound acted.
        lo, hi : ndarray (6,)
            The velocity bounds of this step (for the leg planner's candidates).
        """
        v_new, f_pos, f_vel, f_acc, lo, hi = pose_velocity(
            x, v, target_prev, target, *self.kernel_args
        )
        return v_new, (f_pos, f_vel, f_acc), lo, hi


@njit(cache=True)
def pose_velocity(
    x: F64,
    v: F64,
    target_prev: F64,
    target: F64,
    lo: F64,
    hi: F64,
    v_max: F64,
    dv: F64,
    two_a: F64,
    inv_dt: float,
    d_crit: F64,
    app_small: float,
    app_dv: F64,
    app_2a: F64,
    tol_v: F64,
    dv_tol: F64,
) -> tuple[F64, bool, bool, bool, F64, F64]:
    """:meth:`PoseStage.velocity` entry by entry: the dead-beat velocity to the target if the
    last target was met (to ``app_small``), else the target's velocity plus a braking-curve
    catch-up; then the box bounds, walls last; and which bound acted."""
    n = x.shape[0]
    tracking = True
    for i in range(n):
        tracking = tracking and abs(target_prev[i] - x[i]) <= app_small
    v_des = np.empty(n)
    for i in range(n):
        if tracking:
            v_des[i] = (target[i] - x[i]) * inv_dt
        else:
            err = target_prev[i] - x[i]
            aerr = abs(err)
            corr = min(aerr * inv_dt, braking_speed_entry(aerr, app_dv[i], app_2a[i], inv_dt))
            v_des[i] = (target[i] - target_prev[i]) * inv_dt + math.copysign(corr, err)
    b_lo, b_hi, w_lo, w_hi = box_bounds(lo, hi, v_max, dv, two_a, inv_dt, d_crit, x, v)
    v_new = np.empty(n)
    f_pos = f_vel = f_acc = False
    for i in range(n):
        v_new[i] = min(max(min(max(v_des[i], b_lo[i]), b_hi[i]), w_lo[i]), w_hi[i])
        f_vel = f_vel or abs(v_des[i]) > v_max[i] + tol_v[i]
        f_acc = f_acc or abs(v_des[i] - v[i]) > dv_tol[i]
        f_pos = f_pos or v_des[i] > w_hi[i] + tol_v[i] or v_des[i] < w_lo[i] - tol_v[i]
    return v_new, f_pos, f_vel, f_acc, b_lo, b_hi
