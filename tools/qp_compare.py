"""Solver-comparison QP backends for the benchmarks (not used by the washouts at run time).

``QpsolversBackend`` (any solver through qpsolvers' one-shot API), ``OsqpBackend`` (OSQP native
on the dense condensed QP) and ``SparseQP`` (the MPC problem with states kept as variables,
built by :class:`stewart_twin.analysis.horizon.HorizonProblem`, OSQP native). They follow
:class:`stewart_twin.washout.qp.QPBackend` and need the ``bench`` extra
(``pip install stewart-twin[bench]``: osqp, qpsolvers, quadprog).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from stewart_twin.analysis.horizon import HorizonProblem, stack_rows
from stewart_twin.core.limits import WorkspaceLimits
from stewart_twin.washout.platform_model import POS, VEL, CondensedPrediction
from stewart_twin.washout.qp import CostWeights, QPBackend, QPResult, RodRows
from stewart_twin.washout.qp import make_backend as make_daqp_backend

F64 = NDArray[np.float64]


class QpsolversBackend:
    """Any solver through qpsolvers' one-shot ``solve_problem`` (comparison path, not 100 Hz).

    qpsolvers takes one-sided ``G x <= h``: the two-sided rows are stacked as ``[A; -A]``.
    """

    def __init__(self, solver: str, **options: object) -> None:
        import qpsolvers  # noqa: PLC0415

        if solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"qpsolvers solver {solver!r} not installed; available: "
                f"{', '.join(qpsolvers.available_solvers)}"
            )
        self._qps = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"
        self.options = options
        self._x = None

    def reset(self) -> None:
        self._x = None

    def solve(
        self,
        h: F64,
        f: F64,
        a: F64,
        bl: F64,
        bu: F64,
        lb: F64,
        ub: F64,
        a_changed: bool,
        a_static_rows: int = 0,
        soft: NDArray[np.bool_] | None = None,
        a_dyn_t: F64 | None = None,
    ) -> QPResult:
        t0 = time.perf_counter()
        prob = self._qps.Problem(h, f, np.vstack([a, -a]), np.concatenate([bu, -bl]), lb=lb, ub=ub)
        try:
            sol = self._qps.solve_problem(
                prob, solver=self.solver, initvals=self._x, **self.options
            )
            ok = bool(sol.found) and sol.x is not None and np.all(np.isfinite(sol.x))
        except Exception:  # noqa: BLE001 - any solver error is a failed solve, never a crash
            ok, sol = False, None
        dt = time.perf_counter() - t0
        if not ok:
            return QPResult(None, "failed", -1, dt)
        self._x = np.array(sol.x)
        extras = getattr(sol, "extras", {}) or {}
        it = extras.get("iterations", extras.get("iter", -1))
        it = int(it[0] if isinstance(it, list | tuple | np.ndarray) else it)
        return QPResult(self._x.copy(), "optimal", it, dt)


class OsqpBackend:
    """OSQP 1.x native, warm-started, on the dense condensed QP (comparison path).

    Notes from ``qp-solvers.md`` applied: ``raise_error=False`` and ``status_val`` checked;
    ``l`` and ``u`` always updated together; polishing off (it prints); ``check_dualgap`` off
    (it drove many solves to max_iter). At default tolerances OSQP violates rows by ~1e-3:
    the benchmark reports it.
    """

    def __init__(self, eps_abs: float = 1e-3, eps_rel: float = 1e-3, max_iter: int = 4000):
        import osqp  # noqa: PLC0415

        self._osqp = osqp
        self.name = f"osqp(eps={eps_abs:g})"
        self.settings = dict(
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            max_iter=max_iter,
            polishing=False,
            warm_starting=True,
            check_dualgap=False,
            verbose=False,
        )
        self._solver = None

    def reset(self) -> None:
        self._solver = None

    def solve(
        self,
        h: F64,
        f: F64,
        a: F64,
        bl: F64,
        bu: F64,
        lb: F64,
        ub: F64,
        a_changed: bool,
        a_static_rows: int = 0,
        soft: NDArray[np.bool_] | None = None,
        a_dyn_t: F64 | None = None,
    ) -> QPResult:
        t0 = time.perf_counter()
        n = h.shape[0]
        l_all = np.concatenate([lb, bl])
        u_all = np.concatenate([ub, bu])
        full = np.vstack([np.eye(n), a])
        if self._solver is None:
            rows, cols = np.meshgrid(np.arange(full.shape[0]), np.arange(n), indexing="ij")
            a_sp = sp.csc_matrix(
                (full.ravel() + 0.0, (rows.ravel(), cols.ravel())), shape=full.shape
            )
            # Keep every entry in the pattern (values may be 0) so Ax updates stay valid.
            self._order = np.lexsort((rows.ravel(), cols.ravel()))  # CSC order: by col, then row
            a_sp.data = full.ravel()[self._order]
            s = self._osqp.OSQP()
            s.setup(sp.triu(sp.csc_matrix(h), format="csc"), f, a_sp, l_all, u_all, **self.settings)
            self._solver = s
        else:
            kw = {"Ax": full.ravel()[self._order]} if a_changed else {}
            self._solver.update(q=f, l=l_all, u=u_all, **kw)
        res = self._solver.solve(raise_error=False)
        dt = time.perf_counter() - t0
        st = res.info.status_val
        ss = self._osqp.SolverStatus
        if st in (ss.OSQP_SOLVED, ss.OSQP_SOLVED_INACCURATE):
            return QPResult(np.array(res.x), "optimal", int(res.info.iter), dt)
        if st in (ss.OSQP_PRIMAL_INFEASIBLE, ss.OSQP_PRIMAL_INFEASIBLE_INACCURATE):
            return QPResult(None, "infeasible", int(res.info.iter), dt)
        return QPResult(None, "failed", int(res.info.iter), dt)


def make_backend(solver: str) -> QPBackend:
    """Backend by name: ``"daqp"``, ``"daqp-cold"``, ``"osqp"`` (native), or
    ``"qpsolvers:<name>"`` / any bare qpsolvers solver name (one-shot comparison path)."""
    if solver in ("daqp", "daqp-cold"):
        return make_daqp_backend(solver)
    if solver == "osqp":
        return OsqpBackend()
    name = solver.split(":", 1)[1] if solver.startswith("qpsolvers:") else solver
    return QpsolversBackend(name)


class SparseQP:
    """The MPC problem with states kept as variables (OSQP native, warm-started).

    One input per interval with equality links inside a move block (blocked inputs as shared
    columns make dense columns that are slow for every sparse solver). Rows: dynamics and block
    links (equalities), Table 4 pose / rate at the constraint points, the pose stopping
    envelope at the last fine point, linearised rod rows (refreshed by :meth:`solve`), input
    bounds. The cost is :func:`~stewart_twin.washout.qp.condensed_cost`'s (no jerk term), so
    the optimum and first input equal the condensed ones up to solver tolerance.
    """

    def __init__(
        self,
        pred: CondensedPrediction,
        w: CostWeights,
        box_points: NDArray[np.int64],
        limits: WorkspaceLimits,
        rods: RodRows | None,
        n_fine: int,
        eps: float = 1e-3,
        max_iter: int = 4000,
    ) -> None:
        import osqp  # noqa: PLC0415

        self._osqp = osqp
        self.prob = HorizonProblem(pred.steps, pred.grid, w)
        self._box = self.prob.box_rows(box_points, limits)
        self._inputs = self.prob.input_rows(limits)
        self._limits = limits
        self._kb = n_fine - 1
        self.rods = rods
        self._p = sp.triu(self.prob.hessian, format="csc")
        self._settings = dict(
            eps_abs=eps,
            eps_rel=eps,
            max_iter=max_iter,
            polishing=False,
            warm_starting=True,
            check_dualgap=False,
            verbose=False,
        )
        self._solver = None
        self._pattern: tuple[NDArray[np.int32], NDArray[np.int32]] | None = None
        self.name = f"osqp-sparse(eps={eps:g})"
        self.x: F64 | None = None
        self.violation = 0.0

    def _rows(self, x0: F64, pbar: F64 | None) -> tuple[sp.csc_matrix, F64, F64]:
        prob = self.prob
        a_eq, b_eq = prob.dynamics(x0)
        rows = [self._box, prob.stopping_rows(self._kb, x0[VEL], self._limits)]
        if self.rods is not None:
            r = self.rods
            pb = np.zeros((r.points.size, 6)) if pbar is None else pbar
            rows.append(prob.rod_rows(r.points, pb, r.geometry, r.lo, r.hi))
        rows.append(self._inputs)
        ineq = stack_rows(rows)
        a = sp.vstack([a_eq, ineq.g], format="csc")
        a.sort_indices()
        return a, np.concatenate([b_eq, ineq.lo]), np.concatenate([b_eq, ineq.hi])

    def solve(self, x0: F64, r: F64, pbar: F64 | None) -> QPResult:
        """Solve from state ``x0`` for reference ``r`` (N, 6); rods linearised about ``pbar``."""
        t0 = time.perf_counter()
        a, lo, hi = self._rows(x0, pbar)
        q, _ = self.prob.gradient(r)
        same = self._pattern is not None and (
            np.array_equal(self._pattern[0], a.indptr)
            and np.array_equal(self._pattern[1], a.indices)
        )
        if self._solver is None or not same:
            s = self._osqp.OSQP()
            s.setup(self._p, q, a, lo, hi, **self._settings)
            self._solver = s
            self._pattern = (a.indptr.copy(), a.indices.copy())
        else:
            self._solver.update(q=q, l=lo, u=hi, Ax=a.data)
        res = self._solver.solve(raise_error=False)
        dt = time.perf_counter() - t0
        ss = self._osqp.SolverStatus
        if res.info.status_val in (ss.OSQP_SOLVED, ss.OSQP_SOLVED_INACCURATE):
            self.x = np.array(res.x)
            v = a @ self.x
            self.violation = float(max(np.max(lo - v), np.max(v - hi), 0.0))
            return QPResult(self.prob.inputs(self.x)[0].copy(), "optimal", int(res.info.iter), dt)
        return QPResult(None, "failed", int(res.info.iter), dt)

    def predicted_poses(self, points: NDArray[np.int64]) -> F64 | None:
        """Poses (K, 6) of the last solution at grid points ``points``."""
        if self.x is None:
            return None
        return self.prob.states(self.x)[np.asarray(points)][:, POS].copy()
