"""OMCT harness: sine fit, excitation signals, and recovery of known linear chains."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import signal

from stewart_twin import cli
from stewart_twin.analysis.omct import (
    OMCT_FREQUENCIES_RAD_S,
    TESTS,
    ChainOutput,
    OmctAmplitudes,
    OmctConfig,
    excitation_cues,
    fit_sine,
    make_excitation,
    run_omct,
)
from stewart_twin.analysis.omct_io import load_boundaries, load_omct_json, write_omct_json
from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import GRAVITY_MPS2, gravity_specific_force_body
from stewart_twin.cues import AircraftCues

G = GRAVITY_MPS2
TRIM = np.array([0.0, 0.0, -G])

# Fast settings for the analytic chains (their slowest pole is at 0.6 rad/s).
FAST = {"settle_min_s": 12.0, "measure_min_s": 4.0}


def _tf_eval(num: tuple[float, ...], den: tuple[float, ...], w: float) -> complex:
    s = 1j * w
    return complex(np.polyval(num, s) / np.polyval(den, s))


def _filter(num: tuple[float, ...], den: tuple[float, ...], u: np.ndarray, dt: float) -> np.ndarray:
    """Exact response of H(s) to the piecewise-linear interpolation of ``u`` (FOH), zero state."""
    numd, dend, _ = signal.cont2discrete((list(num), list(den)), dt, method="foh")
    return signal.lfilter(np.ravel(numd), dend, u)


# Known transfer functions (proper; the tilt ones strictly proper so that s*G is proper).
H_ROT = ((0.8, 0.0, 0.0, 0.0), np.polymul([1.0, 1.2, 1.0], [0.05, 1.0]).tolist())  # HP2 * lag
H_TRANS = ((0.6, 0.0, 0.0), (1.0, 2.0 * 0.8 * 1.5, 2.25))  # HP2, wn 1.5
H_CROSS = ((G * 0.3, 0.0), (1.0, 0.6))  # f_x,sim / theta_ac  (HP1)
G_TILT = ((1.0 / G * 9.0,), (1.0, 4.2, 9.0))  # theta_sim / f_x,ac (LP2, wn 3)


@dataclass(frozen=True)
class LinearChain:
    """A pure linear MIMO filter in place of washout + twin, with known frequency responses.

    omega_sim[k] = H_ROT omega_ac[k];  f_sim[k] = trim + H_TRANS df_ac[k]
    f_sim[x] += H_CROSS theta_ac;  f_sim[y] += H_CROSS phi_ac
    theta_sim = G_TILT df_x  (as rate: s G_TILT);  phi_sim = G_TILT df_y
    """

    dt_s: float = 0.01

    def __call__(self, cues: AircraftCues) -> ChainOutput:
        dt = self.dt_s
        assert np.allclose(np.diff(cues.t_s), dt)
        df = cues.f_mps2 - TRIM
        om = np.column_stack([_filter(*H_ROT, cues.omega_rad_s[:, k], dt) for k in range(3)])
        f = TRIM + np.column_stack([_filter(*H_TRANS, df[:, k], dt) for k in range(3)])
        f[:, 0] += _filter(*H_CROSS, cues.euler_rad[:, 1], dt)
        f[:, 1] += _filter(*H_CROSS, cues.euler_rad[:, 0], dt)
        s_g = (G_TILT[0] + (0.0,), G_TILT[1])  # s * G_TILT
        om[:, 1] += _filter(*s_g, df[:, 0], dt)
        om[:, 0] += _filter(*s_g, df[:, 1], dt)
        return ChainOutput(cues.t_s.copy(), f, om)


def _expected(number: int, w: float) -> complex:
    if number in (1, 2, 3):
        return _tf_eval(*H_ROT, w)
    if number in (4, 5, 6):
        return _tf_eval(*H_TRANS, w)
    if number in (7, 8):
        return _tf_eval(*H_CROSS, w)
    return _tf_eval(*G_TILT, w)


@dataclass(frozen=True)
class RigidTiltChain:
    """A simulator that copies the aircraft attitude rigidly and does not translate."""

    def __call__(self, cues: AircraftCues) -> ChainOutput:
        return ChainOutput(
            cues.t_s.copy(),
            gravity_specific_force_body(cues.euler_rad),
            cues.omega_rad_s.copy(),
        )


def test_linear_filter_recovered_to_one_percent() -> None:
    """The issue's requirement: known gain and phase of a linear filter, all 10 tests, 1%."""
    cfg = OmctConfig(workers=1)  # the default timing of a real OMCT
    res = run_omct(LinearChain(), "linear", cfg)
    assert [r.test.number for r in res.tests] == list(range(1, 11))
    for r in res.tests:
        for i, w in enumerate(OMCT_FREQUENCIES_RAD_S):
            h_true = _expected(r.test.number, w)
            h_meas = r.gain[i] * np.exp(1j * np.radians(r.phase_deg[i]))
            err = abs(h_meas - h_true) / abs(h_true)
            assert err < 0.01, (r.test.number, w, r.gain[i], abs(h_true), err)
            assert abs(r.gain[i] / abs(h_true) - 1.0) < 0.01
    # the fit residual (what is left of the start transient) is small
    assert max(float(np.max(r.residual)) for r in res.tests) < 1e-2


