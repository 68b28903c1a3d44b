"""The closed loop in the MuJoCo twin: frame consistency, rest, containment of faults."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_twin import loop as pipeline
from stewart_twin import registry
from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import GRAVITY_MPS2, gravity_specific_force_body
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import perceive
from stewart_twin.platform import kinematics
from stewart_twin.platform.head import head_motion
from stewart_twin.washout.base import PoseCommand

DT = 0.01


def level_cues(duration_s: float, name: str = "level") -> AircraftCues:
    n = int(round(duration_s / DT)) + 1
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    return AircraftCues(name, t, f, np.zeros((n, 3)))


class TiltWashout:
    """Test double: a smooth ramp to a constant tilt, then hold (ignores the cues)."""

    def __init__(self, axis: int, angle_rad: float, ramp_s: float = 1.5, dt_s: float = DT):
        self.dt_s = dt_s
        self.axis, self.angle, self.ramp = axis, angle_rad, ramp_s
        self.t = 0.0

    def reset(self, first: CueSample) -> None:
        self.t = 0.0

    def step(self, sample: CueSample) -> PoseCommand:
        s = min(self.t / self.ramp, 1.0)
        shape = 0.5 - 0.5 * np.cos(np.pi * s)
        rate = 0.5 * np.pi * np.sin(np.pi * s) / self.ramp if s < 1.0 else 0.0
        acc = 0.5 * np.pi**2 * np.cos(np.pi * s) / self.ramp**2 if s < 1.0 else 0.0
        pose, vel, a = np.zeros(6), np.zeros(6), np.zeros(6)
        pose[self.axis] = self.angle * shape
        vel[self.axis] = self.angle * rate
        a[self.axis] = self.angle * acc
        self.t += self.dt_s
        return PoseCommand(pose, vel, a)


@pytest.mark.parametrize(("axis", "angle_deg"), [(4, 5.0), (3, -4.0)])
def test_constant_tilt_gives_the_predicted_perceived_specific_force(
    axis: int, angle_deg: float
) -> None:
    """Frame consistency twin <-> frames <-> vestibular model for a held tilt."""
    cues = level_cues(6.0)
    angle = np.radians(angle_deg)
    res = pipeline.run_closed_loop(
        cues, TiltWashout(axis, angle), washout_name="tilt", config=pipeline.LoopConfig()
    )
    # the safety layer ramps authority in over its engage ramp; by 5 s the tilt is held
    euler = np.zeros(3)
    euler[axis - 3] = angle
    f_expected = gravity_specific_force_body(euler)
    tail = res.t_s > 5.0
    np.testing.assert_allclose(res.pose_m[tail, axis], angle, atol=5e-4)
    np.testing.assert_allclose(res.sim[tail, :3], np.tile(f_expected, (tail.sum(), 1)), atol=5e-3)
    # sign convention: nose-up pitch -> +f_x, right roll -> -f_y
    if axis == 4:
        assert res.sim[tail, 0].mean() > 0.8 * GRAVITY_MPS2 * np.sin(angle)
    else:
        assert np.sign(res.sim[tail, 1].mean()) == -np.sign(angle)
    # what the vestibular model predicts for the measured (quasi-static) tilt history
    f_quasi = gravity_specific_force_body(res.pose_m[:, 3:])
    pred = perceive(f_quasi, np.zeros_like(f_quasi), DT).f_mps2
    np.testing.assert_allclose(res.perceived[tail, :3], pred[tail], atol=2e-3)
    # and the perceived tilt is a real signal, far above that tolerance
    assert np.max(np.abs(pred[tail, :2] - pred[0, :2])) > 0.3


def test_zero_cues_stay_neutral_and_score_perfectly() -> None:
    for name in ("classical", "mpc"):
        res = pipeline.run_closed_loop(level_cues(3.0), name)
        assert np.max(np.abs(res.command)) < 1e-9, name
        assert np.max(np.abs(res.pose_m[:, :3])) < 1e-4, name
        assert np.max(np.abs(res.pose_m[:, 3:])) < 1e-4, name
        neutral = kinematics.GEOMETRY.neutral_leg_lengths_m
        assert np.max(np.abs(res.leg_m - neutral)) < 1e-4, name
        np.testing.assert_allclose(
            res.sim[:, :3], [[0, 0, -GRAVITY_MPS2]] * len(res.t_s), atol=2e-3
        )
        assert res.score < 1e-3, (name, res.score)
        m = res.metrics
        assert m["legs"]["violations_cmd"] == 0 and m["legs"]["violations_measured"] == 0
        for ch in m["channels"].values():
            assert ch["false_cue_s"] == 0.0


class RaisingWashout(TiltWashout):
    def __init__(self, fail_at: int) -> None:
        super().__init__(4, 0.05)
        self.k, self.fail_at = 0, fail_at

    def step(self, sample: CueSample) -> PoseCommand:
        self.k += 1
        if self.k == self.fail_at:
            raise RuntimeError("solver exploded")
        return super().step(sample)


def test_a_raising_washout_is_contained_and_counted() -> None:
    res = pipeline.run_closed_loop(level_cues(2.0), RaisingWashout(50), washout_name="bad")
    assert res.metrics["safety"]["washout_exception"] == 1
    assert "solver exploded" in res.metrics["washout_first_error"]
    assert np.isnan(res.command[49]).all() and np.isfinite(res.command[50]).all()
    assert np.all(np.isfinite(res.leg_m))


def test_solver_stats_become_the_solver_block() -> None:
    class WithStats(TiltWashout):
        def __init__(self) -> None:
            super().__init__(4, 0.0)
            self.stats = {
                "solve_times_s": [1e-3, 2e-3, 3e-3],
                "fallbacks": {"failed": 2, "overrun": 1, "shifted": 2, "brake": 1},
            }

    res = pipeline.run_closed_loop(level_cues(1.0), WithStats(), washout_name="stub")
    s = res.metrics["solver"]
    assert s["median_ms"] == pytest.approx(2.0)
    assert s["max_ms"] == pytest.approx(3.0)
    assert s["fallbacks"] == 3
    assert res.metrics["washout"] == "stub"
    assert pipeline.run_closed_loop(level_cues(1.0), "classical").metrics["solver"] is None


def test_bad_cues_fail_before_anything_runs() -> None:
    cues = level_cues(1.0)
    t = cues.t_s.copy()
    t[50:] += 0.005  # non-uniform
    bad = AircraftCues("gappy", t, cues.f_mps2, cues.omega_rad_s)
    with pytest.raises(UserError, match="uniformly"):
        pipeline.run_closed_loop(bad, "classical")
    f = cues.f_mps2.copy()
    f[10, 2] = np.nan
    with pytest.raises(UserError):
        pipeline.run_closed_loop(AircraftCues("nan", cues.t_s, f, cues.omega_rad_s), "classical")
    with pytest.raises(UserError, match="unknown washout"):
        pipeline.run_closed_loop(cues, "nonsense")


def test_register_washout_extends_the_registry() -> None:
    registry.register_washout("tilt-test", lambda cues, dt: TiltWashout(4, 0.01, dt_s=dt))
    try:
        res = pipeline.run_closed_loop(level_cues(1.0), "tilt-test")
        assert res.washout == "tilt-test"
    finally:
        del registry.WASHOUTS["tilt-test"]


def test_measured_pose_rate_matches_finite_difference() -> None:
    from stewart_twin.platform.twin import StewartTwin

    tw = StewartTwin()
    tw.reset()
    poses, rates = [], []
    for k in range(150):
        t = k * DT
        w = np.array([1.0, 1.3, 0.7, 1.0, 0.9, 1.1])
        amp = np.array([0.05, 0.03, 0.04, 0.05, 0.04, 0.03])
        pose, vel = amp * np.sin(w * t), amp * w * np.cos(w * t)
        tw.set_leg_commands(kinematics.leg_lengths(pose), kinematics.pose_rate_jacobian(pose) @ vel)
        r = tw.step(10)
        poses.append(r.pose)
        rates.append(pipeline.measured_pose_rate(r))
    p, v = np.array(poses), np.array(rates)
    fd = (p[2:] - p[:-2]) / (2 * DT)
    assert np.max(np.abs(fd - v[1:-1])) < 3e-3
    assert np.max(np.abs(v)) > 0.02


def test_same_run_twice_is_bit_identical() -> None:
    n = 201
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += np.exp(-(((t - 1.0) / 0.3) ** 2))
    cues = AircraftCues("pulse", t, f, np.zeros((n, 3)))
    a = pipeline.run_closed_loop(cues, "classical")
    b = pipeline.run_closed_loop(cues, "classical")
    for name in ("command", "leg_cmd_m", "leg_m", "sim", "perceived"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_ideal_head_motion_analytic_cases() -> None:
    """The ideal platform's head motion (pose only), sampled like the loop: sample k is row k-1."""
    n = 1001
    t = np.arange(n) * DT
    off = np.array([0.0, 0.0, -1.0])  # head 1 m above the platform (z down)
    # sample 0 is the parked platform at rest, whatever the first command
    pose = np.zeros((n, 6))
    pose[:, 3:] = [0.05, -0.08, 0.3]
    f, om = head_motion(pose, None, None, DT, off)
    np.testing.assert_allclose(f[0], [0.0, 0.0, -GRAVITY_MPS2], atol=1e-12)
    # constant tilt (held from sample 1 on; sample 1 is the jump from park): gravity only
    np.testing.assert_allclose(f[2:], np.tile(gravity_specific_force_body(pose[0, 3:]), (n - 2, 1)))
    np.testing.assert_allclose(om[2:], 0.0, atol=1e-12)
    # heave sine (z down): f_z = a_z - g, one sample late
    w = 2 * np.pi * 0.5
    t_cmd = t - DT  # the time of the command the loop samples
    pose = np.zeros((n, 6))
    pose[:, 2] = 0.1 * np.sin(w * t)
    f, _ = head_motion(pose, None, None, DT, off)
    inner = slice(2, -2)
    np.testing.assert_allclose(
        f[inner, 2], -GRAVITY_MPS2 - 0.1 * w**2 * np.sin(w * t_cmd[inner]), atol=2e-3
    )
    # slow pitch rate: q = theta_dot, and the head (above the pivot) is swung backwards
    pose = np.zeros((n, 6))
    pose[:, 4] = 0.1 * np.sin(w * t)
    _, om = head_motion(pose, None, None, DT, off)
    np.testing.assert_allclose(om[inner, 1], 0.1 * w * np.cos(w * t_cmd[inner]), atol=1e-3)


