"""Pose stage: track the target pose inside Table 4 (displacement, velocity, acceleration).

The target is clipped to the Table 4 box and tracked by a discrete second-order limiter:
feasible commands pass through exactly (dead-beat), otherwise the pose velocity is bounded by
Table 4's velocity, its change per step by Table 4's acceleration, and the distance to each box
face by a braking curve (:mod:`.braking`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from stewart_twin.core.limits import WorkspaceLimits
from stewart_twin.platform.safety.braking import BoxLimiter, brake_fast

F64 = NDArray[np.float64]

__all__ = ["TOL", "PoseStage"]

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
        self._app_dv = a_app * dt_s
        self._app_2a = 2.0 * a_app
        self._app_small = float((a_app * dt_s * dt_s).min())
        self._tol_v = TOL * self.box.v_max
        self._dv_tol = self.box.dv * (1.0 + TOL)

    def clip(self, pose: F64) -> tuple[F64, bool]:
        """``pose`` clipped to the Table 4 box, and whether it was outside."""
        inside = np.minimum(np.maximum(pose, self.box.lo), self.box.hi)
        return inside, bool((pose != inside).any())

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
        box, inv_dt = self.box, self.box.inv_dt
        err = target_prev - x
        aerr = np.abs(err)
        if float(aerr.max()) <= self._app_small:  # tracking: the correction is dead-beat
            v_des = (target - x) * inv_dt
        else:
            corr = np.minimum(aerr * inv_dt, brake_fast(aerr, self._app_dv, self._app_2a, inv_dt))
            v_des = (target - target_prev) * inv_dt + np.copysign(corr, err)
        lo, hi, wall_lo, wall_hi = box.bounds(x, v)
        # wall bounds have priority if rounding ever makes the bounds contradict
        v_new = np.minimum(np.maximum(np.minimum(np.maximum(v_des, lo), hi), wall_lo), wall_hi)
        tol_v = self._tol_v
        f_vel = bool((np.abs(v_des) > box.v_max + tol_v).any())
        f_acc = bool((np.abs(v_des - v) > self._dv_tol).any())
        f_pos = bool(((v_des > wall_hi + tol_v) | (v_des < wall_lo - tol_v)).any())
        return v_new, (f_pos, f_vel, f_acc), lo, hi