def test_linear_filter_rejects_wrong_truth() -> None:
    """Sanity of the comparison above: a 5% gain error would be caught."""
    cfg = OmctConfig(workers=1, frequencies_rad_s=(1.0,), excitations=("pitch",), **FAST)
    res = run_omct(LinearChain(), "linear", cfg)
    g = res.test(1).gain[0]
    assert abs(g / (1.05 * abs(_expected(1, 1.0))) - 1.0) > 0.04


def test_parallel_workers_match_serial() -> None:
    cfg1 = OmctConfig(
        workers=1, frequencies_rad_s=(0.631, 6.31), excitations=("roll", "sway"), **FAST
    )
    cfg2 = OmctConfig(
        workers=2, frequencies_rad_s=(0.631, 6.31), excitations=("roll", "sway"), **FAST
    )
    r1 = run_omct(LinearChain(), "linear", cfg1)
    r2 = run_omct(LinearChain(), "linear", cfg2)
    for a, b in zip(r1.tests, r2.tests, strict=True):
        assert a.test == b.test
        np.testing.assert_array_equal(a.gain, b.gain)  # deterministic, bit-identical
        np.testing.assert_array_equal(a.phase_deg, b.phase_deg)


def test_identity_and_rigid_tilt_chains_give_physical_cross_coupling() -> None:
    cfg = OmctConfig(workers=1, frequencies_rad_s=(0.251, 1.0, 3.981), **FAST)

    def identity(cues: AircraftCues) -> ChainOutput:
        return ChainOutput(cues.t_s, cues.f_mps2, cues.omega_rad_s)

    res = run_omct(identity, "identity", cfg)
    for n in range(1, 7):
        np.testing.assert_allclose(res.test(n).gain, 1.0, rtol=1e-9)
        np.testing.assert_allclose(res.test(n).phase_deg, 0.0, atol=1e-7)
    for n in range(7, 11):
        assert np.all(res.test(n).gain < 1e-9)

    # A simulator that tilts with the aircraft feels g*theta in surge: test 7 gain g, phase 0;
    # a right roll gives f_y = -g phi: test 8 gain g, phase 180 deg.
    tilt = run_omct(RigidTiltChain(), "tilt", cfg)
    np.testing.assert_allclose(tilt.test(7).gain, G, rtol=2e-3)  # sin(5 deg) ~ 5 deg
    np.testing.assert_allclose(tilt.test(7).phase_deg, 0.0, atol=0.05)
    np.testing.assert_allclose(tilt.test(8).gain, G, rtol=2e-3)
    np.testing.assert_allclose(np.abs(tilt.test(8).phase_deg), 180.0, atol=0.05)
    np.testing.assert_allclose(tilt.test(1).gain, 1.0, rtol=1e-9)


def test_fit_sine_exact_with_offset_and_partial_window() -> None:
    w = 2.3
    t = np.arange(0.0, 7.77, 0.01)  # not an integer number of periods
    y = 1.5 * np.sin(w * t) - 0.4 * np.cos(w * t) + 3.0
    fit = fit_sine(t, y, w)
    assert fit.phasor == pytest.approx(complex(1.5, -0.4), abs=1e-12)
    assert fit.offset == pytest.approx(3.0, abs=1e-12)
    assert fit.residual_rms < 1e-12
    # amplitude and phase: y - c = |z| sin(w t + angle(z))
    z = fit.phasor
    np.testing.assert_allclose(abs(z) * np.sin(w * t + np.angle(z)) + 3.0, y, atol=1e-12)
    with pytest.raises(ValueError, match="length"):
        fit_sine(t[:2], y[:2], w)


