"""Classical-washout tuning: the fast path is the real washout, the objective is honest."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from stewart_twin import registry
from stewart_twin.analysis.tuning import (
    DEFAULT_GAINS_1RAD_S,
    GAIN_FLOOR_FRACTION,
    PENALTY,
    TUNED_BOUNDS,
    ScenarioData,
    evaluate,
    gain_deficit,
    objective,
    params_from_vector,
    pattern_search,
    tune,
    vector_from_params,
)
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.platform.head import head_motion
from stewart_twin.platform.kinematics import GEOMETRY
from stewart_twin.registry import TUNED_PATH, load_tuned_params
from stewart_twin.washout.classical import (
    ClassicalParams,
    ClassicalWashout,
    classical_commands,
    direct_gains,
)

DT = 0.01
G = GRAVITY_MPS2


def synthetic_cues(duration_s: float = 12.0, scale: float = 1.0) -> AircraftCues:
    """Upset-like cues: surge and sway onsets, a heave g-load, roll/pitch/yaw rate pulses."""
    t = np.arange(0.0, duration_s, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    w = np.zeros((t.size, 3))
    on = lambda a, b: ((t >= a) & (t < b)).astype(float)  # noqa: E731
    f[:, 0] += scale * 2.5 * on(1.0, 5.0) - scale * 1.5 * on(7.0, 9.0)
    f[:, 1] += scale * 1.2 * np.sin(1.3 * t) * on(2.0, 8.0)
    f[:, 2] += -scale * 0.6 * G * on(3.0, 5.0) + scale * 0.3 * G * on(8.0, 9.0)
    w[:, 0] = scale * np.radians(25.0) * on(2.0, 4.0) - scale * np.radians(15.0) * on(6.0, 7.5)
    w[:, 1] = scale * np.radians(8.0) * np.sin(0.9 * t) * on(1.0, 10.0)
    w[:, 2] = scale * np.radians(6.0) * on(4.0, 6.0)
    return AircraftCues("synthetic", t, f, w)


def step_loop(p: ClassicalParams, cues: AircraftCues) -> np.ndarray:
    w = ClassicalWashout(p, dt_s=DT)
    w.reset(cues.sample(0))
    rows = []
    for k in range(len(cues)):
        c = w.step(CueSample(float(cues.t_s[k]), cues.f_mps2[k], cues.omega_rad_s[k]))
        rows.append(np.concatenate([c.pose, c.vel, c.acc]))
    return np.array(rows)


@pytest.mark.parametrize("seed", [None, 1, 2])
def test_batch_path_equals_step_loop(seed: int | None) -> None:
    """``ClassicalWashout.commands`` (the tuner's fast path) equals the ``step`` loop."""
    cues = synthetic_cues(scale=1.5)  # big enough to engage the tilt-rate and final limiters
    if seed is None:
        p = ClassicalParams()
    else:
        rng = np.random.default_rng(seed)
        lo = np.array([b[0] for b in TUNED_BOUNDS.values()])
        hi = np.array([b[1] for b in TUNED_BOUNDS.values()])
        p = params_from_vector(rng.uniform(lo, hi))
    ref = step_loop(p, cues)
    pose, vel, acc = classical_commands(p, cues.f_mps2, cues.omega_rad_s, DT)
    fast = np.hstack([pose, vel, acc])
    scale = np.maximum(1.0, np.abs(ref).max(axis=0))
    assert np.max(np.abs(fast - ref) / scale) < 1e-8
    assert np.abs(ref).max() > 0.05  # the cues really move the platform


def test_head_motion_rest_tilt_and_heave() -> None:
    n = 50
    pose = np.zeros((n, 6))
    f, om = head_motion(pose, np.zeros((n, 6)), np.zeros((n, 6)), DT)
    assert np.allclose(f, [0.0, 0.0, -G], atol=1e-12) and np.allclose(om, 0.0)
    # sustained nose-up tilt: felt as +g sin(theta) in surge (project convention)
    theta = np.radians(10.0)
    pose[:, 4] = theta
    f, om = head_motion(pose, np.zeros((n, 6)), np.zeros((n, 6)), DT)
    assert np.allclose(f[2:-2], [G * np.sin(theta), 0.0, -G * np.cos(theta)], atol=1e-9)
    # constant upward platform acceleration (z down: acc_z < 0) increases the felt 1 g
    acc = np.zeros((n, 6))
    acc[:, 2] = -2.0
    f, _ = head_motion(np.zeros((n, 6)), np.zeros((n, 6)), acc, DT)
    assert np.allclose(f[1:, 2], -G - 2.0, atol=1e-12)
    # a constant roll rate is seen by the gyro as p
    vel = np.zeros((n, 6))
    vel[:, 3] = 0.2
    _, om = head_motion(np.zeros((n, 6)), vel, np.zeros((n, 6)), DT)
    assert np.allclose(om[1:], [0.2, 0.0, 0.0])


def test_trimmed_flight_scores_zero_at_neutral() -> None:
    t = np.arange(0.0, 5.0, DT)
    cues = AircraftCues("level", t, np.tile([0.0, 0.0, -G], (t.size, 1)), np.zeros((t.size, 3)))
    ev = evaluate(ClassicalParams(), ScenarioData.from_cues(cues, DT))
    assert ev.score < 1e-9
    assert ev.rod_excess_m == 0.0
    assert abs(ev.leg_min_m - GEOMETRY.rod_mid_m) < 1e-3
    assert abs(ev.leg_max_m - GEOMETRY.rod_mid_m) < 1e-3


def test_objective_penalises_rod_violation() -> None:
    # a long sustained surge push with a slow washout drives the legs past the stroke
    t = np.arange(0.0, 8.0, DT)
    f = np.tile([0.0, 0.0, -G], (t.size, 1))
    f[(t > 1.0) & (t < 3.0), 0] += 6.0
    data = [ScenarioData.from_cues(AircraftCues("push", t, f, np.zeros((t.size, 3))), DT)]
    slow = dataclasses.replace(
        ClassicalParams(),
        hp_trans_gain_x=1.0,
        hp_trans_omega_x_rad_s=0.5,
        hp_trans_omega_m_x_rad_s=0.05,
        f_limit_x_mps2=3.5,
    )
    ev = evaluate(slow, data[0])
    assert ev.rod_excess_m > 0.0
    assert objective(vector_from_params(slow), data) >= PENALTY
    ok = objective(vector_from_params(ClassicalParams()), data)
    assert ok < PENALTY


def test_bounds_keep_channels_alive_and_contain_defaults() -> None:
    for name, (lo, hi) in TUNED_BOUNDS.items():
        assert 0.0 < lo < hi
        if "_gain_" in name or "_scale_" in name:
            assert lo >= 0.3, name  # a tuner may not switch a channel off
    x = vector_from_params(ClassicalParams())
    assert params_from_vector(x) == ClassicalParams()  # the defaults lie inside the bounds


def test_direct_gains_match_the_closed_form_filters() -> None:
    p = dataclasses.replace(
        ClassicalParams(),
        hp_trans_gain_y=0.7,
        hp_trans_zeta_y=0.8,
        hp_trans_omega_y_rad_s=3.0,
        hp_trans_omega_m_y_rad_s=0.4,
        f_scale_y=0.9,
        hp_rot_gain_yaw=0.8,
        hp_rot_zeta_yaw=1.3,
        hp_rot_omega_yaw_rad_s=1.7,
    )
    for w in (0.3, 1.0, 4.0):
        s = 1j * w
        sway = 0.9 * 0.7 * s**3 / ((s**2 + 2 * 0.8 * 3.0 * s + 9.0) * (s + 0.4))
        yaw = 0.8 * s**2 / (s**2 + 2 * 1.3 * 1.7 * s + 1.7**2)
        g = direct_gains(p, w)
        assert g[1] == pytest.approx(abs(sway), rel=1e-12)
        assert g[5] == pytest.approx(abs(yaw), rel=1e-12)
    # literature defaults: roll k = 0.5, zeta = 1, w = 1 -> 0.5 / |2j| at 1 rad/s
    assert DEFAULT_GAINS_1RAD_S[3] == pytest.approx(0.25, rel=1e-12)


def test_objective_rejects_a_channel_switched_off_by_its_break_frequency() -> None:
    # every parameter inside its bound, yet roll is cut to 0.075 at 1 rad/s (first tuning)
    data = [ScenarioData.from_cues(synthetic_cues(duration_s=4.0), DT)]
    off = dataclasses.replace(
        ClassicalParams(), hp_rot_gain_roll=0.5, hp_rot_zeta_roll=1.5, hp_rot_omega_roll_rad_s=2.0
    )
    x = vector_from_params(off)
    assert params_from_vector(x) == off  # inside every single-parameter bound
    assert direct_gains(off)[3] < GAIN_FLOOR_FRACTION * DEFAULT_GAINS_1RAD_S[3]
    assert gain_deficit(off) > 0.0
    assert objective(x, data) >= PENALTY
    assert gain_deficit(ClassicalParams()) == 0.0


def test_tuner_is_seeded_and_worker_independent() -> None:
    data = [ScenarioData.from_cues(synthetic_cues(duration_s=4.0), DT)]
    a = tune(data, seed=3, popsize=1, maxiter=2, workers=1)
    b = tune(data, seed=3, popsize=1, maxiter=2, workers=2)
    assert a.params == b.params and a.objective == b.objective
    assert a.objective <= a.default_objective  # defaults are a population member


def test_shipped_parameter_set_loads_within_bounds() -> None:
    if not TUNED_PATH.exists():
        pytest.skip("classical_tuned.json not generated yet (stewart-twin tune)")
    p = load_tuned_params()
    for name, (lo, hi) in TUNED_BOUNDS.items():
        assert lo <= getattr(p, name) <= hi, name
    doc = json.loads(TUNED_PATH.read_text())
    assert doc["settings"]["seed"] == 8
    # no channel switched off: every direct gain at 1 rad/s above the floor
    assert gain_deficit(p) == 0.0
    assert np.all(direct_gains(p) >= GAIN_FLOOR_FRACTION * DEFAULT_GAINS_1RAD_S)


def test_tuned_beats_defaults_on_every_faa_scenario_fast_path() -> None:
    from stewart_twin.analysis.tuning import load_faa_data

    p = load_tuned_params()
    for d in load_faa_data():
        e0, e1 = evaluate(ClassicalParams(), d), evaluate(p, d)
        assert e1.rod_excess_m == 0.0, d.name
        assert e1.score < e0.score, d.name


def test_classical_tuned_is_registered_with_the_pipeline() -> None:

    assert "classical-tuned" in registry.WASHOUTS
    assert "classical-tuned" in registry.COMPARE_WASHOUTS
    if TUNED_PATH.exists():
        w = registry.make_washout("classical-tuned", synthetic_cues(duration_s=1.0), DT)
        assert isinstance(w, ClassicalWashout) and w.params == load_tuned_params()


def test_pattern_search_finds_a_separable_minimum_and_respects_min_improvement() -> None:
    """Compass search on a quadratic with its minimum inside the box; gains below the
    threshold are not taken (the start is then returned)."""
    target = np.array([0.3, -0.45, 0.8])
    lo, hi = -np.ones(3), np.ones(3)
    calls: list[int] = []

    def batch(xs: list[np.ndarray]) -> list[float]:
        calls.append(len(xs))
        return [float(np.sum((x - target) ** 2)) for x in xs]

    x, f, n = pattern_search(batch, np.zeros(3), lo, hi, min_step=1e-4, max_sweeps=60)
    assert np.max(np.abs(x - target)) < 1e-3 and f < 1e-6
    assert n == sum(calls)
    x0 = np.zeros(3)
    x, f, n = pattern_search(batch, x0, lo, hi, max_sweeps=5, min_improvement=10.0)
    assert np.array_equal(x, x0) and f == float(np.sum(target**2))
