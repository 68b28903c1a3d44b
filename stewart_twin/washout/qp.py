"""QP building blocks of the MPC washout: condensed cost, constraint rows, the DAQP backend.

Everything here is a plain function or small class so the real-time controller
(:mod:`stewart_twin.washout.mpc`) and an offline optimal bound (one large QP over a whole
scenario) can share the same cost and the same constraints.

QP convention (all backends)::

    minimise    0.5 U' H U + f' U
    subject to  lb <= U <= ub            (simple bounds: the platform accelerations)
                bl <= A U <= bu          (general rows: pose / rate box, linearised rod lengths)

Cost (seed paper eq 23 plus the washout terms), summed over grid points ``k = 1..N`` with the
interval length ``dt_k`` as quadrature weight so the cost approximates a time integral and does
not depend on how the horizon is gridded::

    J = sum_k dt_k [ (y_k - r_k)' Q (y_k - r_k) + p_k' W_p p_k + v_k' W_v v_k ]
        + sum_k dt_k u_k' R u_k  +  p_N' T_p p_N + v_N' T_v v_N

with ``y`` the perceived simulator motion, ``r`` the perceived aircraft motion, ``p``, ``v``
the platform pose and pose rate (washout: return to neutral, keep stroke in reserve).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit
from numpy.typing import NDArray

from stewart_twin.core.limits import WorkspaceLimits
from stewart_twin.core.numeric import clip_value
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    lengths_and_jacobian,
)
from stewart_twin.washout.platform_model import POS, VEL, CondensedPrediction

F64 = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Cost
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CostWeights:
    """Diagonal weights of the cost (already in final units; see module docstring).

    Attributes
    ----------
    q : ndarray (6,)
        Perceived-error weight per channel ((m/s^2)^-2 s^-1, (rad/s)^-2 s^-1).
    r : ndarray (6,)
        Input (acceleration) weight.
    w_pos, w_vel : ndarray (6,)
        Washout weights on pose and pose rate along the horizon.
    t_pos, t_vel : ndarray (6,)
        Terminal weights on pose and pose rate at the last grid point.
    """

    q: F64
    r: F64
    w_pos: F64
    w_vel: F64
    t_pos: F64
    t_vel: F64


@dataclass(frozen=True)
class CondensedCost:
    """``H`` and the affine gradient ``f = fx @ x0 + fr @ r.ravel()`` of the condensed cost."""

    h: F64
    fx: F64
    fr: F64


def condensed_cost(pred: CondensedPrediction, w: CostWeights) -> CondensedCost:
    """Hessian and gradient maps of the cost over a condensed prediction.

    Parameters
    ----------
    pred : CondensedPrediction
    w : CostWeights

    Returns
    -------
    CondensedCost
        ``h`` (n_u, n_u); ``fx`` (n_u, n_x); ``fr`` (n_u, 6 N) acting on the reference
        ``r`` (N, 6) flattened row-major.
    """
    grid = pred.grid
    n_pts, n_x, n_u = pred.gam.shape
    h = np.zeros((n_u, n_u))
    fx = np.zeros((n_u, n_x))
    fr = np.zeros((n_u, 6 * n_pts))
    c = pred.c
    for k in range(n_pts):
        dt = grid.intervals_s[k]
        g_y = c @ pred.gam[k]  # (6, n_u)
        p_y = c @ pred.phi[k]
        wq = dt * w.q
        h += g_y.T @ (wq[:, None] * g_y)
        fx += g_y.T @ (wq[:, None] * p_y)
        fr[:, 6 * k : 6 * k + 6] = -(g_y.T * wq)
        wp = dt * w.w_pos + (w.t_pos if k == n_pts - 1 else 0.0)
        wv = dt * w.w_vel + (w.t_vel if k == n_pts - 1 else 0.0)
        for sl, ww in ((POS, wp), (VEL, wv)):
            g = pred.gam[k][sl]
            h += g.T @ (ww[:, None] * g)
            fx += g.T @ (ww[:, None] * pred.phi[k][sl])
    # Input effort: each move weighted by the total time it is held.
    hold = np.bincount(grid.move_of_interval, weights=grid.intervals_s, minlength=grid.n_moves)
    h += np.diag(np.kron(hold, w.r))
    return CondensedCost(0.5 * (h + h.T), fx, fr)


def jerk_cost(pred: CondensedPrediction, w_jerk: F64, dt_s: float) -> tuple[F64, F64]:
    """Quadratic penalty on input changes (a jerk integral), and its previous-input coupling.

    ``J_jerk = sum_j w (u_j - u_{j-1})^2 / tau_j`` over the moves, ``u_{-1}`` the input applied
    in the previous period, ``tau_j`` the time between the starts of moves ``j - 1`` and ``j``
    (``tau_0 = dt_s``): the rectangle rule of ``integral w jerk^2 dt``.

    Returns
    -------
    h_add : ndarray (n_u, n_u)
        Added to the cost Hessian ``h`` (same convention as :func:`condensed_cost`).
    g0 : ndarray (6,)
        The gradient term is ``f_add = -g0 * u_prev`` on the first move.
    """
    grid = pred.grid
    hold = np.bincount(grid.move_of_interval, weights=grid.intervals_s, minlength=grid.n_moves)
    tau = np.concatenate([[dt_s], hold[:-1]])
    n = grid.n_moves
    d = np.eye(n) - np.eye(n, k=-1)  # (u_j - u_{j-1}), row 0: u_0 (minus u_prev)
    wt = 1.0 / tau
    h_add = np.kron(d.T @ (wt[:, None] * d), np.diag(np.asarray(w_jerk, dtype=float)))
    return h_add, np.asarray(w_jerk, dtype=float) * wt[0]


# --------------------------------------------------------------------------------------------
# Constraints
# --------------------------------------------------------------------------------------------
def input_bounds(n_moves: int, limits: WorkspaceLimits) -> tuple[F64, F64]:
    """Simple bounds on the stacked moves: Table 4 accelerations."""
    ub = np.tile(limits.acc_max, n_moves)
    return -ub, ub.copy()


@dataclass(frozen=True)
class BoxRows:
    """Pose and pose-rate box rows at chosen grid points: ``lo - ax x0 <= a U <= hi - ax x0``."""

    points: NDArray[np.int64]
    a: F64
    ax: F64
    lo: F64
    hi: F64

    def bounds(self, x0: F64) -> tuple[F64, F64]:
        """Bounds on ``a U`` for present state ``x0``."""
        off = self.ax @ x0
        return self.lo - off, self.hi - off


def box_rows(
    pred: CondensedPrediction,
    points: NDArray[np.int64],
    limits: WorkspaceLimits,
    margin: float = 0.0,
) -> BoxRows:
    """Table 4 pose and rate limits at grid points ``points`` (0-based: point k ends interval k).

    Rows per point: pose (6) then rate (6). ``margin`` (m, rad, m/s, rad/s) shrinks every
    bound, so that a plan resting on a face stays inside it after the solver's tolerance.
    """
    pts = np.asarray(points, dtype=np.int64)
    a = np.concatenate([np.vstack([pred.gam[k][POS], pred.gam[k][VEL]]) for k in pts])
    ax = np.concatenate([np.vstack([pred.phi[k][POS], pred.phi[k][VEL]]) for k in pts])
    lo1, hi1 = limits.pose_rate_bounds(margin)
    return BoxRows(pts, a, ax, np.tile(lo1, pts.size), np.tile(hi1, pts.size))


class RodRows:
    """Linearised rod-length rows (eqs 14-15) at chosen grid points, refreshed every solve.

    About a linearisation pose ``pbar_k`` (the predicted trajectory of the previous plan),
    ``l(p_k) ~ l(pbar_k) + J(pbar_k) (p_k - pbar_k)`` with ``J = d l / d pose`` (the eq-14
    inverse Jacobian mapped to pose rates,
    :func:`stewart_twin.platform.kinematics.pose_rate_jacobian`),
    and ``p_k = P_k U + Phi_k x0``. Rows: ``rod_min + margin <= l(p_k) <= rod_max - margin``.

    Parameters
    ----------
    pred : CondensedPrediction
    points : array of int
        Grid points carrying rod rows (0-based).
    geometry : StewartGeometry
    margin_m : float
        Shrinks the stroke on both ends (m): covers the linearisation error and inter-sample
        motion.
    """

    def __init__(
        self,
        pred: CondensedPrediction,
        points: NDArray[np.int64],
        geometry: StewartGeometry = GEOMETRY,
        margin_m: float = 0.0,
    ) -> None:
        self.points = np.asarray(points, dtype=np.int64)
        self.geometry = geometry
        self.margin_m = float(margin_m)
        self.p = np.ascontiguousarray(pred.gam[self.points][:, POS, :])  # (K, 6, n_u)
        self.px = np.ascontiguousarray(pred.phi[self.points][:, POS, :])  # (K, 6, n_x)
        self.v = np.ascontiguousarray(pred.gam[self.points][:, VEL, :])  # (K, 6, n_u)
        self.vx = np.ascontiguousarray(pred.phi[self.points][:, VEL, :])  # (K, 6, n_x)
        self.lo = geometry.rod_min_m + self.margin_m
        self.hi = geometry.rod_max_m - self.margin_m
        self.n_rows = 6 * self.points.size
        # the same maps as (6K, n) matrices: one matrix-vector product (BLAS) per point set
        self._p2, self._px2, self._v2, self._vx2 = (
            m.reshape(self.n_rows, -1) for m in (self.p, self.px, self.v, self.vx)
        )

    @property
    def kernel_maps(self) -> tuple[F64, F64, F64, F64]:
        """The rod points' poses and rates as (6K, n_u) / (6K, n_x) maps of the moves and the
        state, for :func:`affine_points`: ``P``, ``Px``, ``V``, ``Vx``."""
        return self._p2, self._px2, self._v2, self._vx2

    def linearisation_poses(
        self, x0: F64, moves: F64, lo: F64 | None = None, hi: F64 | None = None
    ) -> F64:
        """Predicted poses (K, 6) at the rod points for moves ``moves`` from state ``x0``,
        clipped to ``[lo, hi]`` (6,) if given."""
        return _affine_points(self._p2, self._px2, moves, x0, lo, hi)

    def rows(self, x0: F64, pbar: F64, out: F64 | None = None) -> tuple[F64, F64, F64]:
        """Rows ``A`` (6K, n_u) and bounds ``lo``, ``hi`` (6K,) linearised about ``pbar`` (K, 6):
        :meth:`envelope_rows` without the stopping envelope."""
        return self.envelope_rows(x0, pbar, None, out=out)[:3]

    def linearisation_rates(
        self, x0: F64, moves: F64, lo: F64 | None = None, hi: F64 | None = None
    ) -> F64:
        """Predicted pose rates (K, 6) at the rod points for moves ``moves`` from ``x0``,
        clipped to ``[lo, hi]`` (6,) if given."""
        return _affine_points(self._v2, self._vx2, moves, x0, lo, hi)

    def envelope_rows(
        self,
        x0: F64,
        pbar: F64,
        brake_s: F64 | None,
        out: F64 | None = None,
        jac: F64 | None = None,
        lbar: F64 | None = None,
    ) -> tuple[F64, F64, F64, F64, F64]:
        """Rod rows with a stopping envelope, and the leg-rate rows, linearised about ``pbar``.

        With ``ldot_k = J(pbar_k) v_k`` the leg rates at point ``k``, the rows bound
        ``l_k + c_k ldot_k`` (``c_k = brake_s[k]`` seconds of travel at the present rate: the
        room a leg needs to stop before its end stop, as the safety layer plans it) to
        ``[lo, hi]``; one row serves both ends (moving away from an end stop only loosens it).

        ``jac`` and ``lbar`` may pass ``lengths_and_jacobian(pbar)`` if the caller has it.

        Returns
        -------
        a_rod (6K, n_u), lo_rod (6K,), hi_rod (6K,), a_vel (6K, n_u), off_vel (6K,)
            Rod rows and bounds, and the leg-rate rows ``ldot = a_vel U + off_vel``.
        """
        if jac is None or lbar is None:
            lbar, jac = lengths_and_jacobian(pbar, self.geometry)  # (K, 6), (K, 6, 6)
        a = np.empty((self.n_rows, self.p.shape[2])) if out is None else out
        if not a.flags.c_contiguous:
            raise ValueError("envelope_rows: out must be C-contiguous")
        c = np.zeros(len(pbar)) if brake_s is None else np.asarray(brake_s, dtype=float)
        x = np.asarray(x0, dtype=float)
        lo, hi, a_vel, off_vel = rod_envelope(jac, lbar, pbar, c, self.kernel_args, x, a)
        return a, lo, hi, a_vel, off_vel

    @property
    def kernel_args(self) -> tuple[F64, F64, F64, F64, float, float]:
        """The rod rows as :func:`rod_envelope` takes them: ``P``, ``V``, ``Px``, ``Vx`` (K, 6,
        n) and the stroke's ``lo``, ``hi`` after the margin (m)."""
        return self.p, self.v, self.px, self.vx, self.lo, self.hi


