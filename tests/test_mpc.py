"""MPC washout: prediction model, tracking, constraints, tilt coordination, fallbacks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stewart_twin.core.limits import TABLE4
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import DEFAULT_MODEL, TABLE1, TILT_MATRIX
from stewart_twin.platform.dynamics import leg_force_map
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    leg_lengths,
    lengths_and_jacobian,
    pose_rate_jacobian,
)
from stewart_twin.washout.base import Washout
from stewart_twin.washout.mpc import (
    ONE_G_MPS2,
    MPCParams,
    MPCWashout,
    _advance,
    _gradient,
    _in_yaw_frame,
    _leg_acc_drift,
    _moves_in_fixed_frame,
    _realised_violations,
)
from stewart_twin.washout.platform_model import (
    POS,
    VEL,
    PredictionGrid,
    condense,
    platform_vestibular_model,
    simulate,
)
from stewart_twin.washout.qp import (
    DaqpBackend,
    QPResult,
    RodRows,
    bound_violation,
    row_violation,
)

DT = 0.01


def _drift(mpc: MPCWashout, jac: np.ndarray, vbar: np.ndarray) -> np.ndarray:
    """The MPC's ``J_dot v`` (m/s^2) at its leg-acceleration points, (6 n_la,)."""
    return _leg_acc_drift(jac, vbar, mpc._la_pt, *mpc._la_fd)


def run(mpc: MPCWashout, cue_fn, n: int):
    """Closed loop on the linear model; returns commands and internal perceived / reference."""
    f0, w0 = cue_fn(0.0)
    mpc.reset(CueSample(0.0, ONE_G_MPS2 + f0, w0))
    poses, vels, accs, y, r = [], [], [], [], []
    for k in range(n):
        t = k * DT
        f, w = cue_fn(t)
        c = mpc.step(CueSample(t, ONE_G_MPS2 + f, w))
        poses.append(c.pose)
        vels.append(c.vel)
        accs.append(c.acc)
        y.append(mpc.problem.pred.c @ mpc.state)
        r.append(DEFAULT_MODEL.ss.c @ mpc._xr)
    return tuple(np.array(a) for a in (poses, vels, accs, y, r))


# ------------------------------------------------------------------------------------------
# Prediction model
# ------------------------------------------------------------------------------------------
def test_condensed_prediction_equals_forward_simulation() -> None:
    rng = np.random.default_rng(1)
    sys = platform_vestibular_model()
    for grid in (
        PredictionGrid.make(0.01, 0.05, 2.0, 10),
        PredictionGrid.make(0.01, 0.01, 0.5, 50),
        PredictionGrid.make(0.02, 0.1, 3.0, 7, growth=1.0),
    ):
        pred = condense(sys, grid)
        for _ in range(5):
            x0 = rng.standard_normal(24)
            moves = rng.standard_normal(pred.n_u) * 3.0
            xs = simulate(pred.steps, x0, pred.expand(moves))
            assert np.max(np.abs(pred.predict(x0, moves) - xs)) < 1e-10


def test_model_is_the_vestibular_model_in_series() -> None:
    """DC responses: held acceleration, held tilt and held rate through the same model."""
    sys = platform_vestibular_model()
    ves = DEFAULT_MODEL.ss
    n = sys.n_states
    # The vestibular block is literally ves.a / ves.b / ves.c.
    assert np.array_equal(sys.a[12:, 12:], ves.a)
    assert np.array_equal(sys.c[:, 12:], ves.c)
    # Tilt: a held pitch theta is felt (DC) as 0.4 * g * theta in surge (eq 20, B_bar).
    theta = 0.1
    x_ves = -np.linalg.solve(ves.a, ves.b[:, :3] @ (TILT_MATRIX @ np.array([0.0, theta, 0.0])))
    x = np.zeros(n)
    x[4] = theta
    x[12:] = x_ves
    assert np.allclose(sys.a @ x, 0.0, atol=1e-12)  # an equilibrium
    assert np.allclose(sys.c @ x, [0.4 * 9.80665 * theta, 0, 0, 0, 0, 0], atol=1e-12)
    # A constant surge acceleration: the otolith derivative sees it through ves.b.
    u = np.array([1.0, 0, 0, 0, 0, 0])
    assert np.allclose(sys.b[12:] @ u, ves.b[:, 0])
    # Roll rate enters the canal input.
    x = np.zeros(n)
    x[9] = 0.2
    assert np.allclose((sys.a @ x)[12:], ves.b[:, 3] * 0.2)


def test_grid_and_move_blocking() -> None:
    g = PredictionGrid.make(0.01, 0.05, 2.0, 10)
    assert g.intervals_s[0] == 0.01
    assert abs(g.horizon_s - 2.01) < 1e-12
    assert g.n_moves == 10
    assert g.move_of_interval[0] == 0 and g.move_of_interval[1] == 1
    assert g.move_at(0.0) == 0 and g.move_at(0.011) == 1 and g.move_at(5.0) is None
    with pytest.raises(ValueError, match="n_moves"):
        PredictionGrid.make(0.01, 0.05, 0.2, 10)


def test_rod_rows_match_exact_ik_to_first_order() -> None:
    mpc = MPCWashout(MPCParams(rod_margin_m=0.0))
    rods: RodRows = mpc.problem.rods
    rng = np.random.default_rng(3)
    x0 = np.zeros(24)
    x0[POS] = [0.1, -0.05, 0.05, 0.03, -0.02, 0.05]
    moves = rng.standard_normal(mpc.problem.pred.n_u) * 0.5
    pbar = rods.linearisation_poses(x0, moves)
    a, lo, _hi = rods.rows(x0, pbar)
    # At the linearisation point the rows reproduce the exact leg lengths.
    ll_lin = a @ moves + (GEOMETRY.rod_min_m - lo)
    assert np.allclose(ll_lin, leg_lengths(pbar).ravel(), atol=1e-12)
    # Jacobian equals the finite-difference derivative of the exact IK.
    p = pbar[3]
    jac = pose_rate_jacobian(p)
    for i in range(6):
        e = np.zeros(6)
        e[i] = 1e-6
        fd = (leg_lengths(p + e) - leg_lengths(p - e)) / 2e-6
        assert np.allclose(jac[:, i], fd, atol=1e-7)