def test_fit_sine_rejects_other_frequencies() -> None:
    """An integer-period window makes a harmonic orthogonal to the fundamental."""
    w = 1.0
    t = np.arange(0.0, 4 * 2 * np.pi, 0.001)
    y = np.sin(w * t) + 0.3 * np.sin(3 * w * t + 0.7)
    fit = fit_sine(t, y, w)
    assert abs(fit.phasor - 1.0) < 1e-3
    assert fit.residual_rms == pytest.approx(0.3 / math.sqrt(2.0), rel=1e-2)


def test_excitation_signals() -> None:
    cfg = OmctConfig()
    exc = make_excitation("pitch", 1.0, cfg)
    cues = excitation_cues(exc, 0.01)
    theta = cues.euler_rad[:, 1]
    q = cues.omega_rad_s[:, 1]
    # body rate is the derivative of the attitude (single-axis rotation from level)
    np.testing.assert_allclose(np.gradient(theta, cues.t_s)[1:-1], q[1:-1], atol=2e-5)
    np.testing.assert_array_equal(cues.f_mps2, np.tile(TRIM, (len(cues), 1)))  # held at trim
    assert np.all(cues.omega_rad_s[:, [0, 2]] == 0.0)
    assert theta[0] == 0.0 and q[0] == 0.0  # faded in from rest
    t0, t1 = exc.fit_window_s
    assert t0 >= exc.settle_s - 1e-9 and t1 == pytest.approx(exc.duration_s)
    assert exc.duration_s <= cues.t_s[-1] < exc.duration_s + 0.01
    assert (t1 - t0) * exc.omega_rad_s / (2 * np.pi) == pytest.approx(exc.n_periods)
    sel = cues.t_s >= t0
    assert np.max(np.abs(theta[sel])) == pytest.approx(math.radians(5.0), rel=1e-4)

    grav = excitation_cues(exc, 0.01, "gravity")
    np.testing.assert_allclose(grav.f_mps2, gravity_specific_force_body(grav.euler_rad))

    heave = excitation_cues(make_excitation("heave", 0.1, cfg), 0.01)
    assert np.all(heave.omega_rad_s == 0.0) and np.all(heave.euler_rad == 0.0)
    assert np.max(heave.f_mps2[:, 2] + G) == pytest.approx(0.5, rel=1e-4)
    assert np.all(heave.f_mps2[:, :2] == 0.0)


def test_amplitude_schedule_and_timing() -> None:
    amps = OmctAmplitudes()
    rot = np.array([amps.amplitude("roll", w) for w in OMCT_FREQUENCIES_RAD_S])
    w = np.array(OMCT_FREQUENCIES_RAD_S)
    assert np.all(rot <= math.radians(5.0) + 1e-15)
    assert np.all(rot * w <= math.radians(10.0) + 1e-12)  # aircraft rate
    assert np.all(rot * w**2 <= math.radians(40.0) + 1e-12)  # aircraft angular acceleration
    assert rot[0] == pytest.approx(math.radians(5.0))
    assert math.degrees(rot[-1]) == pytest.approx(40.0 / 15.85**2, rel=1e-9)
    assert amps.amplitude("heave", 15.85) == 0.5
    sway = np.array([amps.amplitude("sway", w) for w in OMCT_FREQUENCIES_RAD_S])
    assert sway[0] == 0.5 and np.all(sway <= 0.5)
    # a full tilt coordination A/g of the input would rotate at most 2.5 deg/s
    assert np.all(sway / G * w <= math.radians(2.5) + 1e-12)
    assert sway[-1] / G * w[-1] == pytest.approx(math.radians(2.5))
    with pytest.raises(ValueError, match="unknown excitation"):
        amps.amplitude("twist", 1.0)
    with pytest.raises(ValueError, match="force_mps2"):
        OmctAmplitudes(force_mps2=(0.5, -1.0, 0.5))
    cfg = OmctConfig()
    settle, n, dur = cfg.timing(0.1)
    assert settle == pytest.approx(2 * np.pi / 0.1) and n == 2
    assert dur == pytest.approx(3 * 2 * np.pi / 0.1)
    settle, n, dur = cfg.timing(15.85)
    assert settle == 15.0 and n * 2 * np.pi / 15.85 >= 10.0
    with pytest.raises(ValueError, match="measure_periods"):
        OmctConfig(measure_periods=0)
    with pytest.raises(ValueError, match="excitations"):
        OmctConfig(excitations=("pitch", "bogus"))
    assert len(TESTS) == 10 and [t.number for t in TESTS] == list(range(1, 11))