@njit(cache=True)
def rod_envelope(
    jac: F64, lbar: F64, pbar: F64, brake_s: F64, rods: tuple, x0: F64, a: F64
) -> tuple[F64, F64, F64, F64]:
    """:meth:`RodRows.envelope_rows`, compiled: the rows into ``a`` (6K, n); returns the bounds
    ``lo - off``, ``hi - off`` (6K,) (m) and the leg-rate rows and offsets ``a_vel`` (6K, n),
    ``off_vel`` (6K,). ``rods``: :attr:`RodRows.kernel_args`."""
    p, v, px, vx, lo, hi = rods
    a_vel = np.empty((a.shape[0], p.shape[2]))
    envelope_fill(jac, brake_s, p, v, a, a_vel)
    off, off_vel = envelope_offsets(jac, lbar, pbar, px, vx, x0, brake_s)
    return lo - off, hi - off, a_vel, off_vel


@njit(cache=True)
def envelope_offsets(
    jac: F64, lbar: F64, pbar: F64, px: F64, vx: F64, x0: F64, c: F64
) -> tuple[F64, F64]:
    """The envelope rows' constant parts (6K,): ``off_vel = J_k (Vx_k x0)`` (the leg rates of
    the free response) and ``off = lbar_k + J_k (Px_k x0 - pbar_k) + c_k off_vel``."""
    k_n, n_x = px.shape[0], px.shape[2]
    off = np.empty(6 * k_n)
    off_vel = np.empty(6 * k_n)
    free = np.empty(6)
    rate = np.empty(6)
    for k in range(k_n):
        for j in range(6):
            fp = 0.0
            fv = 0.0
            for m in range(n_x):
                fp += px[k, j, m] * x0[m]
                fv += vx[k, j, m] * x0[m]
            free[j] = fp - pbar[k, j]
            rate[j] = fv
        for i in range(6):
            ov = 0.0
            o = 0.0
            for j in range(6):
                ov += jac[k, i, j] * rate[j]
                o += jac[k, i, j] * free[j]
            off_vel[6 * k + i] = ov
            off[6 * k + i] = lbar[k, i] + o + c[k] * ov
    return off, off_vel