def test_envelope_rows_against_their_formulas() -> None:
    """The compiled stopping-envelope rows: ``J_k (P_k + c_k V_k)``, ``J_k V_k`` and the offsets
    ``lbar + J (Px x0 - pbar) + c J (Vx x0)`` as products in numpy; and the realised-violation
    kernels against their definitions."""
    mpc = MPCWashout(MPCParams())
    rods: RodRows = mpc.problem.rods
    rng = np.random.default_rng(8)
    x0 = rng.normal(size=24) * 0.05
    moves = rng.standard_normal(mpc.problem.pred.n_u) * 0.3
    pbar = rods.linearisation_poses(x0, moves)
    brake = rng.uniform(0.0, 0.3, len(pbar))
    lbar, jac = lengths_and_jacobian(pbar)
    a, lo, hi, a_vel, off_vel = rods.envelope_rows(x0, pbar, brake)
    c6 = np.repeat(brake, 6)
    ref_vel = np.matmul(jac, rods.v).reshape(-1, a.shape[1])
    np.testing.assert_allclose(a_vel, ref_vel, atol=1e-13)
    ref_a = np.matmul(jac, rods.p).reshape(-1, a.shape[1]) + c6[:, None] * ref_vel
    np.testing.assert_allclose(a, ref_a, atol=1e-13)
    ref_off_vel = np.einsum("kij,kj->ki", jac, rods.vx @ x0).ravel()
    ref_off = (lbar + np.einsum("kij,kj->ki", jac, rods.px @ x0 - pbar)).ravel() + c6 * ref_off_vel
    np.testing.assert_allclose(off_vel, ref_off_vel, atol=1e-13)
    np.testing.assert_allclose(lo, rods.lo - ref_off, atol=1e-13)
    np.testing.assert_allclose(hi, rods.hi - ref_off, atol=1e-13)
    v = a @ moves
    lo_v, hi_v = v - 1e-3, v + 2e-3
    lo_v[7] = v[7] + 0.25  # one row violated from below by 0.25
    assert row_violation(a, moves, lo_v, hi_v) == pytest.approx(0.25, abs=1e-12)
    assert row_violation(a, moves, v - 1.0, v + 1.0) == 0.0
    x = np.array([0.0, 2.0, -3.0])
    assert bound_violation(x, -np.ones(3), np.ones(3)) == 2.0
    assert bound_violation(x, -np.full(3, 5.0), np.full(3, 5.0)) == 0.0


# ------------------------------------------------------------------------------------------
# Params
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "field,value",
    [
        ("horizon_s", 0.1),
        ("q", (1, 1, 1)),
        ("r", (0, 1, 1, 1, 1, 1)),
        ("rod_margin_m", -1.0),
        ("box_margin", 0.01),
        ("reference", "oracle"),
        ("n_moves", 1),
        ("time_budget_s", 0.0),
        ("leg_force_max_n", 0.0),
        ("leg_force_max_n", float("nan")),
    ],
)
def test_params_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        MPCParams(**{field: value})


def test_leg_force_bound_within_the_actuators() -> None:
    with pytest.raises(ValueError, match="leg_force_max_n"):
        MPCWashout(MPCParams(leg_force_max_n=31000.0))


def test_preview_mode_requires_cues() -> None:
    with pytest.raises(ValueError, match="preview"):
        MPCWashout(MPCParams(reference="preview"))


def test_implements_washout_protocol() -> None:
    assert isinstance(MPCWashout(), Washout)


# ------------------------------------------------------------------------------------------
# Closed loop (linear model)
# ------------------------------------------------------------------------------------------
def _g(t: float, f_hz: float) -> float:
    """Smooth test signal from rest whose integral is zero-mean (no drift forced by the cue)."""
    w = 2 * np.pi * f_hz
    return np.cos(w * t) - np.cos(2 * w * t)


def small_cue(t: float):
    f = 0.05 * np.array([_g(t, 0.4), _g(t, 0.3), _g(t, 0.5)])
    w = np.radians(1.5) * np.array([_g(t, 0.35), _g(t, 0.45), _g(t, 0.25)])
    return f, w


@pytest.mark.parametrize("mode", ["causal", "preview"])
def test_small_inputs_small_washout_tracks_closely(mode: str) -> None:
    from stewart_twin.cues import AircraftCues

    t = np.arange(0.0, 8.0, DT)
    fw = [small_cue(tt) for tt in t]
    cues = AircraftCues(
        "small", t, np.array([a for a, _ in fw]) + ONE_G_MPS2, np.array([b for _, b in fw])
    )
    params = MPCParams(
        q=(1.0,) * 6,
        w_pos=(1e-3,) * 6,
        w_vel=(1e-3,) * 6,
        w_jerk=(0.0,) * 6,
        reference=mode,
        causal_decay_s=0.1,
    )
    mpc = MPCWashout(params, preview=cues)
    poses, _, _, y, r = run(mpc, small_cue, t.size)
    rel = np.sqrt(np.mean((y - r) ** 2, axis=0)) / np.sqrt(np.mean(r**2, axis=0))
    # Every channel within 12 % (preview) / 15 % (causal: the future is guessed) RMS of its
    # own RMS (measured <= 10.8 % / 10.8 %).
    assert np.all(rel < (0.12 if mode == "preview" else 0.15)), rel
    # ... with the constraints inactive: rods far from their stops, nothing fell back.
    ll = leg_lengths(poses)
    assert ll.min() > GEOMETRY.rod_min_m + 0.1 and ll.max() < GEOMETRY.rod_max_m - 0.05
    assert sum(mpc.stats.fallbacks.values()) == 0


def violent_cue(t: float):
    """Large, sustained, multi-axis cues: far beyond what the platform can render."""
    f = np.array(
        [6.0 * (1.0 < t < 4.0) - 5.0 * (5.0 < t < 6.5), 4.0 * np.sin(1.3 * t), -6.0 * (2 < t < 3)]
    )
    w = np.array([1.0 * (1.5 < t < 3.0), -0.8 * (3.0 < t < 4.0), 0.6 * np.sin(2.0 * t)])
    return f, w


