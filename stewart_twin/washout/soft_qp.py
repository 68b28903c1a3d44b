"""The MPC's QP with its state constraints made soft: always feasible, exact where it can be.

When the hard QP of a step has no solution (a violent cue, a state left by the safety layer or a
fault), the controller does not coast on an old plan: it solves the same problem with every
general row ``bl <= A u <= bu`` relaxed by its own slack ``s_i >= 0``, priced linearly::

    minimise  1/2 u'Hu + f'u + sum_i w_i s_i + 1/2 eps |s|^2
    s.t.      bl - s <= A u <= bu + s,   s >= 0,   lb <= u <= ub  (hard: actuator authority)

A linear (L1) price is an exact penalty: for ``w_i`` above the row's Lagrange multiplier the
relaxed optimum is the hard optimum whenever that is feasible, so the slack is used only where
no plan meets the row, and then as little as the weights say. The tiny quadratic term keeps
the problem strictly convex. Solved by Clarabel (interior point, sparse).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

F64 = NDArray[np.float64]

_SLACK_EPS = 1e-6


@dataclass(frozen=True)
class SoftSolution:
    """Result of :func:`solve_soft`.

    Attributes
    ----------
    x : ndarray (n,) or None
        The plan, or None if the solver failed.
    slack : ndarray (m,)
        Slack used per general row (row units: m, m/s, m/s^2).
    status : str
        ``"optimal"`` or the solver's status.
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


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.max_iter = 100
    s.presolve_enable = False
    return s


def solve_soft(
    h: F64, f: F64, a: F64, bl: F64, bu: F64, lb: F64, ub: F64, weights: F64
) -> SoftSolution:
    """Solve the relaxed QP (module docstring).

    Parameters
    ----------
    h : ndarray (n, n)
        Positive definite Hessian.
    f : ndarray (n,)
        Linear cost.
    a : ndarray (m, n)
        General rows; ``bl``/``bu`` (m,) their bounds (may be infinite on one side).
    lb, ub : ndarray (n,)
        Hard simple bounds on ``u``.
    weights : ndarray (m,)
        Linear price of each row's slack (cost units per row unit).

    Returns
    -------
    SoftSolution
    """
    t0 = time.perf_counter()
    n, m = h.shape[0], a.shape[0]
    up = np.isfinite(bu)
    lo = np.isfinite(bl)
    eye_m = sp.identity(m, format="csr")
    a_s = sp.csr_matrix(a)
    # rows: A u - s <= bu ; -A u - s <= -bl ; -s <= 0 ; u <= ub ; -u <= -lb
    g = sp.vstack(
        [
            sp.hstack([a_s[up], -eye_m[up]]),
            sp.hstack([-a_s[lo], -eye_m[lo]]),
            sp.hstack([sp.csr_matrix((m, n)), -eye_m]),
            sp.hstack([sp.identity(n), sp.csr_matrix((n, m))]),
            sp.hstack([-sp.identity(n), sp.csr_matrix((n, m))]),
        ],
        format="csc",
    )
    b = np.concatenate([bu[up], -bl[lo], np.zeros(m), ub, -lb])
    p = sp.block_diag([sp.csc_matrix(h), _SLACK_EPS * sp.identity(m)], format="csc")
    q = np.concatenate([f, weights])
    solver = clarabel.DefaultSolver(
        sp.triu(p, format="csc"), q, g, b, [clarabel.NonnegativeConeT(b.size)], _settings()
    )
    sol = solver.solve()
    status = str(sol.status)
    dt = time.perf_counter() - t0
    z = np.asarray(sol.x, dtype=float)
    ok = status in ("Solved", "AlmostSolved") and z.size == n + m and bool(np.all(np.isfinite(z)))
    if not ok:
        return SoftSolution(None, np.zeros(m), status, dt)
    return SoftSolution(z[:n].copy(), np.maximum(z[n:], 0.0), "optimal", dt)