@njit(cache=True)
def envelope_fill(jac: F64, c: F64, p_cols: F64, v_cols: F64, a: F64, a_vel: F64) -> None:
    """``a_vel = J_k V_k`` and ``a = J_k P_k + c_k a_vel``, row ``6 k + i`` per leg i."""
    n = p_cols.shape[2]
    for k in range(p_cols.shape[0]):
        for i in range(6):
            r = 6 * k + i
            for col in range(n):
                sp = 0.0
                sv = 0.0
                for j in range(6):
                    sp += jac[k, i, j] * p_cols[k, j, col]
                    sv += jac[k, i, j] * v_cols[k, j, col]
                a_vel[r, col] = sv
                a[r, col] = sp + c[k] * sv


def _affine_points(g2: F64, gx2: F64, moves: F64, x0: F64, lo: F64 | None, hi: F64 | None) -> F64:
    """``G moves + Gx x0`` (K, 6) for (6K, n) / (6K, n_x) maps, clipped to ``[lo, hi]``."""
    no_limit = np.full(6, np.inf)
    lo = -no_limit if lo is None else np.asarray(lo, dtype=float)
    hi = no_limit if hi is None else np.asarray(hi, dtype=float)
    moves, x0 = np.asarray(moves, dtype=float), np.asarray(x0, dtype=float)
    return affine_points(g2, moves, gx2, x0, lo, hi)