def _rows_by_formula(mpc: MPCWashout, x0: np.ndarray) -> tuple:
    """The changing rows of ``_a_full`` and all bounds for state ``x0``, composed in numpy from
    the rows' definitions (the Table 4 box, the stopping envelope, rods with their first-point
    adjustment, leg speed, leg acceleration with its ``J_dot v`` term, leg force in kN; without
    the envelope and with the leg bounds lifted while recovering), and whether it recovers."""
    p, prm, lim = mpc.problem, mpc.params, mpc.limits
    rods: RodRows = p.rods
    bl_box, bu_box = p.box.bounds(x0)
    gp, gv, fp, fv, _kb = mpc._brk
    c = np.abs(x0[VEL]) / (2.0 * lim.acc_max)
    off = fp @ x0 + c * (fv @ x0)
    rows = [p.box.a, gp + c[:, None] * gv]
    bl, bu = [bl_box, mpc._brk_lo - off], [bu_box, mpc._brk_hi - off]
    if mpc._plan_age > 0 or not mpc._have_plan:
        k_n = rods.points.size
        pbar, vbar = np.tile(x0[POS], (k_n, 1)), np.tile(x0[VEL], (k_n, 1))
    else:
        pbar = np.clip(
            (rods.p.reshape(-1, rods.p.shape[2]) @ mpc._plan
             + rods.px.reshape(-1, rods.px.shape[2]) @ x0).reshape(-1, 6),
            lim.pos_min, lim.pos_max,
        )  # fmt: skip
        vbar = np.clip(
            (rods.v.reshape(-1, rods.v.shape[2]) @ mpc._plan
             + rods.vx.reshape(-1, rods.vx.shape[2]) @ x0).reshape(-1, 6),
            -lim.vel_max, lim.vel_max,
        )  # fmt: skip
    lbar, jac = lengths_and_jacobian(pbar)
    recover = prm.soft_price is None and mpc._recovering(x0, jac[0])
    brake = np.zeros(len(pbar))  # one period plus half the slowest DOF's / leg's stopping time
    v_cap = math.inf if prm.leg_vel_max_mps is None else prm.leg_vel_max_mps
    for k in range(1, len(pbar)):
        if prm.rod_brake_acc_mps2 is None or recover:
            break
        t_dof = max(0.0, *(abs(vbar[k, j]) / lim.acc_max[j] for j in range(6)))
        jv = [abs(sum((jac[k, i, j] * vbar[k, j] for j in range(6)), 0.0)) for i in range(6)]
        t_leg = max(0.0, *(min(v, v_cap) for v in jv)) / prm.rod_brake_acc_mps2
        brake[k] = DT + 0.5 * max(t_dof, t_leg)
    a_rod, lo_rod, hi_rod, a_vel, off_vel = rods.envelope_rows(x0, pbar, brake)
    rows.append(a_rod)
    bl.append(lo_rod + mpc._rod_lo_adj)
    bu.append(hi_rod + mpc._rod_hi_adj)
    lifted = 1e9
    if mpc._m_lv:
        vmax = lifted if recover else prm.leg_vel_max_mps
        rows.append(a_vel[: mpc._m_lv])
        bl.append(-vmax - off_vel[: mpc._m_lv])
        bu.append(vmax - off_vel[: mpc._m_lv])
    if mpc._m_la or mpc._m_lf:
        la_pt = mpc._la_pt
        blocks = np.zeros((6 * la_pt.size, p.pred.n_u))
    if mpc._m_la:
        a_la = blocks.copy()
        for j in range(la_pt.size):
            a_la[6 * j : 6 * j + 6, 6 * j : 6 * j + 6] = jac[la_pt[j]]
        amax = lifted if recover else prm.leg_acc_max_mps2
        drift = _drift(mpc, jac, vbar)
        rows.append(a_la)
        bl.append(-amax - drift)
        bu.append(amax - drift)
    if mpc._m_lf:
        f_map, f_static = leg_force_map(pbar[la_pt], jac[la_pt], mpc.payload)
        a_lf = blocks.copy()
        for j in range(la_pt.size):
            a_lf[6 * j : 6 * j + 6, 6 * j : 6 * j + 6] = f_map[j] * 1e-3
        fmax = lifted if recover else prm.leg_force_max_n * 1e-3
        f0 = f_static.ravel() * 1e-3
        rows.append(a_lf)
        bl.append(-fmax - f0)
        bu.append(fmax - f0)
    return np.vstack(rows), np.concatenate(bl), np.concatenate(bu), recover


@pytest.mark.parametrize(
    "params",
    [
        MPCParams(),
        MPCParams(soft_price=None),  # the state may need recovering: rows dropped and lifted
        MPCParams(leg_acc_max_mps2=None, leg_force_max_n=None),
        MPCParams(leg_vel_max_mps=None, leg_force_max_n=None, rod_brake_acc_mps2=None),
    ],
    ids=["default", "hard", "no-acc-force", "no-speed-force-envelope"],
)
def test_compiled_rows_equal_their_formulas(params: MPCParams) -> None:
    """Every QP row and bound the compiled step assembles equals its definition composed in
    numpy, along a run that drives the platform to its rods (plans followed; after a forced
    fallback, the present pose held; a state whose legs move too fast, which the hard QP
    recovers from), for row groups present and absent; the rows on DAQP's variables equal the
    fixed-frame rows times the yaw change of variables ``T(psi) R^-1``."""
    mpc = MPCWashout(params)
    mpc.reset(CueSample(0.0, ONE_G_MPS2.copy(), np.zeros(3)))
    checked = held = recovering = 0
    reach_m = 0.0
    for k in range(400):
        f, w = violent_cue(k * DT)
        mpc.step(CueSample(k * DT, ONE_G_MPS2 + f, w))
        if k == 200:
            mpc._plan_age = 1  # as after a fallback: the rods are linearised about the held pose
        x0 = mpc._x.copy()
        if k == 300:
            x0[VEL] = 0.8  # legs faster than their bound: a state to recover from (hard rows)
        rows, bl_ref, bu_ref, recover = _rows_by_formula(mpc, x0)
        if k % 25 and not recover:
            continue
        held += mpc._plan_age > 0
        recovering += recover
        bl, bu = mpc._constraint_rows(x0)
        assert mpc._a_full.tobytes() == rows.tobytes()
        assert bl.tobytes() == bl_ref.tobytes() and bu.tobytes() == bu_ref.tobytes()
        cy, sy = math.cos(x0[5]), math.sin(x0[5])
        a_t = mpc._transformed_rows(cy, sy).copy()
        t_psi = np.eye(mpc.problem.pred.n_u)
        for i in range(0, t_psi.shape[0], 6):
            t_psi[i : i + 2, i : i + 2] = [[cy, -sy], [sy, cy]]
        np.testing.assert_allclose(a_t, rows @ t_psi @ mpc._rinv, rtol=0, atol=1e-12)
        checked += 1
        reach_m = max(reach_m, float(np.max(np.abs(mpc._ll0 - GEOMETRY.neutral_leg_lengths_m))))
    assert checked >= 16 and held >= 1
    assert reach_m > 0.2  # far out along the legs' stroke
    if params.soft_price is None:
        assert recovering > 0


