"""Leg limits: the pose-space leg planner and the per-leg backstop.

* :class:`LegPlanner` (pose space). Inverse kinematics of the pose stage's next pose gives the
  leg rates. If they would exceed ``leg_vel_max_mps``, change by more than
  ``leg_acc_max_mps2 * dt`` or not leave room to stop before an end stop (proportional braking
  planned with Table 4's accelerations and ``rod_brake_acc_mps2`` per leg, to half the margin),
  the pose velocity is moved along a path of Table-4-feasible velocities (hardest proportional
  braking -> planned braking -> request) as far towards the request as all legs allow. This
  slows the *whole* motion down along its direction, so the pose keeps Table 4 while the legs
  keep theirs.
* :class:`LegBackstop` (leg space). Per leg, independently: speed, acceleration and a braking
  curve at ``leg_acc_max_mps2`` before each end of the stroke minus the margin; then a
  last-resort position clip. These guarantee the leg invariants exactly; when the backstop acts
  (rare: curvature the linear plan missed) the commanded pose is the forward kinematics of the
  limited legs and may exceed Table 4 for a few steps. It also brakes the legs for an
  emergency stop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from stewart_twin.core.numeric import clip_value
from stewart_twin.platform.kinematics import (
    StewartGeometry,
    leg_lengths,
    pose_leg_lengths,
    pose_rate_jacobian,
)
from stewart_twin.platform.safety.braking import BoxLimiter, box_bounds, clip_to_box
from stewart_twin.platform.safety.params import SafetyParams
from stewart_twin.platform.safety.pose_stage import TOL

F64 = NDArray[np.float64]

__all__ = [
    "LegBackstop",
    "LegPlan",
    "LegPlanner",
    "backstop_step",
    "plan_velocity",
]

_UNSTICK_LEG_SPEED_MPS = 0.005  # fastest leg of an "unstick" step (gentle: below perception)
_PLAN_HEADROOM = 0.995  # the planner keeps 0.5 % below the leg speed and acceleration bounds


class LegPlan(NamedTuple):
    """Result of :meth:`LegPlanner.limit`.

    Attributes
    ----------
    pose_vel : ndarray (6,)
        Pose velocity (m/s, rad/s).
    legs : ndarray (6,)
        Leg lengths of the pose reached with it (m).
    flags : (rod, leg speed, leg acc)
        Which leg condition made the planner slow the request down.
    unstuck : bool
        The legs were moved straight towards neutral (see :meth:`LegPlanner.limit`).
    """

    pose_vel: F64
    legs: F64
    flags: tuple[bool, bool, bool]
    unstuck: bool = False


class LegPlanner:
    """Keep a Table-4-feasible pose velocity within the legs' limits, in pose space.

    Parameters
    ----------
    params : SafetyParams
    dt_s : float
        Step (s).
    geometry : StewartGeometry
    inv_acc : ndarray (6,)
        ``1 / Table 4 acceleration`` per DOF (s^2/m, s^2/rad).
    leg_min_m, leg_max_m : float
        Rod stroke minus the margin (m).
    neutral_legs : ndarray (6,)
        Leg lengths at the neutral pose (m).
    """

    def __init__(
        self,
        params: SafetyParams,
        dt_s: float,
        geometry: StewartGeometry,
        inv_acc: F64,
        leg_min_m: float,
        leg_max_m: float,
        neutral_legs: F64,
    ) -> None:
        self.geometry = geometry
        self.dt_s = dt_s
        self._inv_dt = 1.0 / dt_s
        self.plan_margin_m = 0.5 * params.rod_margin_m
        self._lo = leg_min_m + self.plan_margin_m
        self._hi = leg_max_m - self.plan_margin_m
        self._a_rod = params.rod_brake_acc_mps2
        self._vmax = _PLAN_HEADROOM * params.leg_vel_max_mps
        self._dvmax = _PLAN_HEADROOM * (params.leg_acc_max_mps2 * dt_s)
        # candidate grid of 1/24 steps; the arguments of plan_velocity after the step's state
        # and the geometry
        self.kernel_args = (
            np.linspace(-1.0, 1.0, 49),
            inv_acc,
            self._a_rod,
            dt_s,
            self._inv_dt,
            self._lo,
            self._hi,
            self._vmax,
            self._dvmax,
        )
        self._neutral_legs = neutral_legs

    def limit(
        self,
        x: F64,
        v: F64,
        legs: F64,
        lv_prev: F64,
        v_a: F64,
        legs_a: F64,
        lo_b: F64,
        hi_b: F64,
        may_unstick: bool,
    ) -> LegPlan:
        """Limit the pose stage's velocity ``v_a`` (its legs ``legs_a``) for the legs.

        Conditions on a candidate pose velocity (leg rates ``ldot`` by exact IK):

        * rod end stops: stopping is planned as proportional braking of the pose velocity
          (all DOF reach rest together) within Table 4's accelerations and
          ``rod_brake_acc_mps2`` per leg, taking ``T = max(max_j |v_j| / a_j,
          max_i |ldot_i| / a_rod)``; leg i then travels about ``ldot_i (dt + T / 2)``, which
          must fit before its end stop (minus half the margin);
        * leg speed ``|ldot| <= leg_vel_max`` and leg acceleration
          ``|ldot - ldot_prev| <= leg_acc_max dt`` (each with 0.5 % headroom).

        If ``v_a`` fails, the velocity is taken on the path from the hardest proportional
        braking Table 4 allows, through the planned braking continuation of the current
        velocity ``v``, to ``v_a`` (grid of 1/24 per segment, leg rates interpolated linearly),
        as far towards ``v_a`` as satisfies every condition (else the rod condition alone). All
        points of that path obey Table 4 (``lo_b``, ``hi_b``), so braking is
        direction-preserving and the pose stays within Table 4.

        With ``may_unstick`` (parking, or washing back after a fault) a platform stuck at rest
        (every step along the request would first push some leg further into the planning
        band; the request is per DOF, not a straight line in leg space) moves every leg
        straight back towards neutral instead, gently (fastest leg 5 mm/s, within every
        limit). During the ride, resting against a limit the washout pushes into is correct.

        Parameters
        ----------
        x, v : ndarray (6,)
            Current pose and pose velocity.
        legs, lv_prev : ndarray (6,)
            Current leg lengths (m) and leg velocities (m/s).
        """
        v_new, legs_new, f_rod, f_vel, f_acc, stuck = plan_velocity(
            x, v, legs, lv_prev, v_a, legs_a, lo_b, hi_b, self.geometry.ik_args, *self.kernel_args
        )
        flags = (f_rod, f_vel, f_acc)
        if may_unstick and stuck:
            v_new, unstuck = self._unstick(x, legs, lo_b, hi_b, lv_prev)
            return LegPlan(v_new, leg_lengths(x + v_new * self.dt_s, self.geometry), flags, unstuck)
        return LegPlan(v_new, legs_new, flags)

    def _unstick(self, x: F64, legs: F64, lo_b: F64, hi_b: F64, lv_prev: F64) -> tuple[F64, bool]:
        """Pose velocity moving all legs linearly towards neutral, within every bound."""
        dl = self._neutral_legs - legs
        if float(np.abs(dl).max()) <= 1e-9:
            return np.zeros(6), False
        try:
            v_dir = np.linalg.solve(pose_rate_jacobian(x, self.geometry), dl)
        except np.linalg.LinAlgError:
            return np.zeros(6), False
        if not bool(np.isfinite(v_dir).all()):
            return np.zeros(6), False
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(v_dir > 0.0, hi_b, lo_b)
            s_pose = np.where(v_dir != 0.0, bound / v_dir, np.inf)
        s = float(np.min(s_pose))
        amax = float(np.abs(dl).max())
        s = min(s, self._vmax / amax, self._dvmax / amax, _UNSTICK_LEG_SPEED_MPS / amax)
        if float(np.abs(lv_prev).max()) > 0.0:
            return np.zeros(6), False  # only from rest: the leg-acc bound assumes lv_prev = 0
        return v_dir * max(0.0, s), True


class LegBackstop:
    """Per-leg speed, acceleration and braking-curve limits inside the stroke minus the margin.

    Parameters
    ----------
    params : SafetyParams
    dt_s : float
        Step (s).
    leg_min_m, leg_max_m : float
        Rod stroke minus the margin (m).
    """

    def __init__(self, params: SafetyParams, dt_s: float, leg_min_m: float, leg_max_m: float):
        self.box = BoxLimiter(
            np.full(6, leg_min_m),
            np.full(6, leg_max_m),
            params.leg_vel_max_mps,
            params.leg_acc_max_mps2,
            dt_s,
        )
        self._estop_dv = params.estop_acc_mps2 * dt_s
        self._tol = TOL * params.leg_vel_max_mps
        self.kernel_args = (*self.box.kernel_args, self._tol, dt_s)
        """The arguments of :func:`backstop_step` after the step's state."""

    def step(self, legs: F64, v: F64, v_des: F64) -> tuple[F64, F64, bool, bool]:
        """Legs at ``legs`` moving at ``v`` asked for velocities ``v_des`` (m/s): the next
        lengths (m) and velocities (m/s), whether the velocities were limited and whether
        the last-resort position clip acted (:func:`backstop_step`)."""
        return backstop_step(legs, v, v_des, *self.kernel_args)

    def estop_velocity(self, v: F64) -> F64:
        """Leg velocities of the next emergency-stop step: all legs slow down together."""
        vmax = float(np.abs(v).max())
        if vmax <= 0.0:
            return np.zeros(6)
        return v * max(0.0, 1.0 - self._estop_dv / vmax)


