"""Cue CSV file source (schema, exact round trip, clear errors) and zero-phase resampling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_twin.cli import main as cli_main
from stewart_twin.core.errors import UserError
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.csv_source import REQUIRED_COLUMNS, read_cues_csv, write_cues_csv
from stewart_twin.cues.resample import resample_cues

HEADER = ",".join(REQUIRED_COLUMNS)


def _cues(n=40, seed=0, euler=True, phase=True):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.001, 0.05, n))
    f = rng.normal(0, 3, (n, 3))
    f[0] = [1e-300, -0.0, 0.1 + 0.2]  # awkward floats must survive
    return AircraftCues(
        "c",
        t,
        f,
        rng.normal(0, 0.1, (n, 3)),
        rng.normal(0, 1, (n, 3)) if euler else None,
        {"alpha_rad": rng.normal(0, 0.1, n), "airspeed_kts": rng.uniform(200, 300, n)},
        tuple(rng.choice(["entry", "pull_up"], n)) if phase else None,
    )


def _same(a: AircraftCues, b: AircraftCues) -> None:
    for x, y in ((a.t_s, b.t_s), (a.f_mps2, b.f_mps2), (a.omega_rad_s, b.omega_rad_s)):
        assert np.array_equal(x, y) and np.array_equal(np.signbit(x), np.signbit(y))
    assert (a.euler_rad is None) == (b.euler_rad is None)
    if a.euler_rad is not None:
        assert np.array_equal(a.euler_rad, b.euler_rad)
    assert list(a.extras) == list(b.extras)
    assert all(np.array_equal(a.extras[k], b.extras[k]) for k in a.extras)
    assert a.phase == b.phase


@pytest.mark.parametrize("euler, phase", [(True, True), (False, False), (True, False)])
def test_round_trip_is_bit_identical(tmp_path, euler, phase):
    c = _cues(euler=euler, phase=phase)
    p = tmp_path / "c.csv"
    write_cues_csv(c, p)
    header = p.read_text().splitlines()[0].split(",")
    assert header[:7] == list(REQUIRED_COLUMNS)
    if euler:
        assert header[7:10] == ["phi_rad", "theta_rad", "psi_rad"]
    back = read_cues_csv(p)
    _same(c, back)
    write_cues_csv(back, tmp_path / "d.csv")
    assert p.read_bytes() == (tmp_path / "d.csv").read_bytes()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=6, max_size=6))
def test_any_finite_float_round_trips(tmp_path_factory, vals):
    p = tmp_path_factory.mktemp("h") / "x.csv"
    c = AircraftCues("x", np.array([0.0, 1.0]), np.array([vals[:3], vals[3:]]), np.zeros((2, 3)))
    write_cues_csv(c, p)
    _same(c, read_cues_csv(p))


def test_write_is_atomic_and_leaves_no_temp_files(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("old")
    write_cues_csv(_cues(), p)
    assert read_cues_csv(p).t_s.shape == (40,)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.csv"]
    bad = _cues()
    bad.f_mps2[3, 1] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        write_cues_csv(bad, p)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.csv"]  # old file intact


ROW = "0.0,0,0,-9.8,0,0,0"


@pytest.mark.parametrize(
    "text, needle",
    [
        ("t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,q_rad_s\n0,0,0,0,0,0\n", "missing column 'r_rad_s'"),
        (f"{HEADER}\n{ROW}\n0.0,0,0,-9.8,0,0,0\n", "line 3, column 't_s': time 0.0 is not greater"),
        (f"{HEADER}\n{ROW}\n0.5,0,0,-9.8,0,0,0\n0.4,0,0,0,0,0,0\n", "line 4, column 't_s'"),
        (
            f"{HEADER}\n{ROW}\n0.1,0,nan,-9.8,0,0,0\n",
            "line 3, column 'fy_mps2': 'nan' is not finite",
        ),
        (
            f"{HEADER}\n{ROW}\n0.1,0,0,-9.8,abc,0,0\n",
            "line 3, column 'p_rad_s': 'abc' is not a number",
        ),
        (f"{HEADER}\n{ROW}\n0.1,0,0,-9.8,0,0\n", "line 3 has 6 cells, the header has 7"),
        (f"{HEADER}\n{ROW}\n0.1,0,0,-9.8,0,,0\n", "line 3, column 'q_rad_s': '' is not a number"),
        (f"{HEADER},phi_rad\n{ROW},0\n0.1,0,0,0,0,0,0,0\n", "missing theta_rad,psi_rad"),
        (f"{HEADER},fx_mps2\n", "duplicate column 'fx_mps2'"),
        (f"{HEADER}\n{ROW}\n", "needs at least 2 data rows"),
        ("", "empty file"),
    ],
)
def test_bad_csv_is_a_clear_error_naming_file_line_column(tmp_path, text, needle):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(UserError) as exc:
        read_cues_csv(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and needle in msg and "\n" not in msg


def test_huge_file_is_refused_before_reading(tmp_path):
    p = tmp_path / "big.csv"
    write_cues_csv(_cues(n=200), p)
    with pytest.raises(UserError, match=r"big\.csv: file is .* MiB, above the"):
        read_cues_csv(p, max_bytes=1000)
    assert len(read_cues_csv(p)) == 200


def test_extra_columns_any_order_and_blank_lines(tmp_path):
    p = tmp_path / "other_sim.csv"
    p.write_text(
        "q_rad_s,t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,r_rad_s,mach\n"
        "0.1,0.0,0,0,-9.8,0,0,0.5\n\n0.2,0.1,0,0,-9.8,0,0,0.6\n"
    )
    c = read_cues_csv(p)
    assert np.array_equal(c.omega_rad_s[:, 1], [0.1, 0.2])
    assert np.array_equal(c.extras["mach"], [0.5, 0.6]) and c.euler_rad is None


# --- resampling ------------------------------------------------------------------------------


def test_resampling_has_zero_phase_lag():
    t = 0.3 + np.cumsum(np.full(2000, 1.0 / 120.0))  # 120 Hz, not starting at 0
    f = np.column_stack([np.sin(2 * np.pi * 0.7 * t), np.zeros_like(t), np.cos(3 * t)])
    c = AircraftCues("s", t, f, f * 0.1)
    r = resample_cues(c, 0.01)
    assert r.t_s[0] == 0.0
    np.testing.assert_allclose(np.diff(r.t_s), 0.01, atol=1e-12)
    truth = np.sin(2 * np.pi * 0.7 * (r.t_s + t[0]))
    # a causal filter would lag; linear interpolation is only attenuated by O(dt^2)
    err = r.f_mps2[:, 0] - truth
    assert np.abs(err).max() < 1e-3
    lag = np.dot(err, np.cos(2 * np.pi * 0.7 * (r.t_s + t[0]))) / len(err)
    assert abs(lag) < 1e-5


def test_resampling_keeps_coincident_samples_and_lines_exactly():
    t = np.arange(0, 401) * 0.005
    y = np.column_stack([2.0 * t - 1.0, 3.0 * t, -t])
    c = AircraftCues("l", t, y, y, y, {"x": t.copy()}, tuple("ab"[int(v > 1)] for v in t))
    r = resample_cues(c, 0.01)
    np.testing.assert_allclose(r.f_mps2, y[::2], atol=1e-12)
    assert r.phase[0] == "a" and r.phase[-1] == "b" and len(r.phase) == len(r)
    r2 = resample_cues(c, 0.003, duration_s=1.0)
    assert r2.t_s[-1] <= 1.0 + 1e-12
    np.testing.assert_allclose(r2.f_mps2[:, 0], 2.0 * r2.t_s - 1.0, atol=1e-12)


def test_resampling_unwraps_euler_angles():
    t = np.array([0.0, 1.0, 2.0])
    psi = np.array([6.2, 0.05, 0.2])  # wrapped through 2 pi
    e = np.column_stack([np.zeros(3), np.zeros(3), psi])
    r = resample_cues(AircraftCues("w", t, np.zeros((3, 3)), np.zeros((3, 3)), e), 0.5)
    assert np.all(np.diff(r.euler_rad[:, 2]) > 0) and r.euler_rad[1, 2] > 6.2


# --- fly command output ----------------------------------------------------------------------


def test_fly_writes_the_schema_and_round_trips_as_a_csv_source(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli_main(["fly", "nose_high", "--out", str(out), "--no-plot"]) == 0
    csv = out / "cues.csv"
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:10] == list(REQUIRED_COLUMNS) + ["phi_rad", "theta_rad", "psi_rad"]
    assert header[10:13] == ["alpha_rad", "beta_rad", "gamma_rad"]
    assert "airspeed_kts" in header and "altitude_m" in header and header[-1] == "phase"
    assert "FAA criterion met" in capsys.readouterr().out
    out2 = tmp_path / "o2"
    assert cli_main(["fly", str(csv), "--out", str(out2), "--no-plot"]) == 0
    assert (out2 / "cues.csv").read_bytes() == csv.read_bytes()