def test_large_inputs_respect_every_bound_and_exact_rods() -> None:
    mpc = MPCWashout()
    p = mpc.problem
    mpc.reset(CueSample(0.0, ONE_G_MPS2.copy(), np.zeros(3)))
    tol = 1e-5
    worst_pred_rod = 0.0
    for k in range(800):
        t = k * DT
        f, w = violent_cue(t)
        c = mpc.step(CueSample(t, ONE_G_MPS2 + f, w))
        # Realised state: Table 4 pose / rate / acceleration, exact-IK rods.
        assert np.all(c.pose >= TABLE4.pos_min - tol) and np.all(c.pose <= TABLE4.pos_max + tol)
        assert np.all(np.abs(c.vel) <= TABLE4.vel_max + tol)
        assert np.all(np.abs(c.acc) <= TABLE4.acc_max + tol)
        ll = leg_lengths(c.pose)
        assert ll.min() >= GEOMETRY.rod_min_m and ll.max() <= GEOMETRY.rod_max_m
        # Predicted states at every constraint point of the plan accepted this step.
        if mpc._plan_age != 0:
            continue
        xs = mpc.predicted_states()[p.box.points]
        assert np.all(xs[:, POS] >= TABLE4.pos_min - tol)
        assert np.all(xs[:, POS] <= TABLE4.pos_max + tol)
        assert np.all(np.abs(xs[:, VEL]) <= TABLE4.vel_max + tol)
        # Exact IK of the predicted poses over the part of the plan that can still be executed
        # before it is superseded (first 0.5 s); further out the linearisation about the previous
        # plan is only approximate (measured up to 0.3 m at 2 s in this violent run).
        near = p.pred.grid.times_s[p.box.points] <= 0.5
        lp = leg_lengths(xs[near][:, POS])
        worst_pred_rod = max(
            worst_pred_rod, GEOMETRY.rod_min_m - lp.min(), lp.max() - GEOMETRY.rod_max_m
        )
    st = mpc.stats
    # This cue is far beyond the platform: a few QPs are infeasible (the coarse grid cannot
    # always re-represent the previous plan); they fall back safely and are counted.
    n_fb = st.fallbacks["infeasible"] + st.fallbacks["failed"]
    assert n_fb == st.fallbacks["shifted"] + st.fallbacks["brake"] < 0.1 * 800, st.fallbacks
    assert st.max_rod_violation_m == 0.0 and st.max_box_violation < 1e-9
    assert st.max_qp_violation < 1e-5  # every accepted plan meets all its rows (rods included)
    # Predicted near-term rods: the linearisation error stays within 2 cm of the stroke
    # (measured 12 mm); realised rods are exact (checked above).
    assert worst_pred_rod <= 0.02


def _yaw_to_the_face(t: float):
    """A yaw rate held long enough to drive the platform to its Table 4 yaw face and back."""
    return np.zeros(3), np.array([0.0, 0.0, 0.8 * (0.5 < t < 6.0) - 0.8 * (8.0 < t < 14.0)])


@pytest.mark.parametrize("cue", [_yaw_to_the_face, violent_cue])
def test_plans_on_a_box_face_keep_the_margin(cue) -> None:
    """A plan resting on a Table 4 face stays ``box_margin`` inside it: on the face itself the
    solver's tolerance can put a command outside (2e-10 rad of yaw seen in a bank upset), and
    the safety layer clips and counts every such command. Without the margin these runs sit on
    the face exactly."""
    poses, *_ = run(MPCWashout(), cue, 1600)
    over = np.maximum(poses - TABLE4.pos_max, TABLE4.pos_min - poses).max(axis=1)
    margin = MPCParams().box_margin
    assert over.max() <= -0.5 * margin
    assert over.max() >= -2.0 * margin  # the face is reached: the rows bind
    bare, *_ = run(MPCWashout(MPCParams(box_margin=0.0)), cue, 1600)
    assert np.maximum(bare - TABLE4.pos_max, TABLE4.pos_min - bare).max() > -0.5 * margin


def test_rods_bind_for_large_inputs() -> None:
    """Without rod rows the same run leaves the rod stroke; with them it does not."""
    free = MPCWashout(MPCParams(rods=False))
    run(free, violent_cue, 500)
    assert free.stats.max_rod_violation_m > 0.01
    held = MPCWashout()
    poses, *_ = run(held, violent_cue, 500)
    ll = leg_lengths(poses)
    assert held.stats.max_rod_violation_m == 0.0
    # ... and it uses the stroke up to its margin (the rows bind, they are not just slack)
    reach = held.params.rod_margin_m + 0.01
    assert ll.max() > GEOMETRY.rod_max_m - reach or ll.min() < GEOMETRY.rod_min_m + reach


def test_deterministic() -> None:
    a = run(MPCWashout(), violent_cue, 300)
    b = run(MPCWashout(), violent_cue, 300)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_sustained_force_rendered_by_tilt_within_rate_threshold() -> None:
    f_sus = 1.5  # m/s^2 forward, held 30 s
    tilt_target = f_sus / 9.80665  # small-angle pitch that renders it

    def cue(t: float):
        return np.array([f_sus * (t >= 1.0), 0.0, 0.0]), np.zeros(3)

    thr = TABLE1.omega_rad_s[1]
    # Heavy weight on the perceived-rate channels: tilt slowly, below the pitch-rate threshold.
    wash = (1.0, 1.0, 1.0, 0.01, 0.01, 1.0)
    slow = MPCWashout(MPCParams(q=(1, 1, 1, 20, 20, 20), w_pos=wash))
    poses, _, _, y, r = run(slow, cue, 3000)
    assert np.max(np.abs(y[:, 4])) < thr  # perceived pitch rate never above threshold
    assert poses[-1, 4] > 0.3 * tilt_target  # nose up: tilt coordination discovered
    sustained = slice(1500, None)
    assert np.sqrt(np.mean((y[sustained, 0] - r[sustained, 0]) ** 2)) < 0.8 * np.sqrt(
        np.mean(r[sustained, 0] ** 2)
    )
    # Light rate weight: full tilt, perceived pitch rate above threshold.
    fast = MPCWashout(MPCParams(q=(1, 1, 1, 0.1, 0.1, 0.1), w_pos=wash))
    poses, _, _, y, _ = run(fast, cue, 2000)
    assert abs(poses[-1, 4] - tilt_target) < 0.05 * tilt_target
    assert np.max(np.abs(y[:, 4])) > thr


