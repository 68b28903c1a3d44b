"""Vestibular model (stewart_twin.perception.vestibular) against the formulas of eqs 16-21."""

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_twin.core.frames import GRAVITY_MPS2, gravity_specific_force_body
from stewart_twin.perception.vestibular import (
    TABLE1,
    TILT_MATRIX,
    VestibularModel,
    VestibularParams,
    perceive,
)

ICAO_RAD_S = np.array(
    [0.100, 0.158, 0.251, 0.398, 0.631, 1.000, 1.585, 2.512, 3.981, 6.310, 10.0, 15.85]
)
MODEL = VestibularModel()
G = GRAVITY_MPS2


def _eq16(w):
    s = 1j * w
    return 5.73 * 80.0 * s / ((1 + 80.0 * s) * (1 + 5.73 * s))


def _eq17(w):
    s = 1j * w
    return 0.4 * (1 + 10.0 * s) / ((1 + 5.0 * s) * (1 + 0.016 * s))


def test_canal_and_otolith_frequency_response_match_eqs_16_17():
    h = MODEL.ss.freqresp(ICAO_RAD_S)  # (12, 6, 6)
    for i in range(3):
        np.testing.assert_allclose(h[:, i, i], _eq17(ICAO_RAD_S), rtol=1e-9, atol=0)
        np.testing.assert_allclose(h[:, 3 + i, 3 + i], _eq16(ICAO_RAD_S), rtol=1e-9, atol=0)
    # No cross-coupling between channels.
    off = h.copy()
    for i in range(6):
        off[:, i, i] = 0.0
    assert np.max(np.abs(off)) == 0.0
    # The SISO pieces and the formula methods agree too.
    np.testing.assert_allclose(
        MODEL.canal.freqresp(ICAO_RAD_S)[:, 0, 0], _eq16(ICAO_RAD_S), rtol=1e-9, atol=0
    )
    np.testing.assert_allclose(MODEL.canal_tf(1j * ICAO_RAD_S), _eq16(ICAO_RAD_S), rtol=1e-12)
    np.testing.assert_allclose(MODEL.otolith_tf(1j * ICAO_RAD_S), _eq17(ICAO_RAD_S), rtol=1e-12)


def test_dc_gains():
    dc = MODEL.ss.dc_gain()
    np.testing.assert_allclose(np.diag(dc)[:3], 0.4, rtol=1e-12)
    np.testing.assert_allclose(np.diag(dc)[3:], 0.0, atol=1e-12)
    np.testing.assert_allclose(dc - np.diag(np.diag(dc)), 0.0, atol=0)


def _canal_step(t, k=5.73, tl=80.0, ts=5.73):
    # (K/ts) s / ((s + a)(s + b)) times 1/s, a = 1/tl, b = 1/ts.
    a, b = 1 / tl, 1 / ts
    return (k / ts) * (np.exp(-a * t) - np.exp(-b * t)) / (b - a)


def _otolith_step(t, k=0.4, ta=10.0, tl=5.0, ts=0.016):
    # K/(tl ts) (ta s + 1) / (s (s + a)(s + b)): residues at 0, -a, -b.
    a, b = 1 / tl, 1 / ts
    c = k / (tl * ts)
    return c * (
        1 / (a * b)
        + (1 - ta * a) / (-a * (b - a)) * np.exp(-a * t)
        + (1 - ta * b) / (-b * (a - b)) * np.exp(-b * t)
    )


@pytest.mark.parametrize("dt_s", [0.001, 0.01, 0.05, 0.3])
def test_zoh_equals_analytic_step_response_at_samples(dt_s):
    n = int(round(60.0 / dt_s))
    t = np.arange(n) * dt_s
    u = np.zeros((n, 6))
    u[:, 0] = 1.0  # surge specific-force step at t = 0
    u[:, 4] = 1.0  # pitch-rate step at t = 0
    y = MODEL.ss.discretize(dt_s).simulate(u)
    np.testing.assert_allclose(y[:, 0], _otolith_step(t), rtol=0, atol=1e-10)
    np.testing.assert_allclose(y[:, 4], _canal_step(t), rtol=0, atol=1e-10)
    # Sanity of the analytic formulas themselves: canal starts at 0, otolith at 0 and tends to 0.4.
    assert _canal_step(0.0) == 0.0
    assert abs(_otolith_step(0.0)) < 1e-12
    assert abs(_otolith_step(1e4) - 0.4) < 1e-12


