"""The MPC's causal cue split: sustained / transient parts against their formulas."""

from __future__ import annotations

import math

import numpy as np

from stewart_twin.perception.vestibular import TABLE1
from stewart_twin.platform.safety.monitor import InterventionLog
from stewart_twin.washout.cue_split import CueSplit

DT = 0.01
THR = TABLE1.all6


def split(tau: float = 3.0, r0: float = 1.5) -> CueSplit:
    return CueSplit(DT, np.full(6, tau), np.full(6, r0), THR)


def test_a_held_cue_is_all_sustained() -> None:
    s = split()
    c = np.array([1.0, -0.5, 2.0, 0.1, -0.2, 0.05])
    s.reset(c)
    for _ in range(500):
        out = s.update(c)
    np.testing.assert_array_equal(out, c)


def test_off_settings_pass_the_cue_through() -> None:
    rng = np.random.default_rng(3)
    for s in (split(tau=0.0), split(r0=math.inf)):
        assert not s.active
        for _ in range(50):
            c = rng.standard_normal(6) * 5.0
            assert s.update(c) is c


def _hp_gain_sq(f_hz: float, corner_hz: float = 1.0) -> float:
    """|H|^2 of the discrete high-pass ``c - lp``, ``lp += a (c - lp)`` (lp updated first)."""
    a = -math.expm1(-DT * 2.0 * math.pi * corner_hz)
    z = np.exp(1j * 2.0 * math.pi * f_hz * DT)
    return float(abs(1.0 - a / (1.0 - (1.0 - a) / z)) ** 2)


def test_roughness_is_the_mean_square_of_the_one_pole_high_pass() -> None:
    # a sine of amplitude A: the high-pass output's mean square is |H|^2 A^2 / 2 (the running
    # mean square ripples at twice the frequency; its average over whole periods is compared)
    for f_hz in (0.5, 3.0):
        s = split()
        ms = []
        for kk in range(4000):
            s.update(np.full(6, 2.0 * math.sin(2 * math.pi * f_hz * kk * DT)))
            if kk >= 2000:
                ms.append(s._ms[0])
                rough = s.roughness()
        np.testing.assert_allclose(np.mean(ms), _hp_gain_sq(f_hz) * 4.0 / 2.0, rtol=0.01)
        # roughness(): the same in thresholds, RMS (this sample of the rippling mean square)
        np.testing.assert_allclose(rough, np.sqrt(s._ms) / THR, rtol=1e-15)
        np.testing.assert_allclose(rough, math.sqrt(_hp_gain_sq(f_hz) * 2.0) / THR, rtol=0.1)


def test_a_rough_cue_is_sustained_only_as_its_low_pass() -> None:
    # 3 Hz sine at 10 thresholds: the blend g = 1 / (1 + ms / r0^2) is ~0.05, so the sustained
    # part is about the 3 s low-pass of the sine (amplitude 1 / sqrt(1 + (w tau)^2) ~ 0.018)
    # plus g times the sine
    s = split()
    amp = 10.0 * THR
    ms_expected = _hp_gain_sq(3.0) * amp**2 / 2.0
    g_expected = 1.0 / (1.0 + ms_expected / (1.5 * THR) ** 2)
    peak = np.zeros(6)
    for kk in range(3000):
        out = s.update(amp * math.sin(2 * math.pi * 3.0 * kk * DT))
        if kk > 1500:
            peak = np.maximum(peak, np.abs(out))
    lp_amp = 1.0 / math.sqrt(1.0 + (2.0 * math.pi * 3.0 * 3.0) ** 2)
    assert np.all(g_expected < 0.06)
    assert np.all(peak < 1.2 * (lp_amp + g_expected) * amp)
    assert np.all(peak > 0.5 * g_expected * amp)


def test_a_ramp_is_sustained_up_to_the_blended_low_pass_lag() -> None:
    # a ramp of slope k: a discrete one-pole low-pass (gain a, updated first) lags it by
    # k dt (1 - a) / a, so the high-pass settles at that lag for its corner, ms = lag^2 and
    # g = 1 / (1 + ms / r0^2); the sustained part is c - (1 - g) times the 3 s low-pass lag
    # (upsets' slow ramps are sustained almost whole)
    s = split()
    k_slope = 1.0 * THR  # one threshold per second

    def lag(tau: float) -> float:
        a = -math.expm1(-DT / tau)
        return DT * (1.0 - a) / a

    for kk in range(3000):
        c = k_slope * kk * DT
        out = s.update(c)
    g = 1.0 / (1.0 + (k_slope * lag(1.0 / (2.0 * math.pi))) ** 2 / (1.5 * THR) ** 2)
    np.testing.assert_allclose(c - out, (1.0 - g) * k_slope * lag(3.0), rtol=1e-3)
    assert np.all(g > 0.98)


def test_intervention_log_counts_steps_with_any_intervention_and_the_washout_phase() -> None:
    log = InterventionLog()
    for k in range(10):
        t = k * DT
        log.flag("pose_acc_limit", k in (2, 3, 7), t)
        log.flag("leg_acc_limit", k in (3, 4), t)
    log.mark(0.1, "park")
    log.flag("rod_brake", True, 0.11)
    assert log.steps_any == 5  # steps 2, 3, 4, 7 and the park step
    assert log.before_park == {
        "steps_any": 4,
        "steps_active": dict(log.steps_active, rod_brake=0),
    }
