"""DiscreteStateSpace.simulate equals stepping ``x[k+1] = A x[k] + B u[k]`` (diagonal A or not)."""

import numpy as np

from stewart_twin.perception.vestibular import DEFAULT_MODEL, DiscreteStateSpace


def _stepped(sysd, u, x0):
    x = np.array(x0, dtype=float)
    ys = []
    for uk in u:
        ys.append(sysd.c @ x + sysd.d @ uk)
        x = sysd.a @ x + sysd.b @ uk
    return np.array(ys)


def test_diagonal_simulate_equals_state_stepping():
    rng = np.random.default_rng(3)
    sysd = DEFAULT_MODEL.ss.discretize(0.01)
    assert np.array_equal(sysd.a, np.diag(np.diag(sysd.a)))  # the modal realisation
    u = rng.normal(size=(700, 6)) + np.array([0.0, 0.0, -9.80665, 0.0, 0.0, 0.0])
    x0 = rng.normal(size=sysd.a.shape[0])
    np.testing.assert_allclose(sysd.simulate(u, x0), _stepped(sysd, u, x0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        sysd.simulate(u), _stepped(sysd, u, np.zeros(sysd.a.shape[0])), rtol=1e-12, atol=1e-12
    )


def test_non_diagonal_and_non_finite_inputs_step_the_full_state():
    rng = np.random.default_rng(4)
    a = np.array([[0.9, 0.05], [0.0, 0.8]])
    sysd = DiscreteStateSpace(a, np.eye(2), np.eye(2), np.zeros((2, 2)), 0.01)
    u = rng.normal(size=(50, 2))
    np.testing.assert_allclose(sysd.simulate(u), _stepped(sysd, u, np.zeros(2)), rtol=1e-12)
    # A non-finite value reaches every state through A @ x (0 * inf = nan), as when stepping.
    diag = DiscreteStateSpace(np.diag([0.9, 0.8]), np.eye(2), np.eye(2), np.zeros((2, 2)), 0.01)
    x0 = np.array([np.inf, 1.0])
    u[10, 0] = np.inf
    with np.errstate(invalid="ignore"):
        for args in ((u, None), (u[:5] * 0.0, x0)):
            got = diag.simulate(*args)
            want = _stepped(diag, args[0], np.zeros(2) if args[1] is None else args[1])
            np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
            np.testing.assert_array_equal(got[~np.isnan(got)], want[~np.isnan(want)])


def test_empty_input():
    sysd = DEFAULT_MODEL.ss.discretize(0.01)
    assert sysd.simulate(np.zeros((0, 6))).shape == (0, 6)