def test_discrete_frequency_response_matches_scipy_zoh():
    dt_s = 0.01
    sysd = MODEL.ss.discretize(dt_s)
    ref = scipy.signal.cont2discrete(
        (MODEL.otolith.a, MODEL.otolith.b, MODEL.otolith.c, MODEL.otolith.d), dt_s, method="zoh"
    )
    num, den = scipy.signal.ss2tf(*ref[:4])
    _, h_ref = scipy.signal.freqz(num[0], den, worN=ICAO_RAD_S * dt_s)
    np.testing.assert_allclose(sysd.freqresp(ICAO_RAD_S)[:, 0, 0], h_ref, rtol=1e-7)
    # and the discrete response approaches the continuous one well below Nyquist
    hc = MODEL.ss.freqresp(ICAO_RAD_S[:6])
    hd = sysd.freqresp(ICAO_RAD_S[:6])
    assert np.max(np.abs(hd[:, 0, 0] - hc[:, 0, 0]) / np.abs(hc[:, 0, 0])) < 0.01


def test_otolith_cannot_tell_tilt_from_acceleration():
    """Sustained pitch tilt theta feels exactly like a forward acceleration g*theta (eq 20)."""
    dt_s = 0.01
    n = 8000
    theta_rad = np.radians(8.0)
    aug = MODEL.tilt_augmented().discretize(dt_s)
    # Tilt ramp at 2 deg/s (below the 3 deg/s pitch threshold) then hold.
    q = np.zeros(n)
    ramp_n = int(round(4.0 / dt_s))
    q[:ramp_n] = theta_rad / (ramp_n * dt_s)
    u_tilt = np.zeros((n, 6))
    u_tilt[:, 4] = q
    y_tilt = aug.simulate(u_tilt)
    # The same specific force produced by a level head accelerating: a(t) = g * theta(t).
    # Step case (exact for all t): a tilt theta held from t = 0 versus an acceleration step.
    u_acc = np.zeros((n, 6))
    y_step_tilt = aug.simulate(np.zeros((n, 6)), x0=np.r_[np.zeros(12), 0.0, theta_rad, 0.0])
    u_acc[:, 0] = G * theta_rad
    y_step_acc = MODEL.ss.discretize(dt_s).simulate(u_acc)
    np.testing.assert_allclose(y_step_tilt[:, 0], y_step_acc[:, 0], rtol=1e-12, atol=1e-14)
    # Ramp case: in steady state the perceived surge is 0.4 g theta in both cases.
    np.testing.assert_allclose(y_tilt[-1, 0], 0.4 * G * theta_rad, rtol=1e-3)
    assert y_tilt[-1, 0] > 0.0  # nose-up is felt as forward acceleration (f_x > 0)
    # Nonlinear check: the gravity vector of a tilted head vs a level head accelerating at
    # g sin(theta): the otolith surge channel sees the same input, hence the same output.
    f_tilt = np.tile(gravity_specific_force_body([0.0, theta_rad, 0.0]), (n, 1))
    f_acc = np.tile([G * np.sin(theta_rad), 0.0, -G], (n, 1))
    w = np.zeros((n, 3))
    p_tilt = perceive(f_tilt, w, dt_s)
    p_acc = perceive(f_acc, w, dt_s)
    np.testing.assert_allclose(p_tilt.f_mps2[:, 0], p_acc.f_mps2[:, 0], rtol=1e-12)
    np.testing.assert_allclose(p_tilt.f_mps2[-1, 0], 0.4 * G * np.sin(theta_rad), rtol=1e-9)


