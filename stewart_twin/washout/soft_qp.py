"""The MPC's QP with its state constraints made soft: always feasible, exact where it can be.

When the hard QP of a step has no solution (a violent cue, a state left by the safety layer or a
fault), or the solver gives up on it, the controller does not coast on an old plan: it solves the
same problem with every general row ``bl <= A u <= bu`` relaxed by the slack ``s_g >= 0`` of its
group ``g`` (Table 4 box, stopping envelope, rods, leg speed, leg acceleration, leg force),
priced linearly::

    minimise  1/2 u'Hu + f'u + sum_g w_g s_g + 1/2 eps |s|^2
    s.t.      bl_i - s_g(i) <= a_i u <= bu_i + s_g(i),   s >= 0,   lb <= u <= ub (hard)

A linear price on the largest violation of a group is an exact penalty: once ``w_g`` exceeds the
sum of the group's Lagrange multipliers the relaxed optimum is the hard optimum whenever that is
feasible, so slack is used only where no plan meets the rows, and then as little as the prices
allow. The actuator bounds on ``u`` stay hard (always satisfiable). ``eps`` keeps the Hessian
positive definite. Solved by DAQP (dense dual active set; one slack per group keeps it small).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

_INF = 1e30
"""DAQP's infinity."""
_SLACK_EPS = 1e-4
"""Quadratic slack weight relative to the largest Hessian entry."""


@dataclass(frozen=True)
class SoftSolution:
    """Result of :func:`solve_soft`.

    Attributes
    ----------
    x : ndarray (n,) or None
        The plan, or None if the solver failed.
    slack : ndarray (n_groups,)
        Slack used per group (the rows' unit: m, m/s, m/s^2, kN).
    status : str
        ``"optimal"`` or the solver's exit flag.
    solve_time_s : float
        Wall time of setup and solve (s).
    """

    x: F64 | None
    slack: F64
    status: str
    solve_time_s: float

    @property
    def max_slack(self) -> float:
        """The largest slack used (0 when every row held)."""
        return float(self.slack.max(initial=0.0))


def solve_soft(
    h: F64,
    f: F64,
    a: F64,
    bl: F64,
    bu: F64,
    lb: F64,
    ub: F64,
    groups: NDArray[np.int_],
    prices: F64,
) -> SoftSolution:
    """Solve the relaxed QP (module docstring).

    Parameters
    ----------
    h : ndarray (n, n)
        Positive definite Hessian.
    f : ndarray (n,)
        Linear cost.
    a : ndarray (m, n)
        General rows; ``bl``/``bu`` (m,) their bounds (``inf`` for none).
    lb, ub : ndarray (n,)
        Hard simple bounds on ``u``.
    groups : ndarray of int (m,)
        Slack group of each row, ``0 .. n_groups - 1``.
    prices : ndarray (n_groups,)
        Linear price of each group's slack (cost units per row unit), > 0.

    Returns
    -------
    SoftSolution
    """
    t0 = time.perf_counter()
    n, m = h.shape[0], a.shape[0]
    k = prices.size
    up = np.flatnonzero(np.isfinite(bu))
    lo = np.flatnonzero(np.isfinite(bl))
    e = np.zeros((m, k))
    e[np.arange(m), groups] = 1.0
    # a_i u - s_g <= bu_i  and  a_i u + s_g >= bl_i
    rows = np.vstack([np.hstack([a[up], -e[up]]), np.hstack([a[lo], e[lo]])])
    upper = np.concatenate([ub, np.full(k, _INF), bu[up], np.full(lo.size, _INF)])
    lower = np.concatenate([lb, np.zeros(k), np.full(up.size, -_INF), bl[lo]])
    hz = np.zeros((n + k, n + k))
    hz[:n, :n] = h
    hz[n:, n:] = np.eye(k) * (_SLACK_EPS * float(np.abs(h).max(initial=1.0)))
    fz = np.concatenate([f, prices])
    x, _fval, flag, _info = daqp.solve(
        np.ascontiguousarray(hz),
        fz,
        np.ascontiguousarray(rows),
        upper,
        lower,
        np.zeros(upper.size, dtype=np.int32),
        primal_tol=1e-9,
    )
    dt = time.perf_counter() - t0
    x = np.asarray(x, dtype=float)
    if flag < 1 or x.size != n + k or not np.all(np.isfinite(x)):
        return SoftSolution(None, np.zeros(k), f"exitflag {flag}", dt)
    return SoftSolution(x[:n].copy(), np.maximum(x[n:], 0.0), "optimal", dt)