@njit(cache=True)
def affine_points(g2: F64, moves: F64, gx2: F64, x0: F64, lo: F64, hi: F64) -> F64:
    """``G moves + Gx x0`` (K, 6) for (6K, n) / (6K, n_x) maps, clipped to ``[lo, hi]`` (6,):
    the predicted poses or rates at the rod points, compiled (BLAS products, as numpy's)."""
    out = np.dot(g2, moves)
    out += np.dot(gx2, x0)
    pts = out.reshape(-1, 6)
    for k in range(pts.shape[0]):
        for j in range(6):
            pts[k, j] = clip_value(pts[k, j], lo[j], hi[j])
    return pts


def constraint_points(n_points: int, stride: int, n_first: int = 1) -> NDArray[np.int64]:
    """Grid points carrying constraints: the first ``n_first``, every ``stride``-th, the last."""
    pts = set(range(0, n_points, stride)) | set(range(n_first)) | {n_points - 1}
    return np.array(sorted(pts), dtype=np.int64)


def row_violation(a: F64, x: F64, lo: F64, hi: F64) -> float:
    """Largest violation of ``lo <= a x <= hi`` (0 when satisfied)."""
    return _row_violation(np.ascontiguousarray(a, dtype=float), np.asarray(x, dtype=float), lo, hi)


