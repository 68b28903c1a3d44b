"""The soft-constrained QP (stewart_twin.washout.soft_qp) against closed-form optima.

With one row per group the group slack is the row's own slack.
"""

import numpy as np
import pytest

from stewart_twin.washout.soft_qp import _SLACK_EPS, solve_soft

INF = np.inf


def _one(bl, bu, w, lb=-10.0, ub=10.0):
    return solve_soft(
        np.eye(1),
        np.zeros(1),
        np.ones((len(bl), 1)),
        np.array(bl, float),
        np.array(bu, float),
        np.array([lb]),
        np.array([ub]),
        np.arange(len(bl)),
        np.array(w, float),
    )


def test_price_above_the_multiplier_is_exact() -> None:
    # min u^2/2 s.t. u >= 2: optimum u = 2, multiplier 2; a price of 10 keeps the row exactly
    r = _one([2.0], [INF], [10.0])
    assert r.status == "optimal"
    assert r.x[0] == pytest.approx(2.0, abs=1e-6)
    assert r.max_slack == pytest.approx(0.0, abs=1e-6)


def test_price_below_the_multiplier_relaxes() -> None:
    # price 1 < multiplier 2: minimise u^2/2 + s + eps s^2/2 with s = 2 - u
    # -> u = (1 + 2 eps) / (1 + eps), about 1: the row gives way
    r = _one([2.0], [INF], [1.0])
    eps = _SLACK_EPS  # relative to max |H| = 1
    u = (1.0 + 2.0 * eps) / (1.0 + eps)
    assert r.x[0] == pytest.approx(u, abs=1e-8)
    assert r.slack[0] == pytest.approx(2.0 - u, abs=1e-8)


def test_contradictory_rows_take_the_least_slack() -> None:
    # u >= 2 and u <= 1 cannot both hold; equal prices: total slack 1 whatever u in [1, 2], and
    # the quadratic picks u = 1 (slack on the first row)
    r = _one([2.0, -INF], [INF, 1.0], [10.0, 10.0])
    assert r.x[0] == pytest.approx(1.0, abs=1e-5)
    assert r.slack.sum() == pytest.approx(1.0, abs=1e-5)
    assert r.slack[0] == pytest.approx(1.0, abs=1e-5)


def test_one_group_slack_is_the_largest_violation() -> None:
    # u >= 2 and u >= 3 share one slack; hard u <= 1: the slack is the larger shortfall, 2
    r = solve_soft(
        np.eye(1),
        np.zeros(1),
        np.ones((2, 1)),
        np.array([2.0, 3.0]),
        np.array([INF, INF]),
        np.array([-10.0]),
        np.array([1.0]),
        np.array([0, 0]),
        np.array([1e3]),
    )
    assert r.x[0] == pytest.approx(1.0, abs=1e-6)
    assert r.slack[0] == pytest.approx(2.0, abs=1e-4)


def test_hard_bounds_always_hold() -> None:
    # the row asks u >= 5 at any price, the actuator bound says u <= 1
    r = _one([5.0], [INF], [1e4], ub=1.0)
    assert r.x[0] <= 1.0 + 1e-8
    assert r.slack[0] == pytest.approx(4.0, abs=1e-4)


def test_feasible_problem_matches_the_hard_optimum() -> None:
    rng = np.random.default_rng(3)
    n, m = 8, 12
    q = rng.standard_normal((n, n))
    h = q @ q.T + n * np.eye(n)
    f = rng.standard_normal(n)
    a = rng.standard_normal((m, n))
    x_free = np.linalg.solve(h, -f)
    v = a @ x_free
    bl, bu = v - 5.0, v + 5.0  # far from the optimum: these rows stay inactive
    bu[0] = v[0] - 0.5  # one active row
    bl[0] = -INF
    groups = np.zeros(m, dtype=int)  # one slack for all rows: exact above the multiplier sum
    r = solve_soft(h, f, a, bl, bu, -10 * np.ones(n), 10 * np.ones(n), groups, np.array([1e3]))
    # KKT of the hard problem with row 0 active: h x + f + mu a0 = 0, a0 x = bu0
    a0 = a[0]
    hinv_a0 = np.linalg.solve(h, a0)
    mu = (a0 @ x_free - bu[0]) / (a0 @ hinv_a0)
    x_hard = x_free - mu * hinv_a0
    assert mu > 0
    np.testing.assert_allclose(r.x, x_hard, atol=1e-6)
    assert r.max_slack < 1e-6
