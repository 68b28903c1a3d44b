"""JSBSim flight model, pilot-station cues, the four FAA upset scenarios and the recovery pilot."""

from __future__ import annotations

import dataclasses
import math
import os
import socket
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import jsbsim
import numpy as np
import pytest

from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2, euler_to_matrix
from stewart_twin.cues.aircraft.flight import fly, gust_series
from stewart_twin.cues.aircraft.jsbsim_source import (
    AIRCRAFT,
    AIRCRAFT_DATA_DIR,
    Controls,
    FlightModel,
    make_socket_free_xml,
)
from stewart_twin.cues.aircraft.metrics import flight_metrics
from stewart_twin.cues.aircraft.pilot import faa_upset_met
from stewart_twin.cues.csv_source import write_cues_csv
from stewart_twin.cues.scenario import (
    FAA_SCENARIOS,
    SCENARIOS_DIR,
    flight_setup,
    load_scenario,
    scenario_cues,
    with_entry_mode,
)
from tests.paths import REPO_ROOT

G = GRAVITY_MPS2


# --- sockets --------------------------------------------------------------------------------


def _socket_inodes() -> set[str]:
    """Socket inodes held by this process (from /proc/self/fd)."""
    out = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            link = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:"):
            out.add(link)
    return out


def _inet_connections() -> list:
    psutil = pytest.importorskip("psutil")
    return [c for c in psutil.Process().net_connections(kind="inet")]


def test_socket_detector_sees_a_socket():
    before = _socket_inodes()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # unbound: nothing is exposed
    try:
        assert _socket_inodes() - before
    finally:
        s.close()


def test_loading_and_flying_opens_no_socket():
    before_fd, before_inet = _socket_inodes(), len(_inet_connections())
    model = FlightModel("737")
    model.trim(altitude_ft=12000, speed_kcas=250, heading_deg=90, weight_lb=130000)
    for _ in range(100):
        model.step()
    assert _socket_inodes() == before_fd
    assert len(_inet_connections()) == before_inet
    a320 = FlightModel("A320")
    a320.trim(altitude_ft=12000, speed_kcas=250, heading_deg=90, weight_lb=150000)
    a320.step()
    assert _socket_inodes() == before_fd


@pytest.mark.parametrize("name", sorted(AIRCRAFT))
def test_data_copy_has_no_socket_blocks_and_matches_the_package(name):
    path = AIRCRAFT_DATA_DIR / name / f"{name}.xml"
    root = ET.parse(path).getroot()
    assert root.tag == "fdm_config"
    assert root.find("input") is None and root.find("output") is None
    assert root.find("mass_balance/pointmass[@name='payload']") is not None
    src = Path(jsbsim.get_default_root_dir()) / "aircraft" / name / f"{name}.xml"
    # the copy is exactly the transformed bundled XML (regenerate with python -m ...jsbsim_source)
    assert path.read_text() == make_socket_free_xml(src.read_text(), AIRCRAFT[name].empty_cg_in)
    # and the transformation really removes the 737's telnet / UDP ports
    if name == "737":
        assert 'port="5137"' in src.read_text() and "port=" not in path.read_text()


# --- trim and the pilot-station specific force ------------------------------------------------


@pytest.mark.parametrize("aircraft, weight_lb", [("737", 130000.0), ("A320", 150000.0)])
def test_trimmed_level_flight_reads_minus_g_and_no_rates(aircraft, weight_lb):
    model = FlightModel(aircraft)
    trim = model.trim(altitude_ft=12000, speed_kcas=260, heading_deg=45, weight_lb=weight_lb)
    assert abs(trim.weight_lb - weight_lb) < 1.0
    assert abs(trim.airspeed_kts - 260.0) < 0.5
    states = [model.step() for _ in range(400)]  # 2 s hands-off, no gusts
    for s in states:
        theta = s.theta_rad
        np.testing.assert_allclose(s.f_pilot_mps2[2], -G * math.cos(theta), atol=0.1)
        np.testing.assert_allclose(s.f_pilot_mps2[0], G * math.sin(theta), atol=0.1)
        assert abs(s.f_pilot_mps2[1]) < 0.02
        assert abs(np.linalg.norm(s.f_pilot_mps2) - G) < 0.1
        assert np.all(np.abs(s.omega_rad_s) < 1e-3)
        assert abs(s.nz_g - 1.0) < 0.01
        assert abs(s.gamma_rad) < math.radians(0.2)


