"""The optimal bound (``--washout optimal``): one QP over the whole scenario, future known.

What it is
----------
The MPC washout's problem (:mod:`stewart_twin.washout.mpc`) solved once over the *entire*
scenario with the recorded future of the reference, offline: the lowest value of the MPC's own
cost this platform can reach for that scenario, under the MPC's constraints (all but its
leg-force rows, which could only raise it). A causal washout can only do as well or worse on
that cost (tested in ``tests/test_optimal.py``).

Same model, same cost and, but for the leg-force rows, the same constraints as the MPC (imported,
not copied):

* model: :func:`~stewart_twin.washout.platform_model.platform_vestibular_model` (the platform's
  double integrators in series with the vestibular model, tilt through ``B_bar``), ZOH on a
  uniform grid of ``input_dt_s`` (default 0.05 s, the MPC's prediction step);
* cost: the quadrature form of :mod:`stewart_twin.washout.qp` with the weights of
  :meth:`MPCParams.cost_weights` and the jerk penalty of :meth:`MPCParams.jerk_weights`, built
  by :class:`~stewart_twin.analysis.horizon.HorizonProblem`; as reference ``r`` the perceived
  aircraft motion of :func:`~stewart_twin.washout.mpc.perceived_reference` (computed at the
  washout rate, then sampled on the grid);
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
the safety layer assumes every leg can still brake at that rate before the margin.

Not carried over: the MPC's yaw-frame inputs (surge and sway felt in the platform's yaw frame;
here in the fixed frame, the same to first order in yaw, and Table 4 allows 26 deg,
cos 26 deg = 0.90), and its leg-force rows (without them the bound is looser, still a bound).

Solver
------
Clarabel (sparse interior point, :func:`~stewart_twin.analysis.horizon.solve_conic`): the cost
is very flat in some input directions, which an interior-point method does not mind (a
first-order method such as OSQP does not reach accuracy on it).

The score minimum
-----------------
:func:`score_bound` minimises the score itself instead of the MPC's cost: a sum of per-channel
RMS norms of the linear-model perceived error, one second-order-cone program per
linearisation of the rods on the same rows.

Replay
------
:class:`OptimalWashout` solves at construction (it is given the whole cue record) and its
``step`` replays the optimal trajectory at the washout rate: with the acceleration held over
each grid interval the pose between grid points is the exact quadratic of the model, so the
replayed pose, rate and acceleration are the model's own trajectory, not an interpolation.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from stewart_twin.analysis.horizon import (
    ConicSolution,
    HorizonProblem,
    Rows,
    solve_conic,
    stack_rows,
)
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
    PredictionGrid,
    discretize_grid,
    linear_platform_cues,
    platform_vestibular_model,
)
from stewart_twin.washout.qp import CostWeights

F64 = NDArray[np.float64]


# --------------------------------------------------------------------------------------------
# Settings and result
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
        Number of solves: the first linearises the rods about neutral, each further one about
        the previous solution. Default 5: fewer left the linearisation unsettled on
        bank_nose_high (its exact-IK rod margin missed and the safety layer braked the replay).
    tol : float
        Gap and feasibility tolerance of the last solve (earlier ones use 1e-6).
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
        Value of the MPC cost (:func:`trajectory_cost`, grid quadrature) of the solution.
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


# --------------------------------------------------------------------------------------------
# The whole-scenario problem
# --------------------------------------------------------------------------------------------
def uniform_problem(
    n: int,
    h_s: float,
    weights: CostWeights,
    w_jerk: F64 | None = None,
    move_of_interval: NDArray[np.int64] | None = None,
    vestibular: VestibularModel | None = None,
) -> HorizonProblem:
    """The MPC's problem on a uniform grid of ``n`` intervals of ``h_s`` (one move each unless
    ``move_of_interval`` says otherwise)."""
    grid = PredictionGrid(
        np.full(n, float(h_s)),
        np.arange(n) if move_of_interval is None else move_of_interval,
    )
    steps = discretize_grid(platform_vestibular_model(vestibular or DEFAULT_MODEL), [h_s] * n)
    return HorizonProblem(steps, grid, weights, w_jerk)


def trajectory_cost(
    weights: CostWeights,
    h_s: float,
    states: F64,
    inputs: F64,
    reference: F64,
    w_jerk: F64 | None = None,
) -> float:
    """The MPC's cost (:class:`~stewart_twin.analysis.horizon.HorizonProblem`) of a trajectory.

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
        change, at least ``h_s``; ``u_{-1} = 0``): the MPC's rectangle rule, independent of
        how finely a piecewise-constant input is sampled (runs of equal inputs are one move).

    Returns
    -------
    float
    """
    u = np.asarray(inputs, dtype=float)
    moves = np.concatenate([[0], np.cumsum(np.any(np.diff(u, axis=0) != 0.0, axis=1))])
    prob = uniform_problem(u.shape[0], h_s, weights, w_jerk, moves.astype(np.int64))
    return prob.cost(prob.stack(states, u), reference)


def _reference_on_grid(
    cues: AircraftCues, dt_s: float, m: int, n: int, ves: VestibularModel
) -> F64:
    """Perceived reference deviation at grid points 1..n (grid step m * dt_s), last value held."""
    _, r = perceived_reference(cues, dt_s, ves)
    idx = np.minimum(np.arange(1, n + 1) * m, r.shape[0] - 1)
    return r[idx]


def _grid_size(n_cmd: int, dt_s: float, st: OptimalSettings) -> tuple[int, int]:
    """Washout periods per grid step ``m`` and grid points ``n`` covering ``n_cmd`` commands."""
    m = int(round(st.input_dt_s / dt_s))
    if m < 1 or abs(m * dt_s - st.input_dt_s) > 1e-9:
        raise ValueError(f"input_dt_s {st.input_dt_s} is not a whole multiple of dt_s {dt_s}")
    return m, int(math.ceil(n_cmd / m))  # grid points 1..n cover every command t0 + (k+1) dt


def _constraint_rows(
    prob: HorizonProblem,
    z_prev: F64 | None,
    prm: MPCParams,
    limits: WorkspaceLimits,
    geometry: StewartGeometry,
) -> Rows:
    """Every inequality row, rods linearised about ``z_prev`` (None: about neutral).

    Table 4 boxes and accelerations; with ``prm.rods`` the rod band, the stopping envelope
    (only about a previous iterate: its leg rates), the leg speeds and leg accelerations.
    """
    n = prob.n
    pts = np.arange(n)
    rows = [prob.box_rows(pts, limits, prm.box_margin), prob.input_rows(limits)]
    if not prm.rods:
        return stack_rows(rows)
    xs = np.zeros((n, prob.nx)) if z_prev is None else prob.states(z_prev)
    pbar, vbar = xs[:, POS], xs[:, VEL]
    jac = pose_rate_jacobian(pbar, geometry)  # (n, 6, 6)
    lo, hi = geometry.rod_min_m + prm.rod_margin_m, geometry.rod_max_m - prm.rod_margin_m
    rows.append(prob.rod_rows(pts, pbar, geometry, lo, hi, jac=jac))
    if prm.rod_brake_acc_mps2 is not None and z_prev is not None:
        brake = np.abs(np.einsum("kij,kj->ki", jac, vbar)) / (2.0 * prm.rod_brake_acc_mps2)
        rows.append(prob.rod_rows(pts, pbar, geometry, lo, hi, brake_s=brake, jac=jac))
    if prm.leg_vel_max_mps is not None:
        rows.append(prob.leg_rate_rows(pts, jac, prm.leg_vel_max_mps))
    if prm.leg_acc_max_mps2 is not None:
        # the legs accelerate by J(pose at the interval's start) u_k
        jac0 = np.concatenate([pose_rate_jacobian(np.zeros((1, 6)), geometry), jac[:-1]])
        rows.append(prob.leg_acc_rows(pts, jac0, prm.leg_acc_max_mps2))
    return stack_rows(rows)


def replay_matrices(prob: HorizonProblem, m: int, n_cmd: int, dt_s: float) -> sp.csr_matrix:
    """Replay at the washout rate as a linear map of ``z``: rows ``[pose; vel; acc]`` (3, M, 6).

    Washout step ``k`` commands the state at ``t_{k+1}`` inside grid interval ``k // m`` with
    that interval's acceleration held: ``pose = p + v tau + u tau^2 / 2``, ``vel = v + u tau``,
    ``acc = u`` (``p``, ``v`` at the interval's start; the first interval starts at rest).
    Returns a (18 M, n_vars) matrix (pose rows, then vel rows, then acc rows, row-major).
    """
    k = np.arange(n_cmd)
    blk = k // m
    tau = ((k + 1) - blk * m) * dt_s
    r6 = 6 * k[:, None] + np.arange(6)  # (M, 6) row of each replayed component
    ucol = prob.u_cols(blk)[:, None] + np.arange(6)
    has_x = blk >= 1
    xcol = prob.x_cols(np.maximum(blk - 1, 0))[:, None] + np.arange(6)
    t6 = np.broadcast_to(tau[:, None], (n_cmd, 6))
    one = np.ones((n_cmd, 6))
    hx = np.broadcast_to(has_x[:, None], (n_cmd, 6))
    base = (0, 6 * n_cmd, 12 * n_cmd)
    entries = [  # (row block, rows, cols, values, mask)
        (base[0], r6, xcol[:, :] + POS.start, one, hx),
        (base[0], r6, xcol + VEL.start, t6, hx),
        (base[0], r6, ucol, 0.5 * t6 * t6, None),
        (base[1], r6, xcol + VEL.start, one, hx),
        (base[1], r6, ucol, t6, None),
        (base[2], r6, ucol, one, None),
    ]
    rr, cc, vv = [], [], []
    for b0, r, c, v, mask in entries:
        sel = np.ones(r.shape, dtype=bool) if mask is None else mask
        rr.append(b0 + r[sel])
        cc.append(c[sel])
        vv.append(v[sel])
    return sp.csr_matrix(
        (np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))),
        shape=(18 * n_cmd, prob.n_vars),
    )


def _solve(
    p: sp.spmatrix | None,
    q: F64,
    eq: tuple[sp.spmatrix, F64],
    rows: Rows,
    st: OptimalSettings,
    last: bool,
    what: str,
    socs: tuple[tuple[sp.spmatrix, F64], ...] = (),
    tol: float | None = None,
) -> ConicSolution:
    """One Clarabel solve; the last must reach ``tol`` (default ``st.tol``; else
    :class:`ConvergenceError`), earlier ones 1e-6."""
    tol = (st.tol if tol is None else tol) if last else 1e-6
    res = solve_conic(p, q, eq, rows, socs, tol=tol, max_iter=st.max_iter)
    if (last and not res.solved) or not np.all(np.isfinite(res.x)):
        raise ConvergenceError(
            f"{what}: Clarabel stopped with status {res.status} after {res.iterations} iterations"
        )
    return res


def _result(
    prob: HorizonProblem,
    z: F64,
    ref: F64,
    m: int,
    n_cmd: int,
    dt_s: float,
    t0_s: float,
    limits: WorkspaceLimits,
    geometry: StewartGeometry,
    iterations: list[int],
    t_start: float,
) -> OptimalResult:
    """The replay of ``z`` at the washout rate and its exact-IK and Table 4 checks."""
    pose, vel, acc = (replay_matrices(prob, m, n_cmd, dt_s) @ z).reshape(3, n_cmd, 6)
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
        input_dt_s=prob.grid.intervals_s[0],
        t0_s=t0_s,
        states=np.vstack([np.zeros((1, prob.nx)), prob.states(z)]),
        inputs=prob.inputs(z).copy(),
        reference=ref,
        cost=prob.cost(z, ref),
        pose=pose,
        vel=vel,
        acc=acc,
        rod_violation_m=viol,
        rod_margin_used_m=margin,
        box_violation=box,
        ipm_iterations=tuple(iterations),
        wall_s=time.perf_counter() - t_start,
    )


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
        If the last solve does not converge.
    """
    t_start = time.perf_counter()
    prm = params or MPCParams()
    st = settings or OptimalSettings()
    ves = vestibular or DEFAULT_MODEL
    m, n = _grid_size(len(cues), dt_s, st)
    h = m * dt_s
    prob = uniform_problem(n, h, prm.cost_weights(limits), prm.jerk_weights(limits), None, ves)
    ref = _reference_on_grid(cues, dt_s, m, n, ves)
    q, _ = prob.gradient(ref)
    eq = prob.dynamics(np.zeros(prob.nx))
    z: F64 | None = None
    iters: list[int] = []
    n_solves = st.n_solves if prm.rods else 1
    for i in range(n_solves):
        rows = _constraint_rows(prob, z, prm, limits, geometry)
        res = _solve(prob.hessian, q, eq, rows, st, i == n_solves - 1, f"optimal bound {cues.name}")
        iters.append(res.iterations)
        z = res.x
    assert z is not None
    return _result(
        prob, z, ref, m, len(cues), dt_s, float(cues.t_s[0]), limits, geometry, iters, t_start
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
    history : tuple of float
        Score after each linearisation of the rods.
    """

    score: float
    terms: F64
    result: OptimalResult
    history: tuple[float, ...]


def _score_cones(
    prob: HorizonProblem, cues: AircraftCues, m: int, dt_s: float
) -> tuple[tuple[sp.csr_matrix, F64], ...]:
    """The score's terms as second-order cones on ``[z, t]``.

    ``t`` (6): ``t_i >= rms_i / scale_i``, channel ``i``'s score term, as the cone
    ``(t_i, e_i / (scale_i sqrt(M)))`` over the perceived error at every washout sample ``j``:
    the model's perceived output at ``t0 + j dt`` (inside grid interval ``(j - 1) // m``, from
    its start state and held input; sample 0 at rest) minus the perceived aircraft motion.

    Returns
    -------
    tuple of (A_i, b_i)
        Six cones, ``b_i - A_i [z, t]`` in the cone.
    """
    from stewart_twin.perception.scoring import perceived_rest, score_scales
    from stewart_twin.perception.vestibular import perceive

    n_cmd = len(cues)
    ref = perceive(cues.f_mps2, cues.omega_rad_s, dt_s).all6
    rest = perceived_rest()
    scale = score_scales(np.sqrt(np.mean((ref - rest) ** 2, axis=0)))
    sysc = platform_vestibular_model(DEFAULT_MODEL)
    c_phi = np.zeros((m + 1, 6, prob.nx))
    c_gam = np.zeros((m + 1, 6, prob.nu))
    for r in range(1, m + 1):
        d = sysc.discretize(r * dt_s)
        c_phi[r], c_gam[r] = sysc.c @ d.a, sysc.c @ d.b
    j = np.arange(1, n_cmd)
    blk = (j - 1) // m
    r = j - blk * m
    y_x = prob.block_rows(prob.x_cols(np.maximum(blk - 1, 0)), c_phi[r] * (blk >= 1)[:, None, None])
    y_u = prob.block_rows(prob.u_cols(blk), c_gam[r])
    y = sp.vstack([sp.csr_matrix((6, prob.n_vars)), y_x + y_u], format="csr")
    w = 1.0 / (scale * math.sqrt(n_cmd))
    nv = prob.n_vars
    cones = []
    for i in range(6):
        t_row = sp.csr_matrix(([-1.0], ([0], [nv + i])), shape=(1, nv + 6))
        e_rows = sp.hstack([y[i::6], sp.csr_matrix((n_cmd, 6))])
        cones.append(
            (
                sp.vstack([t_row, -w[i] * e_rows], format="csr"),
                np.concatenate([[0.0], w[i] * (rest[i] - ref[:, i])]),
            )
        )
    return tuple(cones)


SOCP_TOL = 1e-7
"""Gap and feasibility tolerance of the score minimum's last solve (on a score of order 0.1-1)."""


def score_bound(
    cues: AircraftCues,
    params: MPCParams | None = None,
    dt_s: float = 0.01,
    iterations: int | None = None,
    settings: OptimalSettings | None = None,
    limits: WorkspaceLimits = TABLE4,
    geometry: StewartGeometry = GEOMETRY,
) -> ScoreBound:
    """Minimise the *score* itself over the whole scenario, future known, MPC constraints.

    The score is the mean of per-channel RMS errors over their scales, ``mean_i rms_i / s_i``:
    a sum of norms of linear functions of the trajectory, so the minimum per linearisation of
    the rods is one second-order-cone program (:func:`_score_cones`: the model's perceived
    motion at every washout sample, the constraints of :func:`solve_optimal` on its grid). The
    cones see the model's continuous perception at the sample times; the reported score is
    :func:`linear_score` of the replay (the loop's discrete sampling), which differs from the
    cones' value by that sampling only. Whatever a washout does, causal or not, in this linear
    model and on this grid it cannot score appreciably below the minimum.

    Parameters
    ----------
    cues : AircraftCues
    params : MPCParams, optional
        Constraints (default: the MPC's); the reported cost uses its weights.
    dt_s : float
        Washout period of the replay (s).
    iterations : int, optional
        Re-linearisations of the rods after the first solve (>= 0); default
        ``settings.n_solves - 1``.
    settings : OptimalSettings, optional
    limits, geometry
        As for the MPC.

    Returns
    -------
    ScoreBound
        The best linearisation's trajectory among those within the exact-IK rod limits (the
        last one if none is).
    """
    t_start = time.perf_counter()
    st = settings or OptimalSettings()
    n_lin = st.n_solves if iterations is None else int(iterations) + 1
    if n_lin < 1:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    prm = params or MPCParams()
    m, n = _grid_size(len(cues), dt_s, st)
    prob = uniform_problem(n, m * dt_s, prm.cost_weights(limits), prm.jerk_weights(limits))
    ref = _reference_on_grid(cues, dt_s, m, n, DEFAULT_MODEL)
    cones = _score_cones(prob, cues, m, dt_s)
    a_dyn, b_dyn = prob.dynamics(np.zeros(prob.nx))
    eq = (sp.hstack([a_dyn, sp.csr_matrix((a_dyn.shape[0], 6))], format="csc"), b_dyn)
    q = np.zeros(prob.n_vars + 6)
    q[-6:] = 1.0 / 6.0
    z: F64 | None = None
    best: ScoreBound | None = None
    history: list[float] = []
    iters: list[int] = []
    for i in range(n_lin):
        rows = _constraint_rows(prob, z, prm, limits, geometry)
        rows = Rows(sp.hstack([rows.g, sp.csr_matrix((rows.g.shape[0], 6))]), rows.lo, rows.hi)
        res = _solve(
            None, q, eq, rows, st, i == n_lin - 1, f"score bound {cues.name}", cones, SOCP_TOL
        )
        iters.append(res.iterations)
        z = res.x[: prob.n_vars]
        r = _result(prob, z, ref, m, len(cues), dt_s, float(cues.t_s[0]), limits, geometry,
                    iters, t_start)  # fmt: skip
        sc, terms = linear_score(cues, r.pose, r.vel, r.acc, dt_s)
        history.append(sc)
        ok = r.rod_violation_m == 0.0
        if best is None or (ok and (sc < best.score or best.result.rod_violation_m > 0.0)):
            best = ScoreBound(sc, terms, r, ())
    assert best is not None
    return ScoreBound(best.score, best.terms, best.result, tuple(history))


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
