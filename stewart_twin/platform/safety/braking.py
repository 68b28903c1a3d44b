"""The braking curve: the fastest approach to a wall that can still stop before it.

With semi-implicit Euler (``v_k`` applied over step k, ``x_k = x_{k-1} + v_k dt``) and a
deceleration ``a`` per step, a velocity ``v`` towards a wall at distance ``d`` can be stopped
in time if ``d >= (v + a dt / 2)^2 / (2 a)`` (conservative by at most ``a dt^2 / 8``), or
``v <= d / dt`` while ``v <= a dt``. :func:`braking_speed` is the larger of the two bounds. The
set is invariant: if ``v_k`` obeys the bound at ``d_{k-1}``, then ``v_k - a dt`` obeys it at
``d_k``, so the bounds of the next step are never contradictory (``a <=`` the acceleration
limit). Hence the layer decelerates *within the stroke* instead of clipping position into the
wall (which would give a velocity step and an acceleration spike at the head).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

__all__ = ["BoxLimiter", "braking_speed"]


def braking_speed(distance: ArrayLike, acc: ArrayLike, dt_s: float) -> F64:
    """Largest velocity towards a wall that can still be stopped before it, per step.

    Parameters
    ----------
    distance : array_like
        Distance to the wall (m or rad), >= 0 (negative values are treated as 0).
    acc : array_like
        Deceleration available (m/s^2 or rad/s^2), > 0.
    dt_s : float
        Step (s); velocities are applied over a step by semi-implicit Euler.

    Returns
    -------
    ndarray
        ``max(min(d / dt, a dt), sqrt(2 a d) - a dt / 2)`` (m/s or rad/s), >= 0, with
        ``d = max(distance, 0)``. Invariant under braking at ``a``: see the module docstring.
    """
    d, a = np.broadcast_arrays(np.asarray(distance, dtype=float), np.asarray(acc, dtype=float))
    out = np.empty(d.shape)
    _braking_speed_into(d.ravel(), a.ravel(), float(dt_s), out.reshape(-1))
    return out


@njit(cache=True)
def _braking_speed_into(d: F64, a: F64, dt_s: float, out: F64) -> None:
    inv_dt = 1.0 / dt_s
    for i in range(d.shape[0]):
        out[i] = braking_speed_entry(d[i], a[i] * dt_s, 2.0 * a[i], inv_dt)


@njit(cache=True)
def braking_speed_entry(d: float, a_dt: float, two_a: float, inv_dt: float) -> float:
    """:func:`braking_speed` of one entry, with precomputed ``a dt``, ``2 a``, ``1 / dt``:
    the one implementation of the curve, compiled."""
    d = max(d, 0.0)
    return max(min(d * inv_dt, a_dt), math.sqrt(two_a * d) - 0.5 * a_dt)


@njit(cache=True)
def clip_to_box(x: F64, lo: F64, hi: F64) -> tuple[F64, bool]:
    """``min(max(x, lo), hi)`` entry by entry, and whether any entry changed."""
    out = np.empty(x.shape[0])
    changed = False
    for i in range(x.shape[0]):
        out[i] = min(max(x[i], lo[i]), hi[i])
        changed = changed or out[i] != x[i]
    return out, changed


@njit(cache=True)
def box_bounds(
    lo: F64, hi: F64, v_max: F64, dv: F64, two_a: F64, inv_dt: float, d_crit: F64, x: F64, v: F64
) -> tuple[F64, F64, F64, F64]:
    """:meth:`BoxLimiter.bounds`, entry by entry (same operations, same bits)."""
    n = x.shape[0]
    near = False
    for i in range(n):
        near = near or hi[i] - x[i] < d_crit[i] or x[i] - lo[i] < d_crit[i]
    b_lo, b_hi = np.empty(n), np.empty(n)
    w_lo, w_hi = np.empty(n), np.empty(n)
    for i in range(n):
        if near:  # else every face is farther than the braking distance
            w_hi[i] = braking_speed_entry(hi[i] - x[i], dv[i], two_a[i], inv_dt)
            w_lo[i] = -braking_speed_entry(x[i] - lo[i], dv[i], two_a[i], inv_dt)
        else:
            w_hi[i] = math.inf
            w_lo[i] = -math.inf
        top = min(min(v_max[i], v[i] + dv[i]), w_hi[i])
        bot = max(max(-v_max[i], v[i] - dv[i]), w_lo[i])
        b_lo[i] = bot
        b_hi[i] = max(bot, top)
    return b_lo, b_hi, w_lo, w_hi


class BoxLimiter:
    """Velocity bounds of one step inside a box ``[lo, hi]``: speed, acceleration, braking.

    The common kernel of the pose stage (Table 4 box) and the leg backstop (rod stroke).

    Parameters
    ----------
    lo, hi : array_like
        The box (m or rad).
    v_max : array_like or float
        Speed bound (m/s or rad/s).
    a_max : array_like or float
        Acceleration bound, also the braking deceleration (m/s^2 or rad/s^2).
    dt_s : float
        Step (s).
    """

    def __init__(
        self, lo: ArrayLike, hi: ArrayLike, v_max: ArrayLike, a_max: ArrayLike, dt_s: float
    ) -> None:
        self.lo = np.array(lo, dtype=float)
        self.hi = np.array(hi, dtype=float)
        self.v_max = np.array(v_max, dtype=float) if np.ndim(v_max) else float(v_max)  # type: ignore[arg-type]
        a = np.array(a_max, dtype=float) if np.ndim(a_max) else float(a_max)  # type: ignore[arg-type]
        self.dv = a * dt_s
        self.two_a = 2.0 * a
        self.inv_dt = 1.0 / dt_s
        # distance beyond which a braking curve cannot bind (it exceeds the speed limit)
        vl = self.v_max + 0.5 * self.dv
        self.d_crit = vl * vl / self.two_a
        n = self.lo.shape
        # the box as box_bounds (and kernels built on it) take it, per-entry arrays:
        # lo, hi, v_max, a dt, 2 a, 1 / dt, d_crit
        v_max_, dv_, two_a_, d_crit_ = (
            np.broadcast_to(np.asarray(a, dtype=float), n).copy()
            for a in (self.v_max, self.dv, self.two_a, self.d_crit)
        )
        self.kernel_args = (self.lo, self.hi, v_max_, dv_, two_a_, self.inv_dt, d_crit_)

    def bounds(self, x: F64, v: F64) -> tuple[F64, F64, F64, F64]:
        """Velocity bounds ``(lo, hi)`` of the next step and the walls ``(wall_lo, wall_hi)``.

        ``hi = min(v_max, v + a dt, wall_hi)``, ``lo = max(-v_max, v - a dt, wall_lo)``, the
        walls the braking curves of both faces (infinite when every face is farther than the
        braking distance). ``lo <= hi`` always; where rounding would make them cross, ``hi``
        is raised to ``lo`` (callers let the walls win afterwards).
        """
        return box_bounds(*self.kernel_args, x, v)