def test_impossible_trim_is_a_clear_error():
    from stewart_twin.core.errors import ConvergenceError

    with pytest.raises(ConvergenceError, match="trim failed for the 737 at 139000 lb"):
        FlightModel("737").trim(altitude_ft=12000, speed_kcas=150, heading_deg=0, weight_lb=139000)


def test_pilot_specific_force_matches_finite_differenced_inertial_velocity():
    """f_pilot = R^T (d/dt v_eye - g): eyepoint velocity v_cg + R (omega x r), central diff."""
    model = FlightModel("737")
    trim = model.trim(altitude_ft=12000, speed_kcas=260, heading_deg=90, weight_lb=130000)
    n = 1400
    f_p, f_cg, v_eye, euler, g_loc, lagged = [], [], [], [], [], []
    for k in range(n):
        # pulls, pushes and rolls with smooth inputs: large rotational terms at the eyepoint
        t = k * model.dt_s
        elev = -0.3 * math.sin(2.0 * math.pi * t / 3.0)
        ail = 0.6 * math.sin(2.0 * math.pi * t / 4.0)
        model.set_controls(Controls(elev, ail, 0.0, trim.controls.throttle, 0.0))
        s = model.step()
        r_ft = np.array(model.eyepoint_from_cg_ft())
        w_i = np.array([model[f"velocities/{a}i-rad_sec"] for a in "pqr"])
        rmat = euler_to_matrix(s.euler_rad)
        v_ned = np.array([model[f"velocities/v-{a}-fps"] for a in ("north", "east", "down")])
        v_eye.append((v_ned + rmat @ np.cross(w_i, r_ft)) * FT_TO_M)
        f_p.append(s.f_pilot_mps2)
        f_cg.append(s.f_cg_mps2)
        euler.append(s.euler_rad)
        g_loc.append(model["accelerations/gravity-ft_sec2"] * FT_TO_M)
        lagged.append([model[f"accelerations/a-pilot-{a}-ft_sec2"] * FT_TO_M for a in "xyz"])
    v_eye, f_p, f_cg, euler = map(np.array, (v_eye, f_p, f_cg, euler))
    dt = model.dt_s
    a_ned = (v_eye[2:] - v_eye[:-2]) / (2 * dt)
    sf_ned = a_ned - np.column_stack([np.zeros(n - 2), np.zeros(n - 2), np.array(g_loc[1:-1])])
    rm = euler_to_matrix(euler[1:-1])
    sf_body = np.einsum("kji,kj->ki", rm, sf_ned)  # R^T
    err = np.abs(sf_body - f_p[1:-1])
    lever = np.abs(f_p - f_cg).max(axis=0)
    assert lever.max() > 0.5  # the eyepoint terms matter in this manoeuvre ...
    assert err.max() < 0.1  # ... and are right (Earth rotation neglected here: ~0.05 m/s^2)
    assert err.max() < 0.3 * lever.max()
    # JSBSim's own a-pilot lags one frame: it is further from the truth than our sample
    lag_err = np.abs(sf_body - np.array(lagged)[1:-1])
    assert np.percentile(lag_err, 99) > np.percentile(err, 99)


# --- the four FAA scenarios ------------------------------------------------------------------