# ------------------------------------------------------------------------------------------
# Fallbacks
# ------------------------------------------------------------------------------------------
class FlakyBackend:
    """Wraps a backend; fails (or raises) on chosen solve calls."""

    def __init__(self, fail_calls: set[int], raise_calls: set[int] = frozenset()) -> None:
        self.inner = DaqpBackend()
        self.name = "flaky"
        self.fail_calls = fail_calls
        self.raise_calls = raise_calls
        self.calls = 0

    def reset(self) -> None:
        self.inner.reset()
        self.calls = -1  # the warm-up solve in reset() is call -1

    def solve(self, *args, **kw) -> QPResult:
        k = self.calls
        self.calls += 1
        if k in self.raise_calls:
            raise RuntimeError("injected")
        if k in self.fail_calls:
            return QPResult(None, "failed" if k % 2 else "infeasible", 0, 0.0)
        return self.inner.solve(*args, **kw)


def test_forced_failures_keep_loop_running_and_in_limits() -> None:
    fails = set(range(100, 104)) | set(range(250, 450)) | {600, 602, 604}
    backend = FlakyBackend(fails, raise_calls={300, 700})
    # the fallback chain itself: no soft QP to rescue the injected "infeasible" solves, and
    # one weight set (the violent cue reads as rough air, whose set has its own backend)
    mpc = MPCWashout(MPCParams(soft_price=None, rough_enter_thr=math.inf), backend=backend)
    poses, vels, accs, _, _ = run(mpc, violent_cue, 800)
    st = mpc.stats
    n_bad = st.fallbacks["failed"] + st.fallbacks["infeasible"]
    # Every injected failure is counted (plus the violent cue's own few infeasible QPs).
    assert len(fails - {300}) <= n_bad < len(fails - {300}) + 80
    assert st.fallbacks["error"] == 2
    assert st.fallbacks["shifted"] > 0 and st.fallbacks["brake"] > 0
    assert st.fallbacks["shifted"] + st.fallbacks["brake"] == n_bad + 2
    tol = 1e-6
    assert np.all(poses >= TABLE4.pos_min - tol) and np.all(poses <= TABLE4.pos_max + tol)
    assert np.all(np.abs(vels) <= TABLE4.vel_max + tol)
    assert np.all(np.abs(accs) <= TABLE4.acc_max + tol)
    ll = leg_lengths(poses)
    assert ll.min() >= GEOMETRY.rod_min_m and ll.max() <= GEOMETRY.rod_max_m
    # The long outage braked the platform toward neutral.
    assert np.max(np.abs(poses[449])) < np.max(np.abs(poses[250]))
    # ... with its critically damped law: from (x0, v0) at the outage start, after t seconds
    # |v| <= (|v0| + w (|v0| + w |x0|) t) exp(-w t) per DOF (w = brake_omega_rad_s).
    w, t = mpc.params.brake_omega_rad_s, 199 * DT
    x0, v0 = np.abs(poses[249]), np.abs(vels[249])
    bound = (v0 + w * (v0 + w * x0) * t) * np.exp(-w * t)
    assert np.all(np.abs(vels[449]) <= bound + 1e-3), (vels[449], bound)


def test_failed_and_infeasible_hard_solves_are_replanned_soft() -> None:
    """A hard solve the solver gives up on (DAQP cycling on degenerate rows) is re-planned as
    the soft QP like an infeasible one, not coasted on a shifted plan."""
    backend = FlakyBackend({50, 51, 52, 53})  # odd calls "failed", even "infeasible"
    mpc = MPCWashout(MPCParams(rough_enter_thr=math.inf), backend=backend)
    run(mpc, violent_cue, 100)
    st = mpc.stats
    assert st.soft_solves >= 4
    assert sum(st.fallbacks.values()) == 0


def test_overrun_counts_and_falls_back() -> None:
    class Slow(FlakyBackend):
        """Every third solve is late; counts the late ones that would otherwise be accepted."""

        def reset(self) -> None:
            super().reset()
            self.slow, self.warm = 0, True  # the warm-up solve after reset is not timed

        def solve(self, *args, **kw) -> QPResult:
            res = super().solve(*args, **kw)
            late = self.calls % 3 == 0 and not self.warm
            self.warm = False
            self.slow += late and res.status == "optimal"  # a failure is counted as such
            return dataclasses.replace(res, solve_time_s=1.0 if late else 0.0)

    backend = Slow(set())
    mpc = MPCWashout(MPCParams(time_budget_s=0.005), backend=backend)
    run(mpc, violent_cue, 90)
    fb = mpc.stats.fallbacks
    assert backend.slow >= 25
    assert fb["overrun"] == backend.slow
    assert fb["shifted"] + fb["brake"] == fb["overrun"] + fb["infeasible"] + fb["failed"]


def test_bad_input_is_counted_not_raised() -> None:
    mpc = MPCWashout()
    mpc.reset(CueSample(0.0, ONE_G_MPS2.copy(), np.zeros(3)))
    c = mpc.step(CueSample(0.01, np.array([np.nan, 0.0, -9.8]), np.zeros(3)))
    assert np.all(np.isfinite(c.pose))
    assert mpc.stats.fallbacks["bad_input"] == 1


# ------------------------------------------------------------------------------------------
# Solvers agree
# ------------------------------------------------------------------------------------------
class Recorder(DaqpBackend):
    """The default backend, recording every QP it is given."""

    def __init__(self) -> None:
        super().__init__()
        self.qps = []

    def solve(self, h, f, a, bl, bu, lb, ub, a_changed, a_static_rows=0, **kw):
        self.qps.append((h, f.copy(), a.copy(), bl.copy(), bu.copy(), lb, ub))
        return super().solve(h, f, a, bl, bu, lb, ub, a_changed, a_static_rows, **kw)


def _backends_agree_on_the_applied_input(backends) -> None:
    rec = Recorder()
    run(MPCWashout(backend=rec), violent_cue, 300)
    qps = rec.qps[50::25]
    ref = None
    for backend in backends:
        xs = []
        for k, (h, f, a, bl, bu, lb, ub) in enumerate(qps):
            res = backend.solve(h, f, a, bl, bu, lb, ub, k > 0, 0)
            assert res.status == "optimal", backend.name
            assert np.all(a @ res.x >= bl - 1e-5) and np.all(a @ res.x <= bu + 1e-5)
            xs.append(res.x[:6])
        xs = np.array(xs)
        if ref is None:
            ref = xs
        # Same applied first input (not only the same objective) to 1e-6 of the Table 4 range
        # (needs DAQP primal_tol 1e-9: at 1e-6 the flat directions moved it by 1e-3).
        assert np.max(np.abs(xs - ref) / TABLE4.acc_max) < 1e-6, backend.name