@njit(cache=True)
def _blend(a: F64, b: F64, s: float) -> F64:
    """``a + s (b - a)`` entry by entry (the candidates' path)."""
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = a[i] + s * (b[i] - a[i])
    return out


@njit(cache=True)
def _braked(v: F64, t: float, dt: float, lo_b: F64, hi_b: F64) -> F64:
    """Proportional braking of ``v`` over ``t`` for one step (none left if ``t <= 0``),
    within this step's Table 4 bounds."""
    out = v * max(0.0, 1.0 - dt / t) if t > 0.0 else np.zeros(v.shape[0])
    for i in range(v.shape[0]):
        out[i] = clip_value(out[i], lo_b[i], hi_b[i])
    return out


@njit(cache=True)
def plan_velocity(
    x: F64,
    v: F64,
    legs: F64,
    lv_prev: F64,
    v_a: F64,
    legs_a: F64,
    lo_b: F64,
    hi_b: F64,
    ik_args: tuple[F64, F64, float],
    s_grid: F64,
    inv_a4: F64,
    a_rod: float,
    dt: float,
    inv_dt: float,
    lo: float,
    hi: float,
    vmax: float,
    dvmax: float,
) -> tuple[F64, F64, bool, bool, bool, bool]:
    """:meth:`LegPlanner.limit` before any unsticking, compiled: the pose velocity, its legs,
    the (rod, speed, acceleration) flags of the request, and whether the platform is stuck
    (no admissible motion along a request that moves)."""
    n = v_a.shape[0]
    lv_a = (legs_a - legs) * inv_dt
    ok = _leg_conditions(
        legs, lv_a.reshape(1, n), v_a.reshape(1, n), lv_prev, inv_a4, a_rod, dt, lo, hi, vmax, dvmax
    )
    f_rod, f_vel, f_acc = not ok[0, 0], not ok[1, 0], not ok[2, 0]
    if not (f_rod or f_vel or f_acc):
        return v_a.copy(), legs_a.copy(), False, False, False, False
    t4 = 0.0  # the state is finite (the layer keeps it so): no NaN to propagate here
    lv_max = 0.0
    for i in range(n):
        t4 = max(t4, abs(v[i]) * inv_a4[i])
        lv_max = max(lv_max, abs(lv_prev[i]))
    v_b = _braked(v, max(t4, lv_max / a_rod), dt, lo_b, hi_b)
    v_c = _braked(v, t4, dt, lo_b, hi_b)
    lv_b = (pose_leg_lengths(x + v_b * dt, *ik_args) - legs) * inv_dt
    lv_c = (pose_leg_lengths(x + v_c * dt, *ik_args) - legs) * inv_dt
    # candidates: s in [-1, 0] from v_c to v_b, s in [0, 1] from v_b to v_a
    k_n = s_grid.shape[0]
    vv = np.empty((k_n, n))
    lv = np.empty((k_n, n))
    for k in range(k_n):
        s = s_grid[k]
        if s >= 0.0:
            vv[k] = _blend(v_b, v_a, s)
            lv[k] = _blend(lv_b, lv_a, s)
        else:
            vv[k] = _blend(v_b, v_c, -s)
            lv[k] = _blend(lv_b, lv_c, -s)
    ok = _leg_conditions(legs, lv, vv, lv_prev, inv_a4, a_rod, dt, lo, hi, vmax, dvmax)
    pick, pick_rod = 0, -1
    for k in range(k_n):
        if ok[0, k]:
            pick_rod = k
            if ok[1, k] and ok[2, k]:
                pick = k
    if not (ok[0, pick] and ok[1, pick] and ok[2, pick]):
        pick = max(pick_rod, 0)
    v_new = vv[pick].copy()
    v_new_max = 0.0
    v_a_max = 0.0
    for i in range(n):
        v_new_max = max(v_new_max, abs(v_new[i]))
        v_a_max = max(v_a_max, abs(v_a[i]))
    stuck = v_new_max <= 1e-12 and v_a_max > 1e-12
    return v_new, pose_leg_lengths(x + v_new * dt, *ik_args), f_rod, f_vel, f_acc, stuck


