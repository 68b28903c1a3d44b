"""The optimal bound (``--washout optimal``): one QP over the whole scenario, future known.

What it is
----------
The MPC washout's problem (:mod:`stewart_twin.washout.mpc`) solved once over the *entire*
scenario with the recorded future of the reference, offline: the lowest value of the MPC's own
cost this platform can reach for that scenario, under the MPC's own constraints. A causal
washout can only do as well or worse on that cost (tested in ``tests/test_optimal.py``).

Same model, same cost, same constraints as the MPC (imported, not copied):

* model: :func:`~stewart_twin.washout.platform_model.platform_vestibular_model` (the platform's
  double integrators in series with the vestibular model, tilt through ``B_bar``), ZOH on a
  uniform grid of ``input_dt_s`` (default 0.05 s, the MPC's prediction step);
* cost: the quadrature form documented in :mod:`stewart_twin.washout.qp`,
  ``J = sum_k h [(y_k - r_k)' Q (y_k - r_k) + p_k' W_p p_k + v_k' W_v v_k + u_k' R u_k]``
  (+ terminal weights) with the weights of :meth:`MPCParams.cost_weights`, plus the MPC's
  jerk penalty ``sum w_jerk (u_k - u_{k-1})^2 / h`` (:meth:`MPCParams.jerk_weights`), and as
  reference
  ``r`` the perceived aircraft motion of :func:`~stewart_twin.washout.mpc.perceived_reference`
  (computed at the washout rate, then sampled on the grid);
* constraints at every grid point: Table 4 pose and rate boxes, Table 4 accelerations on the
  inputs, and the six rod lengths within ``[rod_min + margin, rod_max - margin]`` (eq 15,
  ``MPCParams.rod_margin_m``) linearised with the pose-rate Jacobian (eq 14) about the previous
  iterate. The first solve linearises about neutral; ``n_solves - 1`` re-linearisations about
  the last solution follow; the exact-IK rod lengths of the final trajectory are then checked
  at the washout rate (:attr:`OptimalResult.rod_violation_m`); with the rods, the MPC's leg
  speed ``|J v| <= leg_vel_max_mps`` and leg acceleration ``|J u| <= leg_acc_max_mps2`` rows
  (the MPC applies them over its first 0.5 s, here at every point).

From the second solve on, the MPC's stopping envelope ``l + ldot |ldot_bar| / (2 a)`` within
the rod band is added too (``a = rod_brake_acc_mps2``, ``ldot_bar`` of the previous iterate):
the safety layer assumes every leg can still brake at that rate before the margin. (What cured
the one replay the safety layer braked, bank_nose_high with 46-47 brake steps and score 0.87,
was the fifth relinearisation, see :class:`OptimalSettings`; the envelope alone did not.)

Not carried over: the MPC's yaw-frame inputs (surge and sway felt in the platform's yaw frame;
here in the fixed frame, the same to first order in yaw, and Table 4 allows 26 deg,
cos 26 deg = 0.90).

Solver
------
A sparse primal-dual interior-point method (Mehrotra predictor-corrector) written here, with
the KKT system factorised by SuperLU (:func:`scipy.sparse.linalg.splu`). Measured on a 60 s
synthetic scenario at 0.05 s (1200 steps, 36 000 variables, 29 000 equalities, 58 000
inequalities): 20 iterations, about 11 s, residuals 1e-11. OSQP 1.1 on the same problem at
``eps 1e-6`` stopped at 20 000 iterations "solved inaccurate" after 50 s (at ``eps 1e-8``:
200 000 iterations, 220 s, still inaccurate, states off by 1.7e-3): the cost is very flat in
some input directions (see ``/work/shared/notes/qp-solvers.md``), which an interior-point
method does not mind.

Replay
------
:class:`OptimalWashout` solves at construction (it is given the whole cue record) and its
``step`` replays the optimal trajectory at the washout rate: with the acceleration held over
each grid interval the pose between grid points is the exact quadratic of the model, so the
replayed pose, rate and acceleration are the model's own trajectory, not an interpolation.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from stewart_twin.core.errors import ConvergenceError
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import TABLE4, WorkspaceLimits
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import DEFAULT_MODEL, VestibularModel
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    leg_lengths,
    pose_rate_jacobian,
)
from stewart_twin.washout.base import PoseCommand
from stewart_twin.washout.mpc import MPCParams, perceived_reference
from stewart_twin.washout.platform_model import (
    N_STATES,
    POS,
    VEL,
    linear_platform_cues,
    platform_vestibular_model,
)
from stewart_twin.washout.qp import CostWeights

F64 = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# A sparse interior-point QP solver
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class IPMResult:
    """Result of :func:`solve_qp_ipm`.

    Attributes
    ----------
    x : ndarray
        Primal solution.
    iterations : int
    residual : float
        Largest absolute KKT residual (dual, equality, inequality).
    mu : float
        Final complementarity ``s' lambda / m``.
    converged : bool
    """

    x: F64
    iterations: int
    residual: float
    mu: float
    converged: bool


def _newton_step(
    lu: spla.SuperLU,
    rd: F64,
    rp: F64,
    rg: F64,
    s: F64,
    lam: F64,
    g: sp.spmatrix,
    gt: sp.spmatrix,
    n: int,
    rc: F64,
) -> tuple[F64, F64, F64, F64]:
    """One Newton direction of the IPM for complementarity target ``rc`` (reduced KKT)."""
    r1 = -rd + gt @ ((rc - lam * rg) / s)
    sol = lu.solve(np.concatenate([r1, -rp]))
    dx, dy = sol[:n], sol[n:]
    ds = -rg - g @ dx
    dl = (-rc - lam * ds) / s
    return dx, dy, ds, dl


def solve_qp_ipm(
    p: sp.spmatrix,
    c: F64,
    a: sp.spmatrix,
    b: F64,
    g: sp.spmatrix,
    h: F64,
    tol: float = 1e-9,
    max_iter: int = 100,
) -> IPMResult:
    """Minimise ``0.5 x' P x + c' x`` s.t. ``A x = b``, ``G x <= h`` (Mehrotra IPM, sparse).

    Parameters
    ----------
    p : sparse (n, n)
        Positive semidefinite Hessian (strictly convex on the null space of ``A``).
    c : ndarray (n,)
    a : sparse (m_e, n)
        Equality rows (full row rank).
    b : ndarray (m_e,)
    g : sparse (m_i, n)
        Inequality rows.
    h : ndarray (m_i,)
    tol : float
        Stop when the residuals are below ``tol * max(1, |c|_inf, |h|_inf)`` and the mean
        complementarity below ``tol``.
    max_iter : int

    Returns
    -------
    IPMResult
    """
    n, me, mi = p.shape[0], a.shape[0], g.shape[0]
    x = np.zeros(n)
    y = np.zeros(me)
    s = np.maximum(h - g @ x, 1.0)
    lam = np.ones(mi)
    gt = g.T.tocsc()
    at = a.T.tocsc()
    p = p.tocsc()
    reg = 1e-10
    eye_n = sp.eye(n, format="csc")
    neg_eye_m = -reg * sp.eye(me, format="csc")
    scale = max(1.0, float(np.abs(c).max(initial=0.0)), float(np.abs(h).max(initial=0.0)))
    res = math.inf
    mu = math.inf
    it = 0
    for it in range(max_iter + 1):  # noqa: B007 - ``it`` is reported
        rd = p @ x + c + at @ y + gt @ lam
        rp = a @ x - b
        rg = g @ x + s - h
        mu = float(s @ lam) / mi
        res = max(float(np.abs(rd).max()), float(np.abs(rp).max()), float(np.abs(rg).max()))
        if res < tol * scale and mu < tol:
            return IPMResult(x, it, res, mu, True)
        if it == max_iter or not (math.isfinite(res) and math.isfinite(mu)):
            break
        w = lam / s
        hess = p + gt @ sp.diags(w) @ g + reg * eye_n
        kkt = sp.bmat([[hess, at], [a, neg_eye_m]], format="csc")
        lu = spla.splu(kkt, permc_spec="COLAMD")

        def max_step(v: F64, dv: F64) -> float:
            neg = dv < 0.0
            return min(1.0, float(np.min(-v[neg] / dv[neg]))) if np.any(neg) else 1.0

        def newton(rc: F64) -> tuple[F64, F64, F64, F64]:
            return _newton_step(lu, rd, rp, rg, s, lam, g, gt, n, rc)  # noqa: B023

        dx, dy, ds, dl = newton(s * lam)  # affine (predictor) direction
        a_aff = min(max_step(s, ds), max_step(lam, dl))
        mu_aff = float((s + a_aff * ds) @ (lam + a_aff * dl)) / mi
        sigma = (mu_aff / mu) ** 3
        dx, dy, ds, dl = newton(s * lam + ds * dl - sigma * mu)  # corrector
        step = 0.99 * min(max_step(s, ds), max_step(lam, dl))
        x = x + step * dx
        y = y + step * dy
        s = s + step * ds
        lam = lam + step * dl
    return IPMResult(x, it, res, mu, False)


# --------------------------------------------------------------------------------------------
# The whole-scenario problem
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OptimalSettings:
    """Settings of the offline solve.

    Attributes
    ----------
    input_dt_s : float
        Grid step (s): the acceleration is held over each step; a whole multiple of the washout
        period. Default 0.05 s (the MPC's prediction step).
    n_solves : int
        Number of QP solves: the first linearises the rods about neutral, each further one
        about the previous solution. Default 5: with 3, bank_nose_high's plan still missed its
        0.04 m rod margin by 11 mm in the exact IK (the linearisation had not settled) and the
        safety layer braked the replay (score 0.87); with 5 the margin holds (0.0398 m) and it
        scores 0.53.
    tol : float
        Interior-point tolerance of the last solve (earlier ones use ``sqrt(tol)``-ish 1e-6).
    max_iter : int
        Interior-point iteration cap per solve.
    """

    input_dt_s: float = 0.05
    n_solves: int = 5
    tol: float = 1e-9
    max_iter: int = 100

    def __post_init__(self) -> None:
        if not (math.isfinite(self.input_dt_s) and 0.0 < self.input_dt_s <= 0.25):
            raise ValueError(
                f"OptimalSettings.input_dt_s must be in (0, 0.25], got {self.input_dt_s}"
            )
        if not (isinstance(self.n_solves, int) and 1 <= self.n_solves <= 10):
            raise ValueError(
                f"OptimalSettings.n_solves must be an int in [1, 10], got {self.n_solves}"
            )
        if not (math.isfinite(self.tol) and 0.0 < self.tol < 1e-3):
            raise ValueError(f"OptimalSettings.tol must be in (0, 1e-3), got {self.tol}")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 5):
            raise ValueError(f"OptimalSettings.max_iter must be an int >= 5, got {self.max_iter}")


@dataclass(frozen=True)
class OptimalResult:
    """The optimal trajectory of one scenario.

    Attributes
    ----------
    dt_s : float
        Washout period of the replay (s).
    input_dt_s : float
        Grid step of the QP (s).
    t0_s : float
        Scenario start time (s).
    states : ndarray (N + 1, 24)
        Model states at the grid points 0..N (``[pos, vel, otolith, canal]``).
    inputs : ndarray (N, 6)
        Platform accelerations held over each grid interval (m/s^2, rad/s^2).
    reference : ndarray (N, 6)
        Perceived-reference deviation at grid points 1..N.
    cost : float
        Value of the MPC cost (:func:`trajectory_cost`) of the solution.
    pose, vel, acc : ndarray (M, 6)
        Replay at the washout rate: row ``k`` is the command of washout step ``k`` (the state
        at ``t0 + (k + 1) dt``) and the acceleration held over ``[t_k, t_k + dt)``.
    rod_violation_m : float
        Largest exact-IK leg excursion beyond ``[rod_min, rod_max]`` of the replayed poses (m).
    rod_margin_used_m : float
        Smallest exact-IK distance of a replayed leg to a rod limit (m; negative = violated).
    box_violation : float
        Largest Table 4 violation (pose, rate, acceleration; own units) of the replay.
    ipm_iterations : tuple of int
        Interior-point iterations per solve.
    wall_s : float
        Total solve wall time (s).
    """

    dt_s: float
    input_dt_s: float
    t0_s: float
    states: F64
    inputs: F64
    reference: F64
    cost: float
    pose: F64
    vel: F64
    acc: F64
    rod_violation_m: float
    rod_margin_used_m: float
    box_violation: float
    ipm_iterations: tuple[int, ...] = field(default_factory=tuple)
    wall_s: float = 0.0


def trajectory_cost(
    weights: CostWeights,
    h_s: float,
    states: F64,
    inputs: F64,
    reference: F64,
    w_jerk: F64 | None = None,
) -> float:
    """The MPC's cost (quadrature form of :mod:`stewart_twin.washout.qp`) of a trajectory.

    Parameters
    ----------
    weights : CostWeights
        ``MPCParams.cost_weights()``.
    h_s : float
        Uniform interval (s).
    states : ndarray (N, 24)
        Model states at points 1..N (after each interval).
    inputs : ndarray (N, 6)
        Input held over each interval.
    reference : ndarray (N, 6)
        Perceived-reference deviation at points 1..N.
    w_jerk : ndarray (6,), optional
        ``MPCParams.jerk_weights()``: adds ``sum w (u_k - u_{k-1})^2 / tau_k`` over the input
        changes, ``tau_k`` the time the previous input was held (from the start for the first
        change, at least ``h_s``; ``u_{-1} = 0``):
        the MPC's rectangle rule, independent of how finely a piecewise-constant input is
        sampled.

    Returns
    -------
    float
    """
    c = platform_vestibular_model(DEFAULT_MODEL).c
    e = states @ c.T - reference
    p, v = states[:, POS], states[:, VEL]
    j = h_s * (
        np.sum(e * e * weights.q)
        + np.sum(p * p * weights.w_pos)
        + np.sum(v * v * weights.w_vel)
        + np.sum(inputs * inputs * weights.r)
    )
    j += float(np.sum(p[-1] ** 2 * weights.t_pos) + np.sum(v[-1] ** 2 * weights.t_vel))
    if w_jerk is not None:
        du = np.diff(np.vstack([np.zeros((1, inputs.shape[1])), inputs]), axis=0)
        changes = np.flatnonzero(np.any(du != 0.0, axis=1))
        held = np.diff(np.concatenate([[0], changes]))  # samples the previous input was held
        tau = h_s * np.maximum(held, 1)
        j += float(np.sum((du[changes] ** 2 * np.asarray(w_jerk)) / tau[:, None]))
    return float(j)


def _reference_on_grid(
    cues: AircraftCues, dt_s: float, m: int, n: int, ves: VestibularModel
) -> F64:
    """Perceived reference deviation at grid points 1..n (grid step m * dt_s), last value held."""
    _, r = perceived_reference(cues, dt_s, ves)
    idx = np.minimum(np.arange(1, n + 1) * m, r.shape[0] - 1)
    return r[idx]


def _point_rows(pos: F64 | None, vel: F64 | None, nx: int, n_uv: int) -> sp.csc_matrix:
    """Rows ``pos_k p_k + vel_k v_k`` at every grid point ``k``, zero on the inputs.

    ``pos``, ``vel``: (n, 6, 6) blocks on the pose and pose-rate states of ``x_k`` (None: 0).
    """
    n = (pos if pos is not None else vel).shape[0]
    zero = np.zeros((n, 6, 6))
    p, v = (zero if pos is None else pos), (zero if vel is None else vel)
    blocks = [
        sp.hstack([sp.csc_matrix(a), sp.csc_matrix(b), sp.csc_matrix((6, nx - 12))])
        for a, b in zip(p, v, strict=True)
    ]
    return sp.hstack([sp.block_diag(blocks), sp.csc_matrix((6 * n, n_uv))], format="csc")


def _jerk_hessian(w_jerk: F64, n: int, h: float) -> sp.csc_matrix:
    """Hessian (``0.5 z' P z`` convention) of the MPC's jerk cost on a uniform input grid.

    ``J = sum_k w (u_k - u_{k-1})^2 / h`` with ``u_{-1} = 0`` (the platform starts at rest), the
    rectangle rule of ``integral w jerk^2 dt`` as in :func:`~stewart_twin.washout.qp.jerk_cost`.
    """
    d = sp.eye(n, format="csc") - sp.eye(n, k=-1, format="csc")
    return sp.csc_matrix(sp.kron((2.0 / h) * (d.T @ d), sp.diags(np.asarray(w_jerk))))


def solve_optimal(
    cues: AircraftCues,
    params: MPCParams | None = None,
    dt_s: float = 0.01,
    settings: OptimalSettings | None = None,
    limits: WorkspaceLimits = TABLE4,
    geometry: StewartGeometry = GEOMETRY,
    vestibular: VestibularModel | None = None,
) -> OptimalResult:
    """Solve the whole-scenario QP (see the module docstring).

    Parameters
    ----------
    cues : AircraftCues
        The scenario's cues (uniform at ``dt_s``).
    params : MPCParams, optional
        The MPC's parameters (its weights and rod margin); defaults as the MPC.
    dt_s : float
        Washout period of the replay (s).
    settings : OptimalSettings, optional
    limits, geometry, vestibular
        As for the MPC.

    Returns
    -------
    OptimalResult

    Raises
    ------
    ConvergenceError
        If the last interior-point solve does not converge.
    """
    t_start = time.perf_counter()
    prm = params or MPCParams()
    st = settings or OptimalSettings()
    ves = vestibular or DEFAULT_MODEL
    m = int(round(st.input_dt_s / dt_s))
    if m < 1 or abs(m * dt_s - st.input_dt_s) > 1e-9:
        raise ValueError(f"input_dt_s {st.input_dt_s} is not a whole multiple of dt_s {dt_s}")
    h = m * dt_s
    n_cmd = len(cues)
    n = int(math.ceil(n_cmd / m))  # grid points 1..n cover every command time t0 + (k+1) dt
    sysc = platform_vestibular_model(ves)
    sysd = sysc.discretize(h)
    w = prm.cost_weights(limits)
    ref = _reference_on_grid(cues, dt_s, m, n, ves)
    nx, nu = N_STATES, 6
    n_xv, n_uv = nx * n, nu * n
    # z = [x_1 .. x_n, u_0 .. u_{n-1}]
    cmat = sysc.c
    qx = cmat.T @ (w.q[:, None] * cmat)
    qx[POS, POS] += np.diag(w.w_pos)
    qx[VEL, VEL] += np.diag(w.w_vel)
    blocks = [sp.csc_matrix(2.0 * h * qx)] * n
    term = np.zeros((nx, nx))
    term[POS, POS] = np.diag(w.t_pos)
    term[VEL, VEL] = np.diag(w.t_vel)
    p_x = sp.block_diag(blocks, format="csc") + sp.block_diag(
        [sp.csc_matrix((nx, nx))] * (n - 1) + [sp.csc_matrix(2.0 * term)], format="csc"
    )
    p_u = sp.diags(np.tile(2.0 * h * w.r, n)) + _jerk_hessian(prm.jerk_weights(limits), n, h)
    pmat = sp.block_diag([p_x, p_u], format="csc")
    cvec = np.concatenate([(-2.0 * h * (ref * w.q) @ cmat).ravel(), np.zeros(n_uv)])
    const = h * float(np.sum(ref * ref * w.q))
    # dynamics: x_{k+1} - A x_k - B u_k = 0, x_0 = 0
    a_x = sp.eye(n_xv, format="csc") - sp.kron(sp.eye(n, k=-1), sp.csc_matrix(sysd.a))
    a_u = -sp.kron(sp.eye(n), sp.csc_matrix(sysd.b))
    a_eq = sp.hstack([a_x, a_u], format="csc")
    b_eq = np.zeros(n_xv)
    # boxes: pose and rate at points 1..n, acceleration on every input
    sel = sp.hstack([sp.eye(12), sp.csc_matrix((12, nx - 12))])
    g_box = sp.hstack([sp.kron(sp.eye(n), sel), sp.csc_matrix((12 * n, n_uv))])
    box_hi = np.tile(np.concatenate([limits.pos_max, limits.vel_max]), n)
    box_lo = np.tile(np.concatenate([limits.pos_min, -limits.vel_max]), n)
    g_acc = sp.hstack([sp.csc_matrix((n_uv, n_xv)), sp.eye(n_uv)])
    acc_hi = np.tile(limits.acc_max, n)
    lo_rod = geometry.rod_min_m + prm.rod_margin_m if prm.rods else None
    hi_rod = geometry.rod_max_m - prm.rod_margin_m if prm.rods else None
    pbar = np.zeros((n, 6))
    vbar = np.zeros((n, 6))
    iters: list[int] = []
    z = np.zeros(n_xv + n_uv)
    for solve in range(st.n_solves if prm.rods else 1):
        rows = [g_box, -g_box, g_acc, -g_acc]
        rhs = [box_hi, -box_lo, acc_hi, acc_hi]
        if prm.rods:
            jac = pose_rate_jacobian(pbar, geometry)  # (n, 6, 6)
            lbar = leg_lengths(pbar, geometry)
            off = (lbar - np.einsum("kij,kj->ki", jac, pbar)).ravel()
            g_rod = _point_rows(jac, None, nx, n_uv)
            rows += [g_rod, -g_rod]
            rhs += [hi_rod - off, off - lo_rod]
            if prm.rod_brake_acc_mps2 is not None and solve > 0:
                # the MPC's stopping envelope: l + ldot |ldot_bar| / (2 a) inside the band, so
                # every leg can still brake at rod_brake_acc before the margin (as the safety
                # layer assumes); |ldot_bar| from the previous iterate
                c_env = np.abs(np.einsum("kij,kj->ki", jac, vbar)) / (2.0 * prm.rod_brake_acc_mps2)
                g_env = _point_rows(jac, c_env[:, :, None] * jac, nx, n_uv)
                rows += [g_env, -g_env]
                rhs += [hi_rod - off, off - lo_rod]
            # leg speed |J(pbar_k) v_k| and leg acceleration |J(pose at the move's start) u_k|,
            # as the MPC's leg rows (there over its first 0.5 s, here at every point)
            if prm.leg_vel_max_mps is not None:
                g_lv = _point_rows(None, jac, nx, n_uv)
                rows += [g_lv, -g_lv]
                rhs += [np.full(6 * n, prm.leg_vel_max_mps)] * 2
            if prm.leg_acc_max_mps2 is not None:
                jac0 = np.concatenate([pose_rate_jacobian(np.zeros((1, 6)), geometry), jac[:-1]])
                g_la = sp.hstack(
                    [sp.csc_matrix((6 * n, n_xv)), sp.block_diag([sp.csc_matrix(j) for j in jac0])]
                )
                rows += [g_la, -g_la]
                rhs += [np.full(6 * n, prm.leg_acc_max_mps2)] * 2
        gmat = sp.vstack(rows, format="csc")
        hvec = np.concatenate(rhs)
        last = solve == (st.n_solves - 1) or not prm.rods
        res = solve_qp_ipm(
            pmat,
            cvec,
            a_eq,
            b_eq,
            gmat,
            hvec,
            tol=st.tol if last else 1e-6,
            max_iter=st.max_iter,
        )
        iters.append(res.iterations)
        if last and not res.converged:
            raise ConvergenceError(
                f"optimal bound for {cues.name}: interior point did not converge in "
                f"{res.iterations} iterations (residual {res.residual:.2e}, mu {res.mu:.2e})"
            )
        z = res.x
        pbar = z[:n_xv].reshape(n, nx)[:, POS].copy()
        vbar = z[:n_xv].reshape(n, nx)[:, VEL].copy()
    xs = np.vstack([np.zeros((1, nx)), z[:n_xv].reshape(n, nx)])
    us = z[n_xv:].reshape(n, nu)
    cost = float(0.5 * z @ (pmat @ z) + cvec @ z + const)
    # replay at the washout rate (exact quadratic between grid points)
    k = np.arange(n_cmd)
    blk = (k + 1 - 1) // m  # interval holding [t_k, t_k + dt)
    tau = ((k + 1) - blk * m) * dt_s  # time of t_{k+1} after the block start
    p0, v0, u = xs[blk][:, POS], xs[blk][:, VEL], us[blk]
    pose = p0 + v0 * tau[:, None] + 0.5 * u * (tau * tau)[:, None]
    vel = v0 + u * tau[:, None]
    acc = u.copy()
    ll = leg_lengths(pose, geometry)
    viol = max(0.0, float(geometry.rod_min_m - ll.min()), float(ll.max() - geometry.rod_max_m))
    margin = float(min(ll.min() - geometry.rod_min_m, geometry.rod_max_m - ll.max()))
    box = max(
        0.0,
        float(np.max(limits.pos_min - pose)),
        float(np.max(pose - limits.pos_max)),
        float(np.max(np.abs(vel) - limits.vel_max)),
        float(np.max(np.abs(acc) - limits.acc_max)),
    )
    return OptimalResult(
        dt_s=dt_s,
        input_dt_s=h,
        t0_s=float(cues.t_s[0]),
        states=xs,
        inputs=us,
        reference=ref,
        cost=cost,
        pose=pose,
        vel=vel,
        acc=acc,
        rod_violation_m=viol,
        rod_margin_used_m=margin,
        box_violation=box,
        ipm_iterations=tuple(iters),
        wall_s=time.perf_counter() - t_start,
    )


# --------------------------------------------------------------------------------------------
# Evaluation in the linear model (shared by tests, tools and reports)
# --------------------------------------------------------------------------------------------
def linear_perceived(pose: F64, vel: F64, acc: F64, dt_s: float) -> F64:
    """Perceived simulator motion deviation in the MPC's linear model, sampled like the loop.

    Sampled by :func:`stewart_twin.platform.head.loop_samples` (sample ``k`` is the state
    commanded by row ``k - 1``). The otoliths and canals see what :func:`linear_platform_cues`
    says the MPC's model implies (acceleration, head lever arm, B_bar tilt; angular rates, small
    angle); returns (N, 6) deviations from the perceived rest.
    """
    from stewart_twin.platform.head import loop_samples

    f, w = linear_platform_cues(*loop_samples(pose, vel, acc))
    f[:, 2] += GRAVITY_MPS2  # deviation from 1 g
    return DEFAULT_MODEL.ss.discretize(dt_s).simulate(np.hstack([f, w]))


def linear_score(
    cues: AircraftCues, pose: F64, vel: F64, acc: F64, dt_s: float
) -> tuple[float, F64]:
    """Score (:func:`stewart_twin.perception.scoring.overall_score` formula) of commands in the
    linear model.

    Parameters
    ----------
    cues : AircraftCues
        The scenario (uniform at ``dt_s``); its perceived motion is the reference.
    pose, vel, acc : ndarray (N, 6)
        Washout commands, row ``k`` returned by step ``k``.
    dt_s : float

    Returns
    -------
    (float, ndarray (6,))
        Overall score and its per-channel terms
        (:func:`stewart_twin.perception.scoring.score_from_rms`).
    """
    from stewart_twin.perception.scoring import perceived_rest, score_from_rms
    from stewart_twin.perception.vestibular import perceive

    ref = perceive(cues.f_mps2, cues.omega_rad_s, dt_s).all6
    rest = perceived_rest()
    per = linear_perceived(pose, vel, acc, dt_s) + rest
    err_rms = np.sqrt(np.mean((per - ref) ** 2, axis=0))
    return score_from_rms(err_rms, np.sqrt(np.mean((ref - rest) ** 2, axis=0)))


def model_trajectory(inputs: F64, dt_s: float) -> F64:
    """States (N, 24) after each interval of the linear model driven by ``inputs`` (N, 6)."""
    sysd = platform_vestibular_model(DEFAULT_MODEL).discretize(dt_s)
    x = np.zeros(N_STATES)
    out = np.empty((inputs.shape[0], N_STATES))
    bu = inputs @ sysd.b.T
    for k in range(inputs.shape[0]):
        x = sysd.a @ x + bu[k]
        out[k] = x
    return out


@dataclass(frozen=True)
class ScoreBound:
    """The lowest score of any washout on one scenario, in the linear model (:func:`score_bound`).

    Attributes
    ----------
    score : float
        Best linear-model score found (:func:`linear_score` of the replayed trajectory).
    terms : ndarray (6,)
        Its per-channel terms (surge ... yaw).
    result : OptimalResult
        The trajectory that reaches it (replay it with ``OptimalWashout(cues, result=...)``).
    q : tuple of float
        The perceived-error weights (``MPCParams.q`` units) of that solve.
    history : tuple of float
        Score after each re-weighting.
    """

    score: float
    terms: F64
    result: OptimalResult
    q: tuple[float, ...]
    history: tuple[float, ...]


def score_bound(
    cues: AircraftCues,
    params: MPCParams | None = None,
    dt_s: float = 0.01,
    iterations: int = 6,
    settings: OptimalSettings | None = None,
) -> ScoreBound:
    """Minimise the *score* itself over the whole scenario, future known, MPC constraints.

    The score is a weighted sum of per-channel RMS errors, ``sum_i rms_i / (6 s_i)``: a sum of
    norms of the (linear) error trajectories, so convex in the trajectory. It is minimised by
    iteratively re-weighted least squares on :func:`solve_optimal`: each pass weights channel
    ``i``'s squared error by ``1 / (s_i rms_i)`` of the previous pass (the score's own slope),
    with the MPC's washout, effort and jerk weights shrunk to 1 % so they barely bias it. The
    constraints are the MPC's (Table 4, rods, leg speed and acceleration), on the 0.05 s grid of
    :class:`OptimalSettings`. Whatever a washout does, causal or not, in this linear model and
    on this grid it cannot score below the minimum; the returned value is an upper estimate of
    that minimum (IRLS stops after ``iterations`` passes; the best pass is returned).

    Parameters
    ----------
    cues : AircraftCues
    params : MPCParams, optional
        Constraints and starting weights (default: the MPC's).
    dt_s : float
        Washout period of the replay (s).
    iterations : int
        Re-weighting passes after the first solve (>= 0).
    settings : OptimalSettings, optional

    Returns
    -------
    ScoreBound
    """
    from stewart_twin.perception.scoring import perceived_rest, score_scales
    from stewart_twin.perception.vestibular import TABLE1, perceive

    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    prm = params or MPCParams()
    shrink = 0.01
    prm = dataclasses.replace(
        prm,
        r=tuple(shrink * x for x in prm.r),
        w_pos=tuple(shrink * x for x in prm.w_pos),
        w_vel=tuple(shrink * x for x in prm.w_vel),
        w_jerk=tuple(shrink * x for x in prm.w_jerk),
    )
    ref = perceive(cues.f_mps2, cues.omega_rad_s, dt_s).all6
    thr = TABLE1.all6
    scale = score_scales(np.sqrt(np.mean((ref - perceived_rest()) ** 2, axis=0)))
    q_sum = float(np.sum(prm.q))
    best: ScoreBound | None = None
    history: list[float] = []
    for _ in range(iterations + 1):
        res = solve_optimal(cues, prm, dt_s, settings)
        sc, terms = linear_score(cues, res.pose, res.vel, res.acc, dt_s)
        history.append(sc)
        if best is None or sc < best.score:
            best = ScoreBound(sc, terms, res, prm.q, ())
        # the score's slope in each channel's squared error, in MPCParams.q units (thresholds)
        q = thr**2 / (scale**2 * np.maximum(terms, 1e-3))
        prm = dataclasses.replace(prm, q=tuple(float(x) for x in q * (q_sum / np.sum(q))))
    assert best is not None
    return dataclasses.replace(best, history=tuple(history))


# --------------------------------------------------------------------------------------------
# Washout protocol: replay
# --------------------------------------------------------------------------------------------
class OptimalWashout:
    """Replays the optimal trajectory of ``cues`` (implements the ``Washout`` protocol).

    Parameters
    ----------
    cues : AircraftCues
        The whole scenario (the bound knows the future by definition).
    params : MPCParams, optional
        The MPC parameters whose cost and constraints are used.
    dt_s : float
        Washout period (s).
    settings : OptimalSettings, optional
    result : OptimalResult, optional
        A trajectory solved before (e.g. :attr:`ScoreBound.result`) to replay instead.
    """

    def __init__(
        self,
        cues: AircraftCues,
        params: MPCParams | None = None,
        dt_s: float = 0.01,
        settings: OptimalSettings | None = None,
        result: OptimalResult | None = None,
    ) -> None:
        self.dt_s = float(dt_s)
        self.result = result if result is not None else solve_optimal(cues, params, dt_s, settings)
        self._k = 0
        self.stats = {
            "solve_times_s": [self.result.wall_s],
            "fallbacks": 0,
            "max_rod_violation_m": self.result.rod_violation_m,
            "max_box_violation": self.result.box_violation,
        }

    def reset(self, first: CueSample) -> None:
        """Restart the replay at the first sample."""
        self._k = 0

    def step(self, sample: CueSample) -> PoseCommand:
        """The optimal command for ``sample``'s period (held at the end past the record)."""
        r = self.result
        k = min(self._k, r.pose.shape[0] - 1)
        self._k += 1
        if self._k > r.pose.shape[0]:
            return PoseCommand(r.pose[k].copy(), np.zeros(6), np.zeros(6))
        return PoseCommand(r.pose[k].copy(), r.vel[k].copy(), r.acc[k].copy())
