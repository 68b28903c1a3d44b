"""Scoring metrics against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.perception import scoring
from stewart_twin.perception.vestibular import TABLE1

DT = 0.01


def _sig(n: int = 2000, f_hz: float = 0.5, amp: float = 1.0, delay: int = 0) -> np.ndarray:
    t = (np.arange(n) - delay) * DT
    return amp * np.sin(2 * np.pi * f_hz * t) + 0.3 * amp * np.sin(2 * np.pi * 0.13 * t)


def test_perceived_rest_is_otolith_dc_gain_times_gravity() -> None:
    rest = scoring.perceived_rest()
    np.testing.assert_allclose(rest, [0, 0, -0.4 * GRAVITY_MPS2, 0, 0, 0], atol=1e-12)


def test_identical_signals_are_perfect() -> None:
    x = _sig()
    ch = scoring.score_channel(x, x, 0.0, 0.17, DT)
    assert ch.rms_error == 0.0
    assert ch.nrmse == 0.0
    assert ch.corr == pytest.approx(1.0, abs=1e-12)
    assert ch.lag_ms == pytest.approx(0.0, abs=1e-9)
    assert ch.false_cue_s == 0.0


@pytest.mark.parametrize("delay", [7, 25, -12])
def test_delayed_sine_gives_known_lag(delay: int) -> None:
    ref = _sig(delay=0)
    per = _sig(delay=delay)  # per[n] = ref[n - delay]: lags by delay samples
    lag = scoring.xcorr_lag_s(ref, per, DT)
    assert lag == pytest.approx(delay * DT, abs=0.05 * DT)


def test_fractional_delay_is_refined_below_one_sample() -> None:
    t = np.arange(3000) * DT
    ref = np.sin(2 * np.pi * 0.3 * t)
    per = np.sin(2 * np.pi * 0.3 * (t - 0.0437))
    lag = scoring.xcorr_lag_s(ref, per, DT)
    assert lag == pytest.approx(0.0437, abs=0.2 * DT)


def test_rms_and_nrmse_of_scaled_signal() -> None:
    ref = np.sin(2 * np.pi * np.arange(1000) * DT)  # 10 whole periods: rms = 1/sqrt(2)
    per = 0.5 * ref
    ch = scoring.score_channel(ref, per, 0.0, 0.17, DT)
    assert ch.rms_error == pytest.approx(0.5 / np.sqrt(2), rel=1e-9)
    assert ch.nrmse == pytest.approx(0.5, rel=1e-9)
    assert ch.corr == pytest.approx(1.0, abs=1e-12)


def test_opposite_sign_above_threshold_gives_known_false_cue_time() -> None:
    n = 1000
    ref = np.zeros(n)
    per = np.zeros(n)
    ref[100:400] = 0.5  # reference positive for 3 s
    per[100:250] = -0.3  # 1.5 s opposite and above the 0.17 threshold
    per[250:300] = -0.1  # 0.5 s opposite but below threshold: not a false cue
    per[300:400] = 0.3  # right sign
    per[500:600] = 0.4  # reference is zero: no sign, not counted
    per[700] = -0.9  # one-sample jolt against a zero reference: a peak error, no false cue
    ch = scoring.score_channel(ref, per, 0.0, 0.17, DT)
    assert ch.false_cue_s == pytest.approx(1.5)
    # the hardest wrong-sign cue above threshold is the -0.3 plateau, not the unsigned jolt
    assert ch.false_cue_peak == pytest.approx(0.3)
    # the largest mismatch: 0.5 - (-0.3) during the false cue, beaten by the 0.9 jolt
    assert ch.peak_error == pytest.approx(0.9)


def test_heave_false_cue_uses_deviation_from_rest() -> None:
    rest = -0.4 * GRAVITY_MPS2
    n = 500
    ref = np.full(n, rest)
    per = np.full(n, rest)
    ref[:200] += 0.5
    per[:200] -= 0.5  # opposite sign deviation, 2 s
    ch = scoring.score_channel(ref, per, rest, TABLE1.f_mps2[2], DT)
    assert ch.false_cue_s == pytest.approx(2.0)
    assert ch.false_cue_peak == pytest.approx(0.5)  # deviation from rest, not the 1 g offset
    assert ch.peak_error == pytest.approx(1.0)
    # nrmse normalises by the reference's deviation from rest, not by the 1 g offset
    assert ch.nrmse == pytest.approx(ch.rms_error / scoring.rms(ref - rest))


def test_constant_signals_give_none_for_undefined_metrics() -> None:
    rest = scoring.perceived_rest()
    ref = np.tile(rest, (300, 1))
    channels, score = scoring.score_perception(ref, ref.copy(), DT)
    assert score == 0.0
    for ch in channels.values():
        assert ch.rms_error == 0.0
        assert ch.nrmse is None and ch.corr is None and ch.lag_ms is None
        assert ch.false_cue_s == 0.0
        assert ch.peak_error == 0.0 and ch.false_cue_peak == 0.0


def test_score_is_mean_error_in_thresholds() -> None:
    n = 400
    ref = np.tile(scoring.perceived_rest(), (n, 1))
    per = ref.copy()
    thr = TABLE1.all6
    per[:, 0] += 2.0 * thr[0]  # surge off by 2 thresholds, constant
    per[:, 5] += 4.0 * thr[5]  # yaw off by 4 thresholds
    _, score = scoring.score_perception(ref, per, DT)
    assert score == pytest.approx((2.0 + 4.0) / 6.0)


def test_workspace_fraction_uses_binding_side() -> None:
    pose = np.zeros((3, 6))
    pose[0, 0] = 0.5  # surge +0.5 of +1.0
    pose[1, 0] = -0.6  # surge -0.6 of -2.0: 0.3
    pose[2, 1] = -1.5  # sway -1.5 of -2.0: 0.75
    frac = scoring.workspace_fraction(pose, -2.0 * np.ones(6), np.ones(6))
    np.testing.assert_allclose(frac, [0.5, 0.75, 0, 0, 0, 0])


def test_percentiles_ms() -> None:
    t = np.arange(1, 101) * 1e-3
    p = scoring.percentiles_ms(t)
    assert p is not None
    assert p["median_ms"] == pytest.approx(50.5)
    assert p["max_ms"] == pytest.approx(100.0)
    assert 99.0 <= p["p99_ms"] <= 100.0
    assert scoring.percentiles_ms([]) is None


def test_null_score_is_the_score_of_a_parked_platform() -> None:
    n = 500
    rest = scoring.perceived_rest()
    ref = np.tile(rest, (n, 1))
    ref[:, 0] += 0.3 * np.sin(np.arange(n) * DT * 2 * np.pi)
    ref[:, 2] += 1.0
    parked = np.tile(rest, (n, 1))
    _, s = scoring.score_perception(ref, parked, DT)
    assert scoring.null_score(ref) == pytest.approx(s)
    # both moving channels carry supra-threshold cues: each contributes exactly 1, quiet ones 0
    assert s == pytest.approx(2.0 / 6.0)


def test_score_normalises_by_the_cue_or_the_threshold_whichever_is_larger() -> None:
    n = 1000
    rest = scoring.perceived_rest()
    ref = np.tile(rest, (n, 1))
    ref[:, 0] += 2.0 * np.sin(np.arange(n) * DT * 2 * np.pi)  # surge cue, RMS sqrt(2)
    per = ref.copy()
    per[:, 0] -= 0.5 * np.sin(np.arange(n) * DT * 2 * np.pi)  # 25 % amplitude error
    per[:, 3] += 0.01  # sub-threshold roll error on a quiet channel (threshold 0.0628 rad/s)
    channels, s = scoring.score_perception(ref, per, DT)
    expected = (0.25 + 0.01 / TABLE1.omega_rad_s[0]) / 6.0
    assert s == pytest.approx(expected, rel=1e-9)
    thr = scoring.threshold_score(channels)
    assert thr == pytest.approx((0.5 / np.sqrt(2) / 0.17 + 0.01 / 0.0628318) / 6.0, rel=1e-5)


def test_lag_correlations_equal_the_centred_formula_per_lag() -> None:
    """Every lag's correlation against the Pearson formula on that lag's overlap, computed
    directly; a record offset far from zero, as the heave channel's specific force is."""
    rng = np.random.default_rng(4)
    t = np.arange(1500) * DT
    ref = 9.81 + np.sin(2 * np.pi * 0.4 * t) + 0.3 * rng.standard_normal(t.size)
    per = 9.81 + np.sin(2 * np.pi * 0.4 * (t - 0.13)) + 0.3 * rng.standard_normal(t.size)
    c = scoring._lag_correlations(ref, per, 60)
    for i, lag in enumerate(range(-60, 61)):
        if lag >= 0:
            a, b = ref[: ref.size - lag], per[lag:]
        else:
            a, b = ref[-lag:], per[: per.size + lag]
        assert c[i] == pytest.approx(np.corrcoef(a, b)[0, 1], abs=1e-12)