@njit(cache=True)
def bound_violation(x: F64, lo: F64, hi: F64) -> float:
    """Largest violation of ``lo <= x <= hi`` (0 when satisfied)."""
    worst = 0.0
    for i in range(x.shape[0]):
        worst = max(worst, lo[i] - x[i], x[i] - hi[i])
    return worst


@njit(cache=True, fastmath={"reassoc"})
def _row_violation(a: F64, x: F64, lo: F64, hi: F64) -> float:
    # reassociated row sums: vectorised; a violation is a diagnostic, not a bit-exact value
    worst = 0.0
    for r in range(a.shape[0]):
        s = 0.0
        for c in range(a.shape[1]):
            s += a[r, c] * x[c]
        worst = max(worst, lo[r] - s, s - hi[r])
    return worst


# --------------------------------------------------------------------------------------------
# Solver backends (injectable)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QPResult:
    """Outcome of one QP solve.

    Attributes
    ----------
    x : ndarray or None
        Solution (None unless ``status == "optimal"``).
    status : str
        ``"optimal"``, ``"infeasible"`` or ``"failed"`` (anything else, e.g. iteration limit).
    iterations : int
        Solver iterations (-1 if the solver does not report them).
    solve_time_s : float
        Wall time of the backend call (s).
    """

    x: F64 | None
    status: str
    iterations: int
    solve_time_s: float


class QPBackend(Protocol):
    """A warm-startable dense-QP solver. ``h`` is constant between :meth:`reset` calls."""

    name: str

    def reset(self) -> None:
        """Forget the problem (next solve sets up from scratch)."""
        ...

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
        """Solve the QP of the module docstring.

        ``a_changed`` says whether ``a`` differs from the previous call; rows before
        ``a_static_rows`` never change after the first call (a backend may cache them).
        ``soft`` (len = rows of ``a``, fixed after the first call) marks rows the solver may
        violate at a high quadratic price if the hard ones leave no feasible point; a backend
        without soft constraints treats them as hard. ``a_dyn_t``: rows ``a[a_static_rows:]``
        already multiplied by the backend's ``row_transform(h)`` (only if it has one).
        """
        ...