@pytest.fixture(scope="session")
def faa_flights():
    """Each FAA scenario flown once (fly-in, 100 Hz cues), with its metrics."""
    out = {}
    for name in FAA_SCENARIOS:
        sc = load_scenario(SCENARIOS_DIR / f"{name}.toml")
        cues = scenario_cues(sc)
        out[name] = (sc, cues, flight_metrics(cues, sc.upset))
    return out


def _check_faa(name, sc, cues, m):
    assert m.upset_criterion_met, f"{name}: upset point {m}"
    k = int(round(m.upset_time_s / (cues.t_s[1] - cues.t_s[0])))
    phi, theta = cues.euler_rad[k, 0], cues.euler_rad[k, 1]
    assert faa_upset_met(sc.upset, float(np.angle(np.exp(1j * phi))), float(theta))
    # recovered (wings level, flight path within 3 deg) and stays so, with settled flight after
    assert m.recovered_time_s is not None, f"{name} does not end recovered"
    assert m.recovered_time_s < cues.t_s[-1] - 10.0
    assert abs(m.end_phi_deg) < 5.0 and abs(m.end_gamma_deg) < 3.0
    # transport-realistic loads and a positive altitude margin
    assert m.peak_nz_g < 2.5 and m.peak_pilot_nz_g < 2.5 and m.peak_pilot_f_g < 2.5
    assert m.min_altitude_agl_ft > 5000.0
    assert m.min_nz_g > -0.2
    assert np.all(np.isfinite(cues.f_mps2)) and np.all(np.isfinite(cues.omega_rad_s))


@pytest.mark.parametrize("name", FAA_SCENARIOS)
def test_faa_scenario_meets_the_upset_definition_and_ends_recovered(faa_flights, name):
    sc, cues, m = faa_flights[name]
    assert 45.0 <= cues.duration_s <= 60.0
    _check_faa(name, sc, cues, m)
    phase = np.array(cues.phase)
    rec = phase[int(round(m.upset_time_s * sc.washout_rate_hz)) :]
    if sc.upset in ("nose_low", "bank_nose_low"):
        assert m.peak_nz_g > 1.7  # the ~2 g pull
        assert "pull_up" in rec
        assert m.altitude_loss_ft > 500.0
    else:
        assert "unload" in rec
        # the unload after the recognition delay reaches about 0.5 g
        nz = cues.extras["nz_g"][phase == "unload"]
        assert 0.2 < nz.min() < 0.7
    if sc.upset.startswith("bank"):
        assert "roll_level" in rec
        assert m.upset_phi_deg * sc.entry_bank_deg > 0.0  # banked in the scripted direction


@pytest.mark.parametrize("name", FAA_SCENARIOS)
def test_lateral_content_is_not_trivial(faa_flights, name):
    sc, cues, _ = faa_flights[name]
    fy, p, r = cues.f_mps2[:, 1], cues.omega_rad_s[:, 0], cues.omega_rad_s[:, 2]
    # seeded turbulence: wings-level runs are not perfectly symmetric
    assert fy.std() > 0.02 and np.abs(p).max() > math.radians(0.3)
    if sc.upset.startswith("bank"):
        assert np.abs(p).max() > math.radians(8.0) and np.abs(r).max() > math.radians(2.0)
        assert np.abs(fy).max() > 0.5


def test_cues_are_uniform_from_zero_at_the_washout_rate(faa_flights):
    _, cues, _ = faa_flights["nose_high"]
    dt = np.diff(cues.t_s)
    assert cues.t_s[0] == 0.0
    np.testing.assert_allclose(dt, 0.01, rtol=0, atol=1e-12)
    # the start is the clean trim (the gusts fade in), so a washout starts from steady state
    assert np.abs(cues.f_mps2[1] - cues.f_mps2[0]).max() < 1e-3