def test_lag_ignores_overlaps_where_a_signal_is_flat() -> None:
    """A cue that moves only in its first second: lags whose overlap leaves one signal
    constant have no correlation (not a ratio of rounding errors), and the lag is found."""
    t = np.arange(3000) * DT
    bump = np.exp(-(((t - 0.5) / 0.15) ** 2))
    ref = 1.0 + np.where(t < 1.0, bump, 0.0)
    per = 1.0 + np.where(t < 1.3, np.interp(t - 0.3, t, bump), 0.0)
    c = scoring._lag_correlations(ref, per, 200)
    assert np.all(np.isneginf(c[-60:]))  # lags >= 1.4 s: the sim overlap is constant
    assert scoring.xcorr_lag_s(ref, per, DT) == pytest.approx(0.3, abs=0.2 * DT)


def test_lag_outside_the_window_is_none() -> None:
    t = np.arange(3000) * DT
    ref = np.exp(-(((t - 10.0) / 2.0) ** 2))
    per = np.exp(-(((t - 14.0) / 2.0) ** 2))  # 4 s later: correlation still rising at +2 s
    assert scoring.xcorr_lag_s(ref, per, DT) is None
    assert scoring.xcorr_lag_s(ref, per, DT, max_lag_s=5.0) == pytest.approx(4.0, abs=DT)