def test_json_written_atomically(tmp_path) -> None:
    cfg = OmctConfig(workers=1, frequencies_rad_s=(1.0, 2.512), excitations=("yaw",), **FAST)
    res = run_omct(LinearChain(), "linear", cfg)
    path = write_omct_json(res, tmp_path / "sub" / "omct.json")
    data = json.loads(path.read_text())
    assert data["washout"] == "linear"
    assert data["frequencies_rad_s"] == [1.0, 2.512]
    assert [t["number"] for t in data["tests"]] == [3]
    assert data["tests"][0]["gain"] == pytest.approx(res.test(3).gain.tolist())
    assert data["input_amplitudes"]["yaw"] == pytest.approx(
        [cfg.amplitudes.amplitude("yaw", 1.0), cfg.amplitudes.amplitude("yaw", 2.512)]
    )
    assert sorted(p.name for p in path.parent.iterdir()) == ["omct.json"]  # no temp left


def test_cli_user_errors(tmp_path, capsys) -> None:
    not_dir = tmp_path / "file"
    not_dir.write_text("x")
    rc = cli.main(["omct", "--washout", "classical", "--out", str(not_dir)])
    assert rc == 2
    assert "not a directory" in capsys.readouterr().err
    rc = cli.main(["omct", "--washout", "classical", "--out", str(tmp_path), "--runs", "twist"])
    assert rc == 2
    assert "--runs" in capsys.readouterr().err
    rc = cli.main(["omct", "--washout", "mpc", "--out", str(tmp_path), "--frequencies", "1.0,-2"])
    assert rc == 2


def test_plot_and_boundaries(tmp_path) -> None:
    from stewart_twin.viz.omct_plot import plot_omct

    cfg = OmctConfig(workers=1, frequencies_rad_s=(0.631, 2.512, 10.0), **FAST)
    res = run_omct(LinearChain(), "linear", cfg)
    bfile = tmp_path / "b.json"
    bfile.write_text(
        json.dumps(
            {
                "source": "test band",
                "tests": {"1": {"frequencies_rad_s": [0.5, 12.0], "gain_min": [0.1, 0.5]}},
            }
        )
    )
    b = load_boundaries(bfile)
    assert b.source == "test band" and b.tests[1].gain_max is None
    jpath = write_omct_json(res, tmp_path / "omct.json")
    png = plot_omct([res, load_omct_json(jpath)], tmp_path / "omct.png", boundaries=b)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bfile.write_text(json.dumps({"tests": {"1": {"frequencies_rad_s": [1, 2], "gain_min": [1]}}}))
    with pytest.raises(UserError, match="test 1: 'gain_min' has 1 values"):
        load_boundaries(bfile)
    with pytest.raises(UserError, match="no such boundary file"):
        load_boundaries(tmp_path / "missing.json")


def test_full_chain_classical_matches_its_linear_filters() -> None:
    """Whole chain (classical washout + safety + IK + MuJoCo + head IMU) at two frequencies.

    The rotational channels are eq 6's high-pass (the small-angle chain is linear and the twin
    tracks closely), heave is eq 5's third-order high-pass; the measured responses must match
    them to 3% in gain and 3 deg in phase, with no safety intervention or rod violation.
    """
    from stewart_twin.analysis.omct import PipelineChain
    from stewart_twin.washout.classical import ClassicalParams

    p = ClassicalParams()
    freqs = (1.0, 3.981)
    cfg = OmctConfig(workers=2, frequencies_rad_s=freqs, excitations=("pitch", "roll", "heave"))
    res = run_omct(PipelineChain("classical"), "classical", cfg)

    def hp2(k: float, zeta: float, wn: float, w: float) -> complex:
        s = 1j * w
        return k * s**2 / (s**2 + 2 * zeta * wn * s + wn**2)

    for i, w in enumerate(freqs):
        s = 1j * w
        expected = {
            1: hp2(p.hp_rot_gain_pitch, p.hp_rot_zeta_pitch, p.hp_rot_omega_pitch_rad_s, w),
            2: hp2(p.hp_rot_gain_roll, p.hp_rot_zeta_roll, p.hp_rot_omega_roll_rad_s, w),
            6: hp2(p.hp_trans_gain_z, p.hp_trans_zeta_z, p.hp_trans_omega_z_rad_s, w)
            * s
            / (s + p.hp_trans_omega_m_z_rad_s),
        }
        for n, h in expected.items():
            r = res.test(n)
            assert r.gain[i] == pytest.approx(abs(h), rel=0.03), (n, w)
            dphi = (r.phase_deg[i] - np.degrees(np.angle(h)) + 180.0) % 360.0 - 180.0
            assert abs(dphi) < 3.0, (n, w, r.phase_deg[i])
    for m in res.runs:
        assert m.info["safety_interventions"] == 0.0
        assert m.info["leg_violations_measured"] == 0.0
