"""Optimal bound: a correct QP solver, a feasible trajectory, never beaten by causal washouts."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from stewart_twin import registry
from stewart_twin.analysis.horizon import Rows, solve_conic
from stewart_twin.analysis.optimal import (
    OptimalSettings,
    OptimalWashout,
    linear_score,
    model_trajectory,
    score_bound,
    trajectory_cost,
)
from stewart_twin.core.limits import TABLE4
from stewart_twin.cues.base import CueSample
from stewart_twin.platform.kinematics import GEOMETRY, leg_lengths
from stewart_twin.washout.classical import ClassicalParams, classical_commands
from stewart_twin.washout.mpc import MPCParams, MPCWashout, perceived_reference
from tests.test_tuning import synthetic_cues

DT = 0.01


def test_conic_solver_matches_quadprog_on_random_qp() -> None:
    quadprog = pytest.importorskip("quadprog")
    rng = np.random.default_rng(0)
    n, me, mi = 30, 8, 40
    m = rng.normal(size=(n, n))
    p = m @ m.T + 0.1 * np.eye(n)
    c = rng.normal(size=n)
    a = rng.normal(size=(me, n))
    b = rng.normal(size=me)
    g = rng.normal(size=(mi, n))
    h = rng.uniform(0.1, 1.0, mi) + g @ np.linalg.lstsq(a, b, rcond=None)[0]
    rows = Rows(sp.csc_matrix(g), np.full(mi, -np.inf), h)
    res = solve_conic(sp.csc_matrix(p), c, (sp.csc_matrix(a), b), rows, tol=1e-10)
    assert res.solved
    # quadprog: min 0.5 x'Gx - a'x s.t. C'x >= b, first meq equalities
    x_qp = quadprog.solve_qp(p, -c, -np.vstack([-a, g]).T, -np.concatenate([-b, h]), meq=me)[0]
    assert np.max(np.abs(res.x - x_qp)) < 1e-6
    assert np.max(g @ res.x - h) < 1e-8


@pytest.fixture(scope="module")
def scenario():
    cues = synthetic_cues(duration_s=12.0, scale=1.3)
    opt = OptimalWashout(cues, dt_s=DT)
    return cues, opt


def run_washout(w, cues):
    w.reset(cues.sample(0))
    out = [
        w.step(CueSample(float(cues.t_s[k]), cues.f_mps2[k], cues.omega_rad_s[k]))
        for k in range(len(cues))
    ]
    return (
        np.array([c.pose for c in out]),
        np.array([c.vel for c in out]),
        np.array([c.acc for c in out]),
    )


def test_trajectory_respects_every_bound(scenario) -> None:
    cues, opt = scenario
    r = opt.result
    pose, vel, acc = run_washout(opt, cues)
    assert pose.shape == (len(cues), 6)
    tol = 1e-7
    assert np.all(pose >= TABLE4.pos_min - tol) and np.all(pose <= TABLE4.pos_max + tol)
    assert np.all(np.abs(vel) <= TABLE4.vel_max + tol)
    assert np.all(np.abs(acc) <= TABLE4.acc_max + tol)
    ll = leg_lengths(pose)
    assert ll.min() >= GEOMETRY.rod_min_m and ll.max() <= GEOMETRY.rod_max_m
    assert r.rod_violation_m == 0.0 and r.box_violation <= tol
    # the rods really bind in this scenario (else the test shows nothing about them): the
    # closest leg comes within 5 mm of the MPC's configured rod margin
    assert r.rod_margin_used_m < MPCParams().rod_margin_m + 0.005


def test_replay_is_the_models_own_trajectory(scenario) -> None:
    cues, opt = scenario
    pose, vel, acc = run_washout(opt, cues)
    states = model_trajectory(acc, DT)
    assert np.max(np.abs(states[:, :6] - pose)) < 1e-9
    assert np.max(np.abs(states[:, 6:12] - vel)) < 1e-9


def test_cost_not_above_causal_mpc_closed_loop(scenario) -> None:
    cues, opt = scenario
    prm = MPCParams()
    w = prm.cost_weights()
    _, ref = perceived_reference(cues, DT)
    n = len(cues)
    ref_pts = ref[np.minimum(np.arange(1, n + 1), n - 1)]
    _, _, acc_opt = run_washout(opt, cues)
    wj = prm.jerk_weights()
    j_opt = trajectory_cost(w, DT, model_trajectory(acc_opt, DT), acc_opt, ref_pts, wj)
    _, _, acc_mpc = run_washout(MPCWashout(prm, dt_s=DT), cues)
    j_mpc = trajectory_cost(w, DT, model_trajectory(acc_mpc, DT), acc_mpc, ref_pts, wj)
    assert j_opt <= j_mpc
    # the offline solve's own cost (grid quadrature) agrees with the fine-grid evaluation
    assert abs(opt.result.cost - j_opt) / j_opt < 0.05


def test_score_never_worse_than_causal_washouts_in_linear_model(scenario) -> None:
    cues, opt = scenario
    s_opt, _ = linear_score(cues, *run_washout(opt, cues), DT)
    s_mpc, _ = linear_score(cues, *run_washout(MPCWashout(dt_s=DT), cues), DT)
    s_cls, _ = linear_score(
        cues, *classical_commands(ClassicalParams(), cues.f_mps2, cues.omega_rad_s, DT), DT
    )
    assert s_opt <= s_mpc
    assert s_opt <= s_cls


def test_settings_validation_and_registration() -> None:
    with pytest.raises(ValueError, match="input_dt_s"):
        OptimalSettings(input_dt_s=0.0)
    with pytest.raises(ValueError, match="n_solves"):
        OptimalSettings(n_solves=0)

    assert "optimal" in registry.WASHOUTS


def test_trajectory_cost_jerk_term_is_the_mpc_rectangle_rule() -> None:
    w = MPCParams().cost_weights()
    wj = np.array([2.0, 0, 0, 0, 0, 0])
    u = np.zeros((6, 6))
    u[1:4, 0] = 1.0  # 0 -> 1 after one hold of h, held 3 h, back to 0
    x = np.zeros((6, 24))
    base = trajectory_cost(w, 0.05, x, u, np.zeros((6, 6)))
    j = trajectory_cost(w, 0.05, x, u, np.zeros((6, 6)), wj) - base
    assert j == pytest.approx(2.0 * (1.0 / 0.05 + 1.0 / 0.15), rel=1e-12)
    # the same piecewise-constant input sampled 5x finer costs the same jerk
    fine = np.repeat(u, 5, axis=0)
    xf = np.zeros((30, 24))
    basef = trajectory_cost(w, 0.01, xf, fine, np.zeros((30, 6)))
    jf = trajectory_cost(w, 0.01, xf, fine, np.zeros((30, 6)), wj) - basef
    assert jf == pytest.approx(2.0 * (1.0 / 0.05 + 1.0 / 0.15), rel=1e-12)


def test_score_bound_is_below_every_washout_in_the_linear_model(scenario) -> None:
    cues, opt = scenario
    b = score_bound(cues, dt_s=DT, iterations=2)
    s_opt, _ = linear_score(cues, *run_washout(opt, cues), DT)
    s_mpc, _ = linear_score(cues, *run_washout(MPCWashout(dt_s=DT), cues), DT)
    s_cls, _ = linear_score(
        cues, *classical_commands(ClassicalParams(), cues.f_mps2, cues.omega_rad_s, DT), DT
    )
    assert b.score <= s_opt <= s_mpc and b.score <= s_cls
    assert b.score == min(b.history) and len(b.history) == 3
    # it is a real trajectory within every limit, and replays as such
    r = b.result
    assert r.rod_violation_m == 0.0 and r.box_violation <= 1e-7
    pose, _, _ = run_washout(OptimalWashout(cues, dt_s=DT, result=r), cues)
    assert np.array_equal(pose, r.pose)
    with pytest.raises(ValueError, match="iterations"):
        score_bound(cues, iterations=-1)