def test_backends_agree_on_the_applied_input() -> None:
    _backends_agree_on_the_applied_input(
        (DaqpBackend(), DaqpBackend(ldp=False), DaqpBackend(warm=False))
    )


def test_quadprog_agrees_with_daqp_on_the_applied_input() -> None:
    pytest.importorskip("qpsolvers")
    pytest.importorskip("quadprog")
    from tools.qp_compare import QpsolversBackend

    _backends_agree_on_the_applied_input((DaqpBackend(), QpsolversBackend("quadprog")))


def test_preview_not_worse_than_causal_on_a_step() -> None:
    from stewart_twin.cues import AircraftCues

    t = np.arange(0.0, 8.0, DT)
    f = np.tile(ONE_G_MPS2, (t.size, 1))
    f[(t > 2.0) & (t < 4.0), 0] += 3.0
    w = np.zeros((t.size, 3))
    w[(t > 3.0) & (t < 3.8), 0] = 0.3
    cues = AircraftCues("step", t, f, w)

    def cue(tt: float):
        k = int(round(tt / DT))
        return f[k] - ONE_G_MPS2, w[k]

    errs = {}
    for mode in ("causal", "preview"):
        mpc = MPCWashout(MPCParams(reference=mode), preview=cues)
        _, _, _, y, r = run(mpc, cue, t.size)
        errs[mode] = np.sqrt(np.mean(((y - r) / TABLE1.all6) ** 2))
    assert errs["preview"] < errs["causal"]


# ------------------------------------------------------------------------------------------
# Head lever arm, yaw frame, jerk cost, safety-layer consistency
# ------------------------------------------------------------------------------------------
def test_head_lever_arm_in_the_model() -> None:
    """Angular acceleration gives the head (1 m above the centre) specific force alpha x r."""
    from stewart_twin.platform.twin import HEAD_OFFSET_AIRCRAFT_M as TWIN_HEAD
    from stewart_twin.washout.platform_model import HEAD_OFFSET_AIRCRAFT_M, lever_arm_matrix

    assert np.array_equal(HEAD_OFFSET_AIRCRAFT_M, TWIN_HEAD)
    sys = platform_vestibular_model()
    ves = DEFAULT_MODEL.ss
    # pitch acceleration q_dot -> surge -h q_dot; roll acceleration p_dot -> sway +h p_dot
    assert np.allclose(sys.b[12:, 4], -ves.b[:, 0])
    assert np.allclose(sys.b[12:, 3], ves.b[:, 1])
    assert np.allclose(sys.b[12:, 5], 0.0)  # yaw about the vertical through the head: none
    r = np.array([0.3, -0.2, -1.0])
    alpha = np.array([0.7, -1.1, 0.4])
    assert np.allclose(lever_arm_matrix(r) @ alpha, np.cross(alpha, r))
    # Against exact rigid-body kinematics of a small pitch oscillation (first order).
    from stewart_twin.platform.head import head_motion
    from stewart_twin.washout.platform_model import linear_platform_cues

    t = np.arange(0.0, 4.0, DT)
    w = 2 * np.pi * 0.8
    pose, vel, acc = (np.zeros((t.size, 6)) for _ in range(3))
    a0 = np.radians(0.5)
    pose[:, 4], vel[:, 4], acc[:, 4] = (
        a0 * np.sin(w * t),
        a0 * w * np.cos(w * t),
        -a0 * w**2 * np.sin(w * t),
    )
    f_exact, _ = head_motion(pose, vel, acc, DT)
    f_lin, _ = linear_platform_cues(
        np.vstack([np.zeros((1, 6)), pose[:-1]]),
        np.vstack([np.zeros((1, 6)), vel[:-1]]),
        np.vstack([np.zeros((1, 6)), acc[:-1]]),
    )
    sl = slice(2, -2)
    lever = np.abs(a0 * w**2)  # amplitude of the lever-arm term (m/s^2), ~1.1 x the tilt term
    assert np.max(np.abs(f_exact[sl, 0] - f_lin[sl, 0])) < 0.02 * lever
    no_lever, _ = linear_platform_cues(
        np.vstack([np.zeros((1, 6)), pose[:-1]]),
        np.vstack([np.zeros((1, 6)), vel[:-1]]),
        np.vstack([np.zeros((1, 6)), acc[:-1]]),
        head_offset_m=np.zeros(3),
    )
    assert np.max(np.abs(f_exact[sl, 0] - no_lever[sl, 0])) > 0.9 * lever


def test_jerk_cost_equals_its_sum() -> None:
    from stewart_twin.washout.qp import jerk_cost

    mpc = MPCWashout()
    pred = mpc.problem.pred
    rng = np.random.default_rng(5)
    w = rng.uniform(0.1, 2.0, 6)
    h_add, g0 = jerk_cost(pred, w, DT)
    hold = np.bincount(pred.grid.move_of_interval, weights=pred.grid.intervals_s)
    tau = np.concatenate([[DT], hold[:-1]])
    for _ in range(3):
        u = rng.standard_normal(pred.n_u)
        up = rng.standard_normal(6)
        m = np.vstack([up, u.reshape(-1, 6)])
        direct = sum(np.sum(w * (m[j + 1] - m[j]) ** 2) / tau[j] for j in range(tau.size))
        quad = u @ h_add @ u - 2.0 * (g0 * up) @ u[:6] + np.sum(g0 * up * up)
        assert abs(direct - quad) < 1e-9 * max(1.0, direct)


def _sway_with_yaw(yaw_frame: bool) -> float:
    """Exact-kinematics sway specific force (RMS) for a held yaw-rate cue plus surge pulses."""
    from stewart_twin.platform.head import head_motion

    def cue(t: float):
        f = np.array([3.0 * np.sin(1.5 * t) * (t > 1.0), 0.0, 0.0])
        return f, np.array([0.0, 0.0, 0.25 * (t < 2.0)])

    mpc = MPCWashout(MPCParams(yaw_frame=yaw_frame))
    poses, vels, accs, _, _ = run(mpc, cue, 500)
    f, _ = head_motion(poses, vels, accs, DT)
    assert np.degrees(np.max(np.abs(poses[:, 5]))) > 10.0  # the platform did yaw
    return float(np.sqrt(np.mean(f[:, 1] ** 2)))


