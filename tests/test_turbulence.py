"""Turbulence models and the wake-vortex encounter: seeding, levels, the wake's rolling moment."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart_twin.cues.aircraft.disturbances import DEFAULT_WAKE, WakeEncounter
from stewart_twin.cues.aircraft.flight import fly
from stewart_twin.cues.aircraft.jsbsim_source import FlightModel
from stewart_twin.cues.scenario import Scenario, flight_setup, fly_scenario, resolve_scenario

ROOT = Path(__file__).resolve().parents[1]

_FLY_AND_HASH = """
import hashlib, json, sys
import numpy as np
from stewart_twin.cues.scenario import Scenario, scenario_cues

out = {}
for model in ("dryden", "tustin"):
    for seed in (5, 6):
        s = Scenario(name="t", upset="level", duration_s=8.0, turbulence_model=model,
                     turbulence_severity="moderate", turbulence_seed=seed)
        c = scenario_cues(s)
        h = hashlib.sha256()
        for a in (c.t_s, c.f_mps2, c.omega_rad_s, c.euler_rad, *c.extras.values()):
            h.update(np.ascontiguousarray(a).tobytes())
        out[f"{model}/{seed}"] = h.hexdigest()
json.dump(out, sys.stdout)
"""


def _hashes_in_a_fresh_process() -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run(
        [sys.executable, "-c", _FLY_AND_HASH], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(run.stdout)


def test_jsbsim_turbulence_is_bit_identical_across_processes_and_differs_by_seed():
    a = _hashes_in_a_fresh_process()
    b = _hashes_in_a_fresh_process()
    assert a == b
    for model in ("dryden", "tustin"):
        assert a[f"{model}/5"] != a[f"{model}/6"]
    assert a["dryden/5"] != a["tustin/5"]


def _level(model: str, severity: str, seed: int = 3, duration_s: float = 25.0) -> Scenario:
    return Scenario(
        name=f"{model}-{severity}",
        upset="level",
        duration_s=duration_s,
        turbulence_model=model,
        turbulence_severity=severity,
        turbulence_seed=seed,
    )


def _rms(scenario: Scenario) -> tuple[float, float]:
    """RMS about the mean of |f| (m/s^2) and |omega| (rad/s) at the pilot, from 5 s on."""
    c = fly(flight_setup(scenario)).cues
    m = c.t_s >= 5.0
    f = c.f_mps2[m] - c.f_mps2[m].mean(axis=0)
    w = c.omega_rad_s[m] - c.omega_rad_s[m].mean(axis=0)
    return math.sqrt((f**2).sum(axis=1).mean()), math.sqrt((w**2).sum(axis=1).mean())


def test_levels_are_ordered_and_scale_with_the_standard_intensity():
    f_l, w_l = _rms(_level("dryden", "light"))
    f_m, w_m = _rms(_level("dryden", "moderate"))
    f_s, w_s = _rms(_level("dryden", "severe"))
    assert 0.0 < f_l < f_m < f_s and 0.0 < w_l < w_m < w_s
    # Same seed, same scale lengths above 2000 ft: the gust velocity is proportional to the
    # intensity (MIL-F-8785C Fig. 7 at 12 000 ft: 5.44 and 8.84 ft/s), and the aircraft's
    # response to these small gusts is close to linear.
    ratio = 8.84 / 5.44
    assert f_m / f_l == pytest.approx(ratio, rel=0.1)
    assert w_m / w_l == pytest.approx(ratio, rel=0.1)


def test_level_flight_without_turbulence_stays_level_and_gusts_stay_the_default():
    s = Scenario(name="x", upset="level", duration_s=5.0, turbulence_sigma_fps=0.0)
    c = fly(flight_setup(s)).cues
    # trimmed, no disturbance: level flight stays level (pilot loops at rest)
    assert np.abs(c.omega_rad_s).max() < 1e-3
    assert flight_setup(Scenario(name="x", upset="nose_low")).turbulence_model == "gusts"


def test_wake_moment_gives_the_roll_acceleration_of_the_rigid_body():
    """One step with the external moment: delta p_dot = Izz L / (Ixx Izz - Ixz^2)."""

    def pdot_after_one_step(moment: float) -> tuple[float, float, float, float]:
        m = FlightModel("737")
        m.trim(altitude_ft=2500.0, speed_kcas=190.0, heading_deg=90.0, weight_lb=110_000.0)
        m.set_roll_moment_ftlb(moment)
        m.step()
        return (
            m["accelerations/pdot-rad_sec2"],
            m["inertia/ixx-slugs_ft2"],
            m["inertia/izz-slugs_ft2"],
            m["inertia/ixz-slugs_ft2"],
        )

    p0, *_ = pdot_after_one_step(0.0)
    p1, ixx, izz, ixz = pdot_after_one_step(1.0e6)
    expected = izz * 1.0e6 / (ixx * izz - ixz**2)
    assert p1 - p0 == pytest.approx(expected, rel=1e-3)


def test_wake_pulse_shape():
    w = WakeEncounter(t_s=2.0, duration_s=2.0, roll_moment_ftlb=1.0)
    t = np.array([0.0, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0])
    np.testing.assert_allclose(w.shape(t), [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0], atol=1e-12)


def test_unopposed_wake_rolls_a_737_to_about_45_deg_in_2_s():
    """The documented size of DEFAULT_WAKE: controls held (recognition delay longer than the
    encounter), no turbulence, no down-wash; bank 2 s after the onset."""
    s = Scenario(
        name="w",
        upset="wake",
        duration_s=14.0,
        altitude_ft=2500.0,
        speed_kcas=190.0,
        weight_lb=110_000.0,
        recognition_delay_s=3.0,
        wake_downwash_fps=0.0,
        turbulence_sigma_fps=0.0,
    )
    assert s.wake == dataclasses.replace(DEFAULT_WAKE, downwash_fps=0.0)
    c = fly_scenario(s).cues
    t0 = DEFAULT_WAKE.t_s
    phi = np.degrees(c.euler_rad[:, 0])
    rolled = phi[np.searchsorted(c.t_s, t0 + 2.0)] - phi[np.searchsorted(c.t_s, t0)]
    assert np.abs(phi[c.t_s <= t0]).max() < 0.1  # wings level (as trimmed) until the onset
    assert 40.0 <= rolled <= 50.0  # rolled right past 30-45 deg in 2 s


def test_bundled_wake_vortex_is_recovered_wings_level_safely():
    s = resolve_scenario("wake_vortex")
    r = fly_scenario(s)
    c = r.cues
    phi = np.degrees(c.euler_rad[:, 0])
    agl_ft = c.extras["altitude_agl_m"] / 0.3048
    assert r.upset_time_s == pytest.approx(s.wake.t_s, abs=0.01)
    assert r.recovery_start_s == pytest.approx(s.wake.t_s + s.recognition_delay_s, abs=0.01)
    assert 30.0 < phi.max() < 50.0  # the pilot stops the roll before the unopposed peak
    assert r.settled_time_s is not None and r.settled_time_s < s.wake.t_s + 10.0
    assert abs(phi[-1]) < 5.0
    assert agl_ft.min() > 2000.0
    assert c.phase[0] == "trim" and "recognition" in c.phase and c.phase[-1] == "settled"