def _small_gemm(a: F64, b: F64, out: F64, chunk: int = 6) -> None:
    """``out[:] = a @ b`` as a batch of ``chunk``-row products.

    One large ``a @ b`` goes to multithreaded OpenBLAS, whose threads can stall for
    milliseconds waiting for a busy core; batched small products stay single-threaded
    (timings in docs/design-notes.md).
    """
    m = a.shape[0]
    k = m - m % chunk
    if k:
        np.matmul(
            a[:k].reshape(-1, chunk, a.shape[1]), b, out=out[:k].reshape(-1, chunk, b.shape[1])
        )
    if k < m:
        np.matmul(a[k:], b, out=out[k:])


class DaqpBackend:
    """DAQP through its native workspace (``daqp.Model``): set up once, then ``update`` + solve.

    ``update`` keeps the previous active set, so every solve is warm-started (unless
    ``warm=False``, which resets the working set every call: cold start, for comparison).
    ``daqp.solve`` would redo the setup every call (~0.5 ms); this avoids it.

    With ``ldp=True`` (default) the backend does the change of variables ``z = R U``
    (``H = R' R``, Cholesky once) itself and hands DAQP an identity Hessian: DAQP then skips its
    ``M = A R^-1`` product on every ``update(A=...)``, and only the rows that changed
    (``a_static_rows`` onwards) are re-multiplied here.
    The simple bounds on ``U`` become general rows ``lb <= R^-1 z <= ub``.

    ``primal_tol`` defaults to 1e-9: DAQP's own 1e-6 lets rows be violated enough to move the
    applied input noticeably in the flat directions of this Hessian.

    Rows flagged ``soft`` use DAQP's soft constraints (sense 8, quadratic slack price
    ``1 / rho_soft``). The MPC does not use them (their solutions can violate *hard* rows on
    this problem); its soft re-plan is :mod:`~stewart_twin.washout.soft_qp`.
    """

    _EXIT_INFEASIBLE = (-1, -6)

    def __init__(
        self,
        iter_limit: int = 2000,
        primal_tol: float = 1e-9,
        warm: bool = True,
        ldp: bool = True,
        rho_soft: float = 1e-6,
    ) -> None:
        import daqp  # noqa: PLC0415

        self._daqp = daqp
        self.name = ("daqp" if warm else "daqp-cold") + ("" if ldp else "-noldp")
        self.iter_limit = int(iter_limit)
        self.primal_tol = float(primal_tol)
        self.warm = warm
        self.ldp = ldp
        self.rho_soft = float(rho_soft)
        self._rinv_fixed: F64 | None = None
        self._model = None
        self._az: F64 | None = None
        self._row_view: F64 | None = None

    def reset(self) -> None:
        self._model = None

    def row_transform(self, h: F64) -> F64 | None:
        """``R^-1`` of ``h = R' R`` (LDP mode; None otherwise), fixed for this backend's life.

        A caller that knows the structure of its changing rows can pre-multiply their constant
        factors once and pass the transformed rows as ``a_dyn_t`` to :meth:`solve`, saving the
        per-step ``rows @ R^-1``. The MPC uses it for its yaw-frame rows (its Table 4 box rows
        are then three fixed transformed matrices combined with ``cos psi`` and ``sin psi``).
        """
        if not self.ldp:
            return None
        if self._rinv_fixed is None:
            r = np.linalg.cholesky(h).T
            self._rinv_fixed = np.ascontiguousarray(np.linalg.solve(r, np.eye(h.shape[0])))
        return self._rinv_fixed

    def row_buffer(self, m_rows: int) -> F64 | None:
        """Rows (m_rows, n) inside the constraint matrix that DAQP is handed (LDP mode, after
        :meth:`row_transform`), for a caller that writes its transformed rows there; passed
        back as ``a_dyn_t`` (with ``a_static_rows=0``) they are not copied. ``None`` if not
        in LDP mode."""
        if self._rinv_fixed is None:
            return None
        n = self._rinv_fixed.shape[0]
        self._az = np.zeros((n + m_rows, n))
        self._az[:n] = self._rinv_fixed
        self._row_view = self._az[n:]
        return self._row_view

    def _setup(
        self,
        h: F64,
        f: F64,
        a: F64,
        blower: F64,
        bupper: F64,
        soft: NDArray[np.bool_] | None,
        a_t: F64 | None = None,
    ) -> None:
        m = self._daqp.Model()
        m.settings = {
            "iter_limit": self.iter_limit,
            "primal_tol": self.primal_tol,
            "rho_soft": self.rho_soft,
        }
        n = h.shape[0]
        sense = np.zeros(bupper.size, dtype=np.int32)
        if soft is not None:
            sense[bupper.size - a.shape[0] :][np.asarray(soft, dtype=bool)] = 8  # DAQP: soft
        if self.ldp:
            if self._rinv_fixed is not None:
                self._rinv = self._rinv_fixed
            else:
                r = np.linalg.cholesky(h).T  # upper, h = r' r
                self._rinv = np.ascontiguousarray(np.linalg.solve(r, np.eye(n)))
            a_t = a @ self._rinv if a_t is None or self._rinv_fixed is None else a_t
            if a_t is not self._row_view:
                self._az = np.ascontiguousarray(np.vstack([self._rinv, a_t]))
                self._row_view = None
            m.setup(np.eye(n), self._rinv.T @ f, self._az, bupper, blower, sense)
        else:
            m.setup(np.ascontiguousarray(h), f, np.ascontiguousarray(a), bupper, blower, sense)
        self._sense0 = sense
        self._model = m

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
        bupper = np.concatenate([ub, bu])
        blower = np.concatenate([lb, bl])
        n = h.shape[0]
        if self._model is None:
            self._setup(h, f, a, blower, bupper, soft, a_dyn_t if a_static_rows == 0 else None)
        else:
            kw: dict[str, object] = {}
            if a_changed:
                if self.ldp and a_dyn_t is not None:
                    if a_dyn_t is not self._row_view:  # else written in place
                        self._az[n + a_static_rows :] = a_dyn_t
                    kw["A"] = self._az  # DAQP keeps its own copy: it must be told
                elif self.ldp:
                    _small_gemm(a[a_static_rows:], self._rinv, self._az[n + a_static_rows :])
                    kw["A"] = self._az
                else:
                    kw["A"] = a
            if not self.warm:
                kw["sense"] = self._sense0
            fz = self._rinv.T @ f if self.ldp else f
            self._model.update(f=fz, bupper=bupper, blower=blower, **kw)
        x, _fval, flag, info = self._model.solve()
        if flag > 0:
            status = "optimal"
        elif flag in self._EXIT_INFEASIBLE:
            status = "infeasible"
        else:
            status = "failed"
        if status != "optimal":
            # A failed solve can leave the working set inconsistent: set up afresh next time.
            self._model = None
            xs = None
        else:
            xs = self._rinv @ x if self.ldp else np.array(x)
        dt = time.perf_counter() - t0
        return QPResult(xs, status, int(info["iterations"]), dt)


def make_backend(solver: str) -> QPBackend:
    """Backend by name: ``"daqp"`` (native, warm) or ``"daqp-cold"``.

    The solver-comparison backends (OSQP, qpsolvers) live in the benchmark tooling
    (``tools/qp_compare.py``); pass one as ``MPCWashout(backend=...)``.
    """
    if solver == "daqp":
        return DaqpBackend()
    if solver == "daqp-cold":
        return DaqpBackend(warm=False)
    raise ValueError(
        f"unknown QP backend {solver!r}: 'daqp' or 'daqp-cold' (comparison backends: "
        "tools/qp_compare.py, passed as MPCWashout(backend=...))"
    )
