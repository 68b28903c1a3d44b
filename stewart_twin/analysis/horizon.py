"""The MPC's problem over a whole horizon in sparse form (states kept as variables).

The one builder of the sparse whole-horizon problem: the optimal bound and the score minimum
(:mod:`stewart_twin.analysis.optimal`) and the sparse solver comparison of the benchmarks build
their dynamics, cost and constraint rows here. The real-time MPC uses the condensed form of the
same cost (:func:`stewart_twin.washout.qp.condensed_cost`).

Variables ``z = [x_1 .. x_N (n_x each), u_0 .. u_{N-1} (6 each)]``: the model state at grid
points ``1..N`` (point ``k`` ends interval ``k - 1``) and one input per interval, equal within a
move block (equality links). Cost, in the ``0.5 z' P z + q' z + const`` convention, the
quadrature form of :mod:`stewart_twin.washout.qp`::

    J = sum_k dt_k [ (y_k - r_k)' Q (y_k - r_k) + p_k' W_p p_k + v_k' W_v v_k + u_k' R u_k ]
        + p_N' T_p p_N + v_N' T_v v_N  +  sum_j w_jerk (u_j - u_{j-1})^2 / tau_j

over the moves ``j`` (``tau_j`` the time move ``j - 1`` is held, ``tau_0`` the first interval,
``u_{-1}`` the input applied before the horizon). Constraint rows are two-sided,
``lo <= G z <= hi`` (:class:`Rows`); rows whose values change between solves (rods, envelopes,
legs) keep every entry of their blocks, zeros included, so their sparsity pattern does not
depend on the values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from stewart_twin.core.limits import WorkspaceLimits
from stewart_twin.perception.vestibular import DiscreteStateSpace
from stewart_twin.platform.kinematics import StewartGeometry, leg_lengths, pose_rate_jacobian
from stewart_twin.washout.platform_model import POS, VEL, PredictionGrid
from stewart_twin.washout.qp import CostWeights

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class Rows:
    """Two-sided constraint rows ``lo <= g z <= hi``."""

    g: sp.csc_matrix
    lo: F64
    hi: F64


def stack_rows(rows: Sequence[Rows]) -> Rows:
    """One :class:`Rows` of several, in order."""
    return Rows(
        sp.vstack([r.g for r in rows], format="csc"),
        np.concatenate([r.lo for r in rows]),
        np.concatenate([r.hi for r in rows]),
    )


class HorizonProblem:
    """Dynamics, cost and constraint rows of the whole-horizon problem (module docstring).

    Parameters
    ----------
    steps : sequence of DiscreteStateSpace
        ZOH model of every interval (``platform_model.discretize_grid``); their ``c`` is the
        perceived-output map.
    grid : PredictionGrid
        Interval lengths (s) and move blocking.
    weights : CostWeights
        ``MPCParams.cost_weights()``.
    w_jerk : ndarray (6,), optional
        ``MPCParams.jerk_weights()``; None: no jerk term.
    """

    def __init__(
        self,
        steps: Sequence[DiscreteStateSpace],
        grid: PredictionGrid,
        weights: CostWeights,
        w_jerk: F64 | None = None,
    ) -> None:
        if len(steps) != grid.n_points:
            raise ValueError(f"{len(steps)} interval models for {grid.n_points} intervals")
        self.steps = list(steps)
        self.grid = grid
        self.weights = weights
        self.w_jerk = None if w_jerk is None else np.asarray(w_jerk, dtype=float)
        self.c = self.steps[0].c
        self.n = grid.n_points
        self.nx = self.steps[0].a.shape[0]
        self.nu = self.steps[0].b.shape[1]
        self.n_x_vars = self.nx * self.n
        self.n_vars = self.n_x_vars + self.nu * self.n
        self.hessian = self._hessian()
        self._a_eq: sp.csc_matrix | None = None

    # -- indexing ------------------------------------------------------------------------------
    def x_cols(self, points: I64) -> I64:
        """First column of the state at each grid point (0-based: point ``k`` ends interval k)."""
        return self.nx * np.asarray(points, dtype=np.int64)

    def u_cols(self, intervals: I64) -> I64:
        """First column of the input of each interval."""
        return self.n_x_vars + self.nu * np.asarray(intervals, dtype=np.int64)

    def states(self, z: F64) -> F64:
        """States (N, n_x) at grid points ``1..N``."""
        return z[: self.n_x_vars].reshape(self.n, self.nx)

    def inputs(self, z: F64) -> F64:
        """Inputs (N, 6), one per interval."""
        return z[self.n_x_vars : self.n_vars].reshape(self.n, self.nu)

    def stack(self, states: F64, inputs: F64) -> F64:
        """``z`` of a trajectory (inverse of :meth:`states` and :meth:`inputs`)."""
        return np.concatenate([np.ravel(states), np.ravel(inputs)])

    def block_rows(self, cols: I64, blocks: F64) -> sp.csc_matrix:
        """Rows (K r, n_vars): block ``k`` (r, w) of ``blocks`` (K, r, w) at columns ``cols[k]..``.

        Every entry of the blocks is kept (zeros included): a fixed sparsity pattern.
        """
        k, r, w = blocks.shape
        rows = np.broadcast_to(np.arange(k * r).reshape(k, r, 1), (k, r, w))
        cols2 = np.asarray(cols, dtype=np.int64)[:, None, None] + np.arange(w)[None, None, :]
        cols2 = np.broadcast_to(cols2, (k, r, w))
        return sp.coo_matrix(
            (blocks.ravel(), (rows.ravel(), cols2.ravel())), shape=(k * r, self.n_vars)
        ).tocsc()

    # -- cost ------------------------------------------------------------------------------------
    def _move_starts(self) -> I64:
        return np.searchsorted(self.grid.move_of_interval, np.arange(self.grid.n_moves))

    def _jerk_taus(self) -> F64:
        g = self.grid
        hold = np.bincount(g.move_of_interval, weights=g.intervals_s, minlength=g.n_moves)
        return np.concatenate([[g.intervals_s[0]], hold[:-1]])

    def _hessian(self) -> sp.csc_matrix:
        w, dt, n, nx = self.weights, self.grid.intervals_s, self.n, self.nx
        qx = self.c.T @ (w.q[:, None] * self.c)
        qx[POS, POS] += np.diag(w.w_pos)
        qx[VEL, VEL] += np.diag(w.w_vel)
        term = np.zeros((nx, nx))
        term[POS, POS] = np.diag(w.t_pos)
        term[VEL, VEL] = np.diag(w.t_vel)
        p_x = sp.kron(sp.diags(2.0 * dt), sp.csc_matrix(qx), format="csc")
        p_x = p_x + sp.block_diag([sp.csc_matrix((nx * (n - 1), nx * (n - 1))), 2.0 * term])
        p_u = sp.diags(np.kron(2.0 * dt, w.r))
        if self.w_jerk is not None:
            d = self._jerk_difference()
            p_u = p_u + sp.kron(d.T @ sp.diags(2.0 / self._jerk_taus()) @ d, sp.diags(self.w_jerk))
        return sp.block_diag([p_x, p_u], format="csc")

    def _jerk_difference(self) -> sp.csr_matrix:
        """(n_moves, N): ``u_j - u_{j-1}`` of the moves, taken at their first intervals."""
        starts = self._move_starts()
        m = starts.size
        rows = np.concatenate([np.arange(m), np.arange(1, m)])
        cols = np.concatenate([starts, starts[:-1]])
        vals = np.concatenate([np.ones(m), -np.ones(m - 1)])
        return sp.csr_matrix((vals, (rows, cols)), shape=(m, self.n))

    def gradient(self, reference: F64, u_prev: F64 | None = None) -> tuple[F64, float]:
        """Linear term ``q`` and constant of the cost for reference ``r`` (N, 6) at points 1..N.

        ``u_prev``: the input applied before the horizon (jerk term only; default zero).
        """
        w, dt = self.weights, self.grid.intervals_s
        rq = reference * w.q
        q = np.zeros(self.n_vars)
        q[: self.n_x_vars] = (-2.0 * dt[:, None] * (rq @ self.c)).ravel()
        const = float(np.sum(dt * np.sum(reference * rq, axis=1)))
        if self.w_jerk is not None and u_prev is not None:
            g0 = self.w_jerk * np.asarray(u_prev, dtype=float) / self._jerk_taus()[0]
            q[self.n_x_vars : self.n_x_vars + self.nu] -= 2.0 * g0
            const += float(np.dot(g0, u_prev))
        return q, const

    def cost(self, z: F64, reference: F64, u_prev: F64 | None = None) -> float:
        """Value of the cost at ``z``."""
        q, const = self.gradient(reference, u_prev)
        return float(0.5 * z @ (self.hessian @ z) + q @ z + const)

    # -- equalities --------------------------------------------------------------------------
    def dynamics(self, x0: F64) -> tuple[sp.csc_matrix, F64]:
        """``x_{k+1} = A_k x_k + B_k u_k`` from ``x0`` and the move links, as ``A_eq z = b_eq``.

        ``A_eq`` does not depend on ``x0`` (built once); ``b_eq`` does.
        """
        if self._a_eq is None:
            self._a_eq = self._dynamics_matrix()
        b_eq = np.zeros(self._a_eq.shape[0])
        b_eq[: self.nx] = self.steps[0].a @ np.asarray(x0, dtype=float)
        return self._a_eq, b_eq

    def _dynamics_matrix(self) -> sp.csc_matrix:
        nx, nu = self.nx, self.nu
        eye = sp.eye(self.n_x_vars, format="csr")
        sub = sp.block_diag([sp.csr_matrix(s.a) for s in self.steps[1:]], format="csr")
        shift = sp.bmat([[None, sp.csr_matrix((nx, nx))], [sub, None]], format="csr")
        bb = sp.block_diag([sp.csr_matrix(s.b) for s in self.steps], format="csr")
        dyn = sp.hstack([eye - shift, -bb])
        links = np.flatnonzero(np.diff(self.grid.move_of_interval) == 0) + 1
        if links.size:
            cur = self.u_cols(links)[:, None] + np.arange(nu)
            rows = np.arange(nu * links.size)
            lk = sp.csr_matrix(
                (
                    np.concatenate([np.ones(rows.size), -np.ones(rows.size)]),
                    (np.concatenate([rows, rows]), np.concatenate([cur.ravel(), cur.ravel() - nu])),
                ),
                shape=(rows.size, self.n_vars),
            )
            dyn = sp.vstack([dyn, lk])
        return sp.csc_matrix(dyn)

    # -- inequality rows ---------------------------------------------------------------------
    def box_rows(self, points: I64, limits: WorkspaceLimits, margin: float = 0.0) -> Rows:
        """Table 4 pose (6) and rate (6) limits at grid points ``points``, each ``margin``
        inside its face (:meth:`~stewart_twin.core.limits.WorkspaceLimits.pose_rate_bounds`)."""
        pts = np.asarray(points, dtype=np.int64)
        sel = sp.hstack([sp.eye(12), sp.csr_matrix((12, self.nx - 12))])
        pick = sp.csr_matrix(
            (np.ones(pts.size), (np.arange(pts.size), pts)), shape=(pts.size, self.n)
        )
        g = sp.hstack([sp.kron(pick, sel), sp.csr_matrix((12 * pts.size, self.nu * self.n))])
        lo, hi = limits.pose_rate_bounds(margin)
        return Rows(sp.csc_matrix(g), np.tile(lo, pts.size), np.tile(hi, pts.size))

    def input_rows(self, limits: WorkspaceLimits) -> Rows:
        """Table 4 accelerations on every input."""
        g = sp.hstack([sp.csr_matrix((self.nu * self.n, self.n_x_vars)), sp.eye(self.nu * self.n)])
        hi = np.tile(limits.acc_max, self.n)
        return Rows(sp.csc_matrix(g), -hi, hi)

    def stopping_rows(self, point: int, vel0: F64, limits: WorkspaceLimits) -> Rows:
        """Pose stopping envelope ``pos_min <= p + v |v0| / (2 a_max) <= pos_max`` at ``point``.

        The stopping-distance condition ``p + v |v| / (2 a_max)`` linearised about the rate
        ``vel0``, as the MPC's rows at its last fine point.
        """
        c = np.abs(np.asarray(vel0, dtype=float)) / (2.0 * limits.acc_max)
        blk = np.hstack([np.eye(6), np.diag(c)])[None]
        return Rows(self.block_rows(self.x_cols([point]), blk), limits.pos_min, limits.pos_max)

    def rod_rows(
        self,
        points: I64,
        pbar: F64,
        geometry: StewartGeometry,
        lo_m: float,
        hi_m: float,
        brake_s: F64 | None = None,
        jac: F64 | None = None,
    ) -> Rows:
        """Rod lengths (eqs 14-15) linearised about poses ``pbar`` (K, 6) at ``points``.

        ``l(p) ~ l(pbar) + J(pbar) (p - pbar)`` within ``[lo_m, hi_m]``. With ``brake_s``
        (K, 6) or (K,), seconds of travel at the leg rate ``J v``, the rows bound the stopping
        envelope ``l + brake_s J v`` instead. ``jac``: ``pose_rate_jacobian(pbar)`` if known.
        """
        if jac is None:
            jac = pose_rate_jacobian(pbar, geometry)
        off = leg_lengths(pbar, geometry) - np.einsum("kij,kj->ki", jac, pbar)
        if brake_s is None:
            blk = np.concatenate([jac, np.zeros_like(jac)], axis=2)
        else:
            c = np.broadcast_to(np.asarray(brake_s, dtype=float).reshape(len(jac), -1), off.shape)
            blk = np.concatenate([jac, c[:, :, None] * jac], axis=2)
        off = off.ravel()
        return Rows(self.block_rows(self.x_cols(points), blk), lo_m - off, hi_m - off)

    def leg_rate_rows(self, points: I64, jac: F64, vmax_mps: float) -> Rows:
        """Leg speeds ``|J_k v_k| <= vmax`` at ``points`` (``jac`` (K, 6, 6))."""
        blk = np.concatenate([np.zeros_like(jac), jac], axis=2)
        hi = np.full(6 * len(jac), float(vmax_mps))
        return Rows(self.block_rows(self.x_cols(points), blk), -hi, hi)

    def leg_acc_rows(self, intervals: I64, jac: F64, amax_mps2: float) -> Rows:
        """Leg accelerations ``|J_k u_k| <= amax`` on the inputs of ``intervals``."""
        hi = np.full(6 * len(jac), float(amax_mps2))
        return Rows(self.block_rows(self.u_cols(intervals), jac), -hi, hi)


# --------------------------------------------------------------------------------------------
# Solver
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ConicSolution:
    """Outcome of :func:`solve_conic`.

    Attributes
    ----------
    x : ndarray
        Primal solution (the solver's last iterate if not solved).
    status : str
        Clarabel's status name (``"Solved"``, ``"AlmostSolved"``, ``"PrimalInfeasible"``, ...).
    solved : bool
        ``status == "Solved"``.
    iterations : int
    objective : float
        ``0.5 x' P x + q' x``.
    """

    x: F64
    status: str
    solved: bool
    iterations: int
    objective: float


def solve_conic(
    p: sp.spmatrix | None,
    q: F64,
    eq: tuple[sp.spmatrix, F64],
    ineq: Rows,
    socs: Sequence[tuple[sp.spmatrix, F64]] = (),
    tol: float | None = None,
    max_iter: int = 200,
) -> ConicSolution:
    """Minimise ``0.5 x' P x + q' x`` s.t. ``A x = b``, ``lo <= G x <= hi``, ``b_i - A_i x`` in a
    second-order cone ``||s[1:]|| <= s[0]`` for each ``(A_i, b_i)`` of ``socs`` (Clarabel).

    Infinite bounds in ``lo``, ``hi`` drop that side of the row.

    ``tol``: Clarabel's gap and feasibility tolerances (None: its defaults). ``P`` (None: 0)
    may be given whole; its upper triangle is used.
    """
    n = q.size
    a_eq, b_eq = eq
    pu = sp.csc_matrix((n, n)) if p is None else sp.triu(p, format="csc")
    g = sp.csr_matrix(ineq.g)
    up, dn = np.isfinite(ineq.hi), np.isfinite(ineq.lo)  # one-sided rows: only their finite side
    a = sp.vstack([a_eq, g[up], -g[dn], *(s[0] for s in socs)], format="csc")
    b = np.concatenate([b_eq, ineq.hi[up], -ineq.lo[dn], *(s[1] for s in socs)])
    n_ineq = int(np.count_nonzero(up) + np.count_nonzero(dn))
    cones = [clarabel.ZeroConeT(a_eq.shape[0]), clarabel.NonnegativeConeT(n_ineq)]
    cones += [clarabel.SecondOrderConeT(s[0].shape[0]) for s in socs]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = int(max_iter)
    if tol is not None:
        settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = float(tol)
    sol = clarabel.DefaultSolver(pu, np.asarray(q, dtype=float), a, b, cones, settings).solve()
    status = str(sol.status).rsplit(".", 1)[-1]
    return ConicSolution(
        np.asarray(sol.x), status, status == "Solved", int(sol.iterations), float(sol.obj_val)
    )