def test_yaw_frame_removes_surge_leak_into_sway() -> None:
    """Yawed platform, surge cue: the head feels Rz(-psi) a; planning in that frame keeps
    the sway channel quieter (measured 0.15 vs 0.31 m/s^2 RMS; the rest is the yaw washing
    back during the plan, which the frame holds at its present value)."""
    with_frame, without = _sway_with_yaw(True), _sway_with_yaw(False)
    assert with_frame < 0.6 * without, (with_frame, without)


def test_safety_layer_does_not_need_to_brake_the_mpc() -> None:
    """The MPC's rod margin, stopping envelope and leg rows keep its commands outside every
    leg-limit intervention of the safety layer (rods, leg speed); the old 0.01 m margin
    without them was braked on most steps of this violent run (measured 697 of 800)."""
    from stewart_twin.platform.safety import SafetyLayer, SafetyParams
    from stewart_twin.washout.base import PoseCommand

    def active(params: MPCParams) -> dict[str, int]:
        poses, vels, accs, _, _ = run(MPCWashout(params), violent_cue, 800)
        sl = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
        sl.reset()
        for k in range(800):
            sl.step(PoseCommand(poses[k], vels[k], accs[k]))
        return sl.steps_active

    new = active(MPCParams())
    assert new.get("rod_brake", 0) == 0 and new.get("leg_vel_limit", 0) == 0
    assert new.get("leg_backstop", 0) == 0 and new.get("rod_clip", 0) == 0
    # measured 2 before the rows carried J_dot v and the schedule took this cue as rough air
    assert new.get("leg_acc_limit", 0) == 0
    old = active(
        MPCParams(
            rod_margin_m=0.01,
            rod_margin_first_m=0.0,
            rod_brake_acc_mps2=None,
            leg_vel_max_mps=None,
            leg_acc_max_mps2=None,
        )
    )
    assert old.get("rod_brake", 0) > 100


def _band_noise(rms: float, n: int, seed: int = 7):
    """Band-limited (0.3-3 Hz) surge / sway noise of ``rms`` m/s^2 as a cue function."""
    from scipy.signal import butter, lfilter

    rng = np.random.default_rng(seed)
    b, a = butter(2, [0.3, 3.0], "bandpass", fs=1.0 / DT)
    noise = lfilter(b, a, rng.standard_normal((n, 2)), axis=0)
    noise *= rms / noise.std(axis=0)

    def cue(t: float):
        k = min(int(round(t / DT)), n - 1)
        return np.array([noise[k, 0], noise[k, 1], 0.0]), np.zeros(3)

    return cue


def test_broadband_forces_are_not_planned_as_sustained() -> None:
    """Band-limited (0.3-3 Hz) surge / sway noise of 1.2 m/s^2 RMS, like severe turbulence:
    held as sustained, each sample is worth a tilt (a rotational false cue) that the next
    reverses; with the sustained / transient split the linear model's perceived errors fall
    (measured: surge / sway 0.60 / 0.50 -> 0.15 / 0.14 m/s^2, roll / pitch 0.099 / 0.080 ->
    0.048 / 0.032 rad/s)."""
    n = 2000
    cue = _band_noise(1.2, n)
    err = {}
    one_set = {"rough_enter_thr": math.inf}
    for label, p in (
        ("split", MPCParams(causal_rough_thr=1.5, **one_set)),
        ("held", MPCParams(**one_set)),
    ):
        _, _, _, y, r = run(MPCWashout(p), cue, n)
        err[label] = np.sqrt(np.mean((y - r) ** 2, axis=0))
    assert np.all(err["split"][:2] < 0.5 * err["held"][:2]), err
    assert np.all(err["split"][3:5] < 0.7 * err["held"][3:5]), err


def test_leg_acceleration_rows_carry_the_jacobian_rate_term() -> None:
    """At a constant pose rate v the legs still accelerate, ``l'' = J_dot v`` (the second
    derivative of ``l(p + v t)``); the rows' estimate from the Jacobians at the neighbouring
    rod points of a straight trajectory matches it (central difference over the points'
    spacing: up to 0.15 s)."""

    mpc = MPCWashout()
    t_rod = mpc.problem.pred.grid.times_s[mpc.problem.rods.points]
    p0 = np.array([0.1, -0.05, 0.02, 0.05, -0.04, 0.1])
    v = np.array([0.6, -0.5, 0.3, 0.3, 0.25, -0.3])
    pbar = p0 + v * t_rod[:, None]
    _, jac = lengths_and_jacobian(pbar)
    drift = _drift(mpc, jac, np.tile(v, (t_rod.size, 1))).reshape(-1, 6)
    h = 1e-4
    pts = pbar[mpc._la_pt]
    exact = (leg_lengths(pts + v * h) - 2 * leg_lengths(pts) + leg_lengths(pts - v * h)) / h**2
    assert np.abs(exact).max() > 0.5  # a term worth modelling at these rates
    np.testing.assert_allclose(drift, exact, atol=0.06)
    np.testing.assert_allclose(drift[:2], exact[:2], atol=0.01)  # the executed moves: 10 ms
    held = _drift(mpc, np.repeat(jac[:1], t_rod.size, axis=0), np.zeros((t_rod.size, 6)))
    np.testing.assert_array_equal(held, 0.0)