@njit(cache=True)
def _leg_conditions(
    legs: F64,
    lv: F64,
    vv: F64,
    lv_prev: F64,
    inv_a4: F64,
    a_rod: float,
    dt: float,
    lo: float,
    hi: float,
    vmax: float,
    dvmax: float,
) -> NDArray[np.bool_]:
    """The leg conditions of :meth:`LegPlanner.limit` for candidate pose velocities ``vv``
    (K, 6) with leg rates ``lv`` (K, 6): rows (rod stop, speed, acceleration) of (3, K), each
    True where the candidate meets it.

    Rod stop: with ``T = max(max_j |vv_j| / a_j, max_i |lv_i| / a_rod)`` every leg ends its
    planned stop ``legs + lv (dt + T / 2)`` inside ``[lo, hi]``, or moves back inwards. A leg
    already inside the planning band (between the margin and half of it) may always move back
    inwards; without that, a platform that came to rest in the band (the linear plan missed
    some curvature) could find no admissible velocity at all and stay stuck there, never
    parking.
    """
    k_n, n = lv.shape
    ok = np.empty((3, k_n), dtype=np.bool_)
    for k in range(k_n):
        t_pose = 0.0
        lv_max = 0.0
        dlv_max = 0.0
        for i in range(n):
            t_pose = max(t_pose, abs(vv[k, i]) * inv_a4[i])
            lv_max = max(lv_max, abs(lv[k, i]))
            dlv_max = max(dlv_max, abs(lv[k, i] - lv_prev[i]))
        t = max(t_pose, lv_max / a_rod)
        rod = True
        for i in range(n):
            g = legs[i] + lv[k, i] * (dt + 0.5 * t)
            rod = rod and (g >= lo or lv[k, i] >= 0.0) and (g <= hi or lv[k, i] <= 0.0)
        ok[0, k] = rod
        ok[1, k] = lv_max <= vmax
        ok[2, k] = dlv_max <= dvmax
    return ok