def test_tilt_matrix_signs_match_gravity_vector():
    small = 1e-4
    for euler in ([small, 0.0, 0.0], [0.0, small, 0.0]):
        f = gravity_specific_force_body(euler) - np.array([0.0, 0.0, -G])
        np.testing.assert_allclose(TILT_MATRIX @ np.array(euler), f, atol=1e-7)
    assert TILT_MATRIX[0, 1] == G and TILT_MATRIX[1, 0] == -G


def test_tilt_augmented_rate_reaches_canals():
    aug = MODEL.tilt_augmented()
    w = np.array([0.5])
    h = aug.freqresp(w)[0]
    np.testing.assert_allclose(h[4, 4], _eq16(w)[0], rtol=1e-9)
    # pitch rate -> perceived surge through the tilt integrator: otolith(s) * g / s
    np.testing.assert_allclose(h[0, 4], _eq17(w)[0] * G / (1j * w[0]), rtol=1e-9)
    np.testing.assert_allclose(h[1, 3], _eq17(w)[0] * -G / (1j * w[0]), rtol=1e-9)


def test_adapted_start_has_no_transient():
    n = 2000
    f = np.tile([0.0, 0.0, -G], (n, 1))
    w = np.zeros((n, 3))
    p = perceive(f, w, 0.01)
    np.testing.assert_allclose(p.f_mps2, np.tile([0.0, 0.0, -0.4 * G], (n, 1)), atol=1e-12)
    np.testing.assert_allclose(p.omega_rad_s, 0.0, atol=1e-15)
    # The zero-initialised filter would invent a transient that no one felt.
    p0 = perceive(f, w, 0.01, adapted=False)
    assert abs(p0.f_mps2[0, 2]) < 1e-12 and abs(p0.f_mps2[-1, 2] + 0.4 * G) < 0.5


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-30, 30), min_size=3, max_size=3),
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
)
def test_adapted_to_any_constant_input(f0, w0):
    n = 200
    f = np.tile(f0, (n, 1))
    w = np.tile(w0, (n, 1))
    p = perceive(f, w, 0.02)
    np.testing.assert_allclose(p.f_mps2, np.tile(0.4 * np.array(f0), (n, 1)), atol=1e-9)
    np.testing.assert_allclose(p.omega_rad_s, 0.0, atol=1e-9)


def test_table1_thresholds():
    np.testing.assert_allclose(TABLE1.f_mps2, [0.17, 0.17, 0.28])
    np.testing.assert_allclose(np.degrees(TABLE1.omega_rad_s), [3.6, 3.0, 2.6])
    assert TABLE1.all6.shape == (6,)


def test_params_validation_and_degenerate_cancellation():
    with pytest.raises(ValueError, match="canal_gain"):
        VestibularParams(canal_gain=-1.0)
    with pytest.raises(ValueError, match="otolith_tau_short_s"):
        VestibularParams(otolith_tau_short_s=float("nan"))
    with pytest.raises(ValueError, match="differ"):
        VestibularParams(canal_tau_long_s=5.73)
    # tau_lead == tau_long cancels a pole: realisation must stay finite and exact.
    m = VestibularModel(VestibularParams(otolith_tau_lead_s=5.0))
    assert np.all(np.isfinite(m.ss.a)) and np.all(np.isfinite(m.ss.c))
    np.testing.assert_allclose(
        m.ss.freqresp(ICAO_RAD_S)[:, 0, 0], m.otolith_tf(1j * ICAO_RAD_S), rtol=1e-9
    )


def test_perceive_input_checks():
    with pytest.raises(ValueError):
        perceive(np.zeros((5, 2)), np.zeros((5, 3)), 0.01)
    with pytest.raises(ValueError):
        perceive(np.full((5, 3), np.nan), np.zeros((5, 3)), 0.01)
    with pytest.raises(ValueError):
        MODEL.ss.discretize(0.0)
    assert perceive(np.zeros((0, 3)), np.zeros((0, 3)), 0.01).f_mps2.shape == (0, 3)