def test_direct_entry_starts_in_the_upset_and_recovers():
    sc = with_entry_mode(load_scenario(SCENARIOS_DIR / "bank_nose_low.toml"), "direct")
    cues = scenario_cues(sc)
    m = flight_metrics(cues, sc.upset)
    assert m.upset_time_s == 0.0
    assert m.upset_phi_deg == pytest.approx(sc.direct_phi_deg, abs=0.01)
    assert m.upset_theta_deg == pytest.approx(sc.direct_theta_deg, abs=0.01)
    _check_faa("bank_nose_low direct", sc, cues, m)


@pytest.mark.parametrize("name", FAA_SCENARIOS)
def test_direct_entry_all_scenarios(name):
    sc = with_entry_mode(load_scenario(SCENARIOS_DIR / f"{name}.toml"), "direct")
    cues = scenario_cues(sc)
    _check_faa(f"{name} direct", sc, cues, flight_metrics(cues, sc.upset))


def test_pilot_controls_are_rate_limited_so_no_spikes(faa_flights):
    # at 100 Hz the pilot-station force changes smoothly: no sample-to-sample jump > 0.6 m/s^2
    for name, (_, cues, _) in faa_flights.items():
        jump = np.abs(np.diff(cues.f_mps2, axis=0)).max()
        assert jump < 0.6, f"{name}: {jump:.2f} m/s^2 step"


# --- determinism -----------------------------------------------------------------------------


def test_same_scenario_twice_is_bit_identical(tmp_path):
    sc = load_scenario(SCENARIOS_DIR / "nose_low.toml")
    a = fly(flight_setup(sc)).cues  # uncached, two fresh flight models
    b = fly(flight_setup(sc)).cues
    for x, y in ((a.t_s, b.t_s), (a.f_mps2, b.f_mps2), (a.omega_rad_s, b.omega_rad_s),
                 (a.euler_rad, b.euler_rad)):  # fmt: skip
        assert np.array_equal(x, y)
    assert a.phase == b.phase
    assert all(np.array_equal(a.extras[k], b.extras[k]) for k in a.extras)


def test_fresh_process_gives_identical_cues(tmp_path):
    sc = load_scenario(SCENARIOS_DIR / "bank_nose_high.toml")
    here = tmp_path / "here.csv"
    write_cues_csv(scenario_cues(sc), here)
    there = tmp_path / "there.csv"
    code = (
        "import sys; from stewart_twin.cues.scenario import load_scenario, scenario_cues; "
        "from stewart_twin.cues.csv_source import write_cues_csv; "
        "write_cues_csv(scenario_cues(load_scenario(sys.argv[1])), sys.argv[2])"
    )
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    subprocess.run(
        [sys.executable, "-c", code, str(SCENARIOS_DIR / "bank_nose_high.toml"), str(there)],
        check=True,
        env=env,
        timeout=120,
    )
    assert here.read_bytes() == there.read_bytes()


def test_gusts_are_seeded_smooth_and_fade_in():
    a = gust_series(2000, 0.005, 7, 3.0, 1.5)
    assert np.array_equal(a, gust_series(2000, 0.005, 7, 3.0, 1.5))
    assert not np.array_equal(a, gust_series(2000, 0.005, 8, 3.0, 1.5))
    assert np.all(a[0] == 0.0)
    # ft/s per 5 ms step; unsmoothed Gauss-Markov increments would reach ~1 ft/s here
    assert np.abs(np.diff(a, axis=0)).max() < 0.15
    assert a[400:].std() > 0.5
    assert np.all(gust_series(100, 0.005, 7, 0.0, 1.5) == 0.0)


@pytest.mark.parametrize("name", FAA_SCENARIOS)
def test_a320_flies_the_faa_scenarios_too(name):
    sc = load_scenario(SCENARIOS_DIR / f"{name}.toml")
    sc = dataclasses.replace(sc, aircraft="A320", weight_lb=150000.0)
    cues = scenario_cues(sc)
    _check_faa(f"A320 {name}", sc, cues, flight_metrics(cues, sc.upset))