# ------------------------------------------------------------------------------------------
# Rough-air gain schedule
# ------------------------------------------------------------------------------------------
def test_smooth_cues_never_leave_the_upset_weight_set() -> None:
    """The FAA-like test cue is far below the rough-air threshold: the schedule stays on the
    upset weights, bit-identical to a controller without a schedule."""
    mpc = MPCWashout(MPCParams())
    out = run(mpc, small_cue, 600)
    ref = run(MPCWashout(MPCParams(rough_enter_thr=math.inf)), small_cue, 600)
    assert mpc.stats.rough_steps == mpc.stats.rough_switches == 0
    for a, b in zip(out, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_rough_air_set_with_unit_factors_plans_like_one_controller() -> None:
    """With the rough-air set equal to the upset set (unit factors, a split threshold so high
    that its blend is 1, the same decays), switching sets changes nothing: the state handed
    to the rough-air controller and its plan handed back are exact."""
    cue = _band_noise(1.2, 800)
    same = MPCParams(
        rough_enter_thr=0.5,
        rough_leave_thr=0.4,
        rough_hold_s=0.5,
        rough_q_factor=1.0,
        rough_split_thr=1e150,
        rough_decay_s=MPCParams().causal_decay_s,
    )
    mpc = MPCWashout(same)
    out = run(mpc, cue, 800)
    ref = run(MPCWashout(MPCParams(rough_enter_thr=math.inf)), cue, 800)
    assert mpc.stats.rough_steps > 600 and mpc.stats.rough_switches == 1
    for a, b in zip(out, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-9)


def test_broadband_input_switches_to_the_rough_air_set_and_back() -> None:
    """Severe-turbulence-like noise (1.2 m/s^2 RMS, ~3.5 thresholds above 1 Hz) switches to
    the rough-air set once its roughness passes ``rough_enter_thr`` and the hold has passed,
    and back after the noise stops; the rough-air plan's rotational false cues are smaller
    than the upset set's, within every bound."""
    n_noise, n = 1500, 2500
    noise = _band_noise(1.2, n_noise)

    def cue(t: float):
        f, w = noise(t)
        return (f if t < n_noise * DT else np.zeros(3)), w

    prm = MPCParams()
    mpc = MPCWashout(prm)
    f0, w0 = cue(0.0)
    mpc.reset(CueSample(0.0, ONE_G_MPS2 + f0, w0))
    rough, poses = [], []
    for k in range(n):
        f, w = cue(k * DT)
        poses.append(mpc.step(CueSample(k * DT, ONE_G_MPS2 + f, w)).pose)
        rough.append(mpc._rough_on)
    rough = np.array(rough)
    on = np.flatnonzero(rough)
    assert mpc.stats.rough_switches == 2 and mpc.stats.rough_steps == on.size
    # step k is the (k+1)-th period since reset: not before the hold, soon after it
    assert prm.rough_hold_s - 1e-9 <= (on[0] + 1) * DT < 5.0
    # leaves once the noise stops and its 2 s mean square has decayed below the leave level
    assert n_noise * DT < on[-1] * DT < n_noise * DT + 6.0
    assert np.all(np.diff(on) == 1)  # one stretch: the hysteresis holds it
    ll = leg_lengths(np.array(poses))
    assert ll.min() >= GEOMETRY.rod_min_m and ll.max() <= GEOMETRY.rod_max_m
    assert mpc.stats.max_box_violation < 1e-6
    _, _, _, y, r = run(MPCWashout(prm), noise, n_noise)
    _, _, _, y1, r1 = run(MPCWashout(MPCParams(rough_enter_thr=math.inf)), noise, n_noise)
    k0 = on[0] + 100
    err = np.sqrt(np.mean((y[k0:] - r[k0:]) ** 2, axis=0))
    err1 = np.sqrt(np.mean((y1[k0:] - r1[k0:]) ** 2, axis=0))
    assert np.all(err[3:5] < 0.5 * err1[3:5]), (err, err1)


@pytest.mark.parametrize(
    "field,value",
    [
        ("rough_enter_thr", 0.0),
        ("rough_leave_thr", 5.0),
        ("rough_hold_s", -1.0),
        ("rough_q_factor", (1, 1, 1, 0, 1, 1)),
        ("rough_split_thr", math.inf),
        ("rough_decay_s", 0.0),
    ],
)
def test_rough_air_params_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        MPCParams(**{field: value})


def test_step_kernels_against_numpy() -> None:
    """The step's small kernels give the bits of their numpy expressions: the state's advance
    (input clipped, the head's yawed frame), the yaw-frame state, the plan's frame change, the
    gradient and the realised violations."""
    mpc = MPCWashout()
    rng = np.random.default_rng(3)
    lb, ub = mpc._u_range
    a0, b0 = mpc._a0, mpc._b0
    for _ in range(200):
        x = rng.normal(size=24) * 0.3
        u = rng.normal(size=6) * 8.0
        u[0] = ub[0]  # a tie with the bound
        xn, uc = _advance(a0, b0, x, u, lb, ub, True)
        u_ref = np.minimum(np.maximum(u, lb), ub)
        c, s = math.cos(-x[5]), math.sin(-x[5])
        u_head = u_ref.copy()
        u_head[:2] = [c * u_ref[0] - s * u_ref[1], s * u_ref[0] + c * u_ref[1]]
        x_ref = a0 @ x + b0 @ u_head
        x_ref[:12] += b0[:12] @ (u_ref - u_head)
        assert uc.tobytes() == u_ref.tobytes() and xn.tobytes() == x_ref.tobytes()
        xn, _ = _advance(a0, b0, x, u, lb, ub, False)
        assert xn.tobytes() == (a0 @ x + b0 @ u_ref).tobytes()
        xc, u_prev = _in_yaw_frame(x, u, True)
        xc_ref = x.copy()
        for i in (0, 6):
            xc_ref[i : i + 2] = [c * x[i] - s * x[i + 1], s * x[i] + c * x[i + 1]]
        assert xc.tobytes() == xc_ref.tobytes() and u_prev[2:].tobytes() == u[2:].tobytes()
        moves = rng.normal(size=mpc.problem.pred.n_u)
        cy, sy = math.cos(x[5]), math.sin(x[5])
        plan_ref = moves.copy()
        plan_ref[0::6] = cy * moves[0::6] - sy * moves[1::6]
        plan_ref[1::6] = sy * moves[0::6] + cy * moves[1::6]
        assert _moves_in_fixed_frame(moves, cy, sy).tobytes() == plan_ref.tobytes()
        fx, fr, fxr, fur, fut = mpc._gradient_maps
        xr, sus, cue = rng.normal(size=fxr.shape[1]), rng.normal(size=6), rng.normal(size=6)
        g0 = mpc._jerk_g0
        f = _gradient(fx, xc, ((fxr, xr), (fur, sus), (fut, cue - sus)), u, g0)
        f_ref = fx @ xc + fxr @ xr + fur @ sus
        f_ref += fut @ (cue - sus)
        f_ref[:6] -= g0 * u
        assert f.tobytes() == f_ref.tobytes()
        v_pos, v_vel, v_acc, v_rod, ll = _realised_violations(
            x, u, mpc._realised_bounds, GEOMETRY.ik_args
        )
        lim = mpc.limits
        assert v_pos == bound_violation(x[POS], lim.pos_min, lim.pos_max)
        assert v_vel == max(0.0, float(np.max(np.abs(x[VEL]) - lim.vel_max)))
        assert v_acc == max(0.0, float(np.max(np.abs(u) - lim.acc_max)))
        assert ll.tobytes() == leg_lengths(x[POS]).tobytes()
        over = np.maximum(GEOMETRY.rod_min_m - ll, ll - GEOMETRY.rod_max_m)
        assert v_rod == max(0.0, float(np.max(over)))