@njit(cache=True)
def _backstop(
    v: F64, v_des: F64, lo: F64, hi: F64, wall_lo: F64, wall_hi: F64, tol: float
) -> tuple[F64, bool]:
    """:meth:`LegBackstop.limit` within the bounds ``lo``/``hi`` and walls of this step."""
    n = v.shape[0]
    v_new = np.empty(n)
    inside = True
    for i in range(n):
        inside = inside and v_des[i] <= hi[i] + tol and v_des[i] >= lo[i] - tol
    if inside:
        for i in range(n):
            v_new[i] = min(max(v_des[i], lo[i]), hi[i])
        return v_new, False
    # one common scale on the velocity change of the legs whose current velocity is
    # feasible; a leg that must brake (current velocity above its curve) is clipped alone
    s = math.inf
    for i in range(n):
        delta = v_des[i] - v[i]
        s_i = 1.0
        if v[i] <= hi[i] and v[i] >= lo[i] and abs(delta) > 0.0:
            s_i = ((hi[i] - v[i]) if delta > 0.0 else (lo[i] - v[i])) / delta
        s = min(s, s_i)
    s = min(max(s, 0.0), 1.0)
    for i in range(n):
        x = min(max(v[i] + s * (v_des[i] - v[i]), lo[i]), hi[i])
        # the walls win over everything else (only matters if rounding made bounds cross)
        v_new[i] = min(max(x, wall_lo[i]), wall_hi[i])
    return v_new, True


@njit(cache=True)
def backstop_step(
    legs: F64,
    v: F64,
    v_des: F64,
    lo: F64,
    hi: F64,
    v_max: F64,
    dv: F64,
    two_a: F64,
    inv_dt: float,
    d_crit: F64,
    tol: float,
    dt: float,
) -> tuple[F64, F64, bool, bool]:
    """One backstop step, compiled: the box bounds of the stroke minus the margin, the limited
    velocities, the lengths they reach clipped to that stroke (the velocities then follow the
    clip), and whether the limit and the clip acted."""
    b_lo, b_hi, w_lo, w_hi = box_bounds(lo, hi, v_max, dv, two_a, inv_dt, d_crit, legs, v)
    v_new, changed = _backstop(v, v_des, b_lo, b_hi, w_lo, w_hi, tol)
    legs_new, clip = clip_to_box(legs + v_new * dt, lo, hi)
    if clip:
        v_new = (legs_new - legs) / dt
    return legs_new, v_new, changed, clip