def test_head_motion_from_pose_equals_head_motion_from_commanded_derivatives() -> None:
    """The differenced pose and the commanded vel/acc give the same head motion (smooth case)."""
    n = 801
    t = np.arange(n) * DT
    w = np.array([1.1, 0.7, 1.9, 0.9, 1.3, 0.5])
    amp = np.array([0.1, 0.08, 0.05, 0.08, 0.06, 0.2])
    pose = amp * np.sin(w * t[:, None])
    vel = amp * w * np.cos(w * t[:, None])
    acc = -amp * w**2 * np.sin(w * t[:, None])
    f_p, om_p = head_motion(pose, None, None, DT)
    f_c, om_c = head_motion(pose, vel, acc, DT)
    inner = slice(2, -2)
    assert np.max(np.abs(f_p[inner] - f_c[inner])) < 1e-3  # O(dt^2) of 0.1 m/s^2 accelerations
    assert np.max(np.abs(om_p[inner] - om_c[inner])) < 1e-3
    # the lever arm: pitching about the pivot moves the head (1 m above) in surge
    assert np.max(np.abs(f_c[:, 0])) > 0.5


def test_ideal_platform_score_is_reported_and_close_to_the_twin_for_gentle_motion() -> None:
    n = 401
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += 0.6 * np.exp(-(((t - 2.0) / 0.5) ** 2))
    res = pipeline.run_closed_loop(AircraftCues("gentle", t, f, np.zeros((n, 3))), "classical")
    ideal = res.metrics["ideal_platform"]
    assert ideal["score_command"] > 0 and ideal["score_limited"] > 0
    assert abs(res.score - ideal["score_limited"]) < 0.1 * res.score
    assert res.limited_pose is not None and res.limited_pose.shape == res.command.shape


def test_safety_activity_of_the_washout_phase_excludes_the_park_ramp() -> None:
    # a tilt far beyond Table 4 (0.6 rad pitch): the pose stage limits it for most of the run
    res = pipeline.run_closed_loop(level_cues(3.0), TiltWashout(4, 0.6), washout_name="tilt")
    m = res.metrics
    phase = m["safety_washout_phase"]
    assert phase["steps"] == len(res.t_s)
    per_kind = phase["steps_active"]
    assert per_kind.get("pose_pos_limit", 0) > 0
    # a step with two kinds active counts once
    assert max(per_kind.values()) <= phase["steps_any_active"] <= sum(per_kind.values())
    assert phase["active_fraction"] == phase["steps_any_active"] / phase["steps"]
    # the whole-run counts include the park ramp, the phase counts do not
    for kind, n in per_kind.items():
        assert n <= m["safety_steps_active"][kind]
    quiet = pipeline.run_closed_loop(level_cues(2.0), "mpc").metrics["safety_washout_phase"]
    assert quiet["steps_any_active"] == 0 and quiet["steps_active"] == {}
