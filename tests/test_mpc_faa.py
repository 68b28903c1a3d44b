"""MPC vs classical washout on the four FAA upset scenarios (commands, no MuJoCo).

Both washouts are stepped through the same JSBSim cues; the commands are turned into the
specific force and rate they give at the pilot's head by exact rigid-body kinematics
(:func:`stewart_twin.platform.head.head_motion`: lever arm, rotation of the translational
acceleration into the head frame, Euler rates to body rates) and scored with
:func:`stewart_twin.perception.scoring.score_perception` (mean over channels of the RMS perceived
error
relative to each channel's cue). Flies four scenarios and runs 4 x 4500+ MPC steps (~20 s).
The MuJoCo closed loop numbers are in ``tools/bench_loop_scores.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from stewart_twin.batch.spec import load_spec
from stewart_twin.batch.sweep import fly_task
from stewart_twin.core.resources import SWEEPS_DIR
from stewart_twin.cues.base import CueSample
from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
from stewart_twin.perception.scoring import score_perception
from stewart_twin.perception.vestibular import perceive
from stewart_twin.platform.head import head_motion
from stewart_twin.washout.classical import ClassicalWashout
from stewart_twin.washout.mpc import MPCWashout
from stewart_twin.washout.platform_model import run_washout

DT = 0.01


def head_score(washout, cues) -> float:
    ref = perceive(cues.f_mps2, cues.omega_rad_s, DT).all6
    pose, vel, acc = run_washout(washout, cues.f_mps2, cues.omega_rad_s, cues.t_s)
    f, om = head_motion(pose, vel, acc, DT)
    return score_perception(ref, perceive(f, om, DT).all6, DT)[1]


@pytest.mark.parametrize("name", FAA_SCENARIOS)
def test_mpc_beats_classical_on_faa_scenario(name: str) -> None:
    cues = scenario_cues(resolve_scenario(name), DT)
    classical = head_score(ClassicalWashout(dt_s=DT), cues)
    mpc = MPCWashout(dt_s=DT)
    score = head_score(mpc, cues)
    fb = {k: v for k, v in mpc.stats.fallbacks.items() if v}
    print(f"{name}: classical {classical:.3f}  mpc {score:.3f}  ratio {score / classical:.3f} {fb}")
    # Measured 0.76-0.86 (MuJoCo loop: 0.76-0.87); the bound keeps a margin for other machines'
    # floating point, not for a regression.
    assert score < 0.93 * classical
    assert mpc.stats.fallbacks["infeasible"] + mpc.stats.fallbacks["failed"] < 0.01 * len(cues)
    assert mpc.stats.max_rod_violation_m == 0.0 and mpc.stats.max_box_violation < 1e-6


def test_rod_margin_slack_is_not_bought_with_a_jolt() -> None:
    """A flight of the bundled test population (A320 bank nose-high) whose hard QP is
    infeasible for a few steps at the roll-out: the soft re-plan needs about 3 mm of slack in
    the rod rows' 0.04 m margin. Priced ten times the other rows, that slack was bought with a
    surge acceleration of +7 then -5.6 m/s^2 (a perceived surge jolt of 6 m/s^2 in the twin);
    priced like them, the command stays smooth and the slack stays well inside the margin."""
    plan = load_spec(SWEEPS_DIR / "test.toml")
    flight = next(f for f in plan.flights if f.flight_id.startswith("88d1c184"))
    cues = fly_task(flight.scenario)
    mpc = MPCWashout(dt_s=DT)
    f, w, t = cues.f_mps2, cues.omega_rad_s, cues.t_s
    mpc.reset(CueSample(t[0], f[0], w[0]))
    acc = np.array([mpc.step(CueSample(t[k], f[k], w[k])).acc for k in range(1900)])
    assert mpc.stats.soft_solves >= 1  # the case is exercised (measured 4)
    assert mpc.stats.max_slack < 0.01  # measured 2.7 mm
    # largest change of the commanded acceleration in one 10 ms step: measured 1.6 m/s^2
    # (12.7 with the tenfold rod price)
    assert np.abs(np.diff(acc[:, 0])).max() < 4.0
