"""Safety layer: invariants of the leg commands whatever comes in, plus screening and ramps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import TABLE4
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.cues.validation import validate_cues
from stewart_twin.perception.vestibular import TABLE1
from stewart_twin.platform.kinematics import GEOMETRY, leg_lengths, pose_leg_lengths
from stewart_twin.platform.safety import (
    COUNTER_KINDS,
    SafetyLayer,
    SafetyParams,
    braking_speed,
    engage_profile,
    park_profile,
    park_ramp_s_for,
)
from stewart_twin.washout.base import PoseCommand

DT = 0.01
Z6 = np.zeros(6)


def cmd(pose) -> PoseCommand:
    return PoseCommand(np.asarray(pose, dtype=float), Z6, Z6)


def run(layer: SafetyLayer, commands, authority=None, estop_at=None):
    """Step the layer; returns (lengths (N+1,6), vel (N,6), pose (N+1,6)) incl. the reset state."""
    first = layer.reset()
    lengths, vel, pose = [first.lengths_m], [], [first.pose]
    for k, c in enumerate(commands):
        if k == estop_at:
            layer.estop()
        a = 1.0 if authority is None else authority[k]
        out = layer.step(c, a)
        lengths.append(out.lengths_m)
        vel.append(out.vel_mps)
        pose.append(out.pose)
    return np.array(lengths), np.array(vel), np.array(pose)


def assert_leg_invariants(layer: SafetyLayer, lengths, vel) -> None:
    p = layer.params
    assert np.all(np.isfinite(lengths)) and np.all(np.isfinite(vel))
    assert lengths.min() >= layer.leg_min_m - 1e-12
    assert lengths.max() <= layer.leg_max_m + 1e-12
    assert layer.leg_min_m == pytest.approx(GEOMETRY.rod_min_m + p.rod_margin_m)
    fd_vel = np.diff(lengths, axis=0) / layer.dt_s
    np.testing.assert_allclose(vel, fd_vel, rtol=0, atol=1e-10)
    assert np.abs(fd_vel).max() <= p.leg_vel_max_mps * (1 + 1e-9) + 1e-10
    acc = np.diff(np.vstack([Z6, fd_vel]), axis=0) / layer.dt_s
    assert np.abs(acc).max() <= p.leg_acc_max_mps2 * (1 + 1e-9) + 1e-7


def pose_rates(pose):
    v = np.diff(pose, axis=0) / DT
    a = np.diff(np.vstack([Z6, v]), axis=0) / DT
    return v, a


# ------------------------------------------------------------------------------ parameters


@pytest.mark.parametrize(
    "field,value",
    [
        ("rod_margin_m", -0.01),
        ("rod_margin_m", 0.2),
        ("leg_vel_max_mps", 0.0),
        ("leg_acc_max_mps2", math.nan),
        ("rod_brake_acc_mps2", 100.0),
        ("estop_acc_mps2", 0.0),
        ("approach_fraction", 1.5),
        ("park_ramp_s", 0.0),
        ("engage_ramp_s", -1.0),
        ("fk_max_iter", 0),
    ],
)
def test_params_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        SafetyParams(**{field: value})


def test_default_leg_limits_match_the_twin_and_table4():
    """Leg limits: within the twin's slew limit, and covering each Table 4 single-axis rate."""
    from stewart_twin.platform.kinematics import pose_rate_jacobian

    p = SafetyParams()
    jac = pose_rate_jacobian(np.zeros(6))
    single_axis_leg_rate = (np.abs(jac) * TABLE4.vel_max).max(axis=0)
    assert np.all(single_axis_leg_rate <= p.leg_vel_max_mps)
    try:
        from stewart_twin.platform.twin import StewartTwin
    except ImportError:  # pragma: no cover
        pytest.skip("twin not available")
    twin = StewartTwin()
    assert p.leg_vel_max_mps <= twin.slew_limit_mps.min()
    np.testing.assert_allclose(twin.leg_range_m, [[GEOMETRY.rod_min_m, GEOMETRY.rod_max_m]] * 6)


# ------------------------------------------------------------------------------ braking curve


def test_braking_curve_is_exact_and_invariant():
    """From any state on the curve, braking at a per step stops before the wall, and the curve
    is within a dt / (8 n) of the exact discrete stopping speed n a dt."""
    dt, a = 0.01, 4.0
    rng = np.random.default_rng(3)
    for d0 in np.concatenate([rng.uniform(0, 0.3, 200), [0.0, 1e-6, 1e-3]]):
        v = float(braking_speed(d0, a, dt))
        assert v >= 0.0
        x, d = 0.0, d0
        while v > 0.0:  # the first step moves at v, then brake by a*dt per step
            x += v * dt
            assert x <= d0 + 1e-12
            nxt = max(v - a * dt, 0.0)
            d = d0 - x
            assert nxt <= braking_speed(d, a, dt) + 1e-12  # invariance of the set
            v = nxt
    # tightness: n a dt stops in exactly (n(n+1)/2) a dt^2
    for n in range(1, 30):
        d = 0.5 * n * (n + 1) * a * dt * dt
        vb = float(braking_speed(d, a, dt))
        assert n * a * dt - 1.01 * a * dt / (8 * n) <= vb <= n * a * dt + 1e-15


def test_single_pose_ik_equals_batch_ik_bit_for_bit():
    # the layer's hot path (one pose) and the batched kinematics are one function
    rng = np.random.default_rng(0)
    poses = rng.normal(size=(50, 6)) * np.array([0.3, 0.3, 0.2, 0.3, 0.3, 0.4])
    batch = leg_lengths(poses)
    for p, ref in zip(poses, batch, strict=True):
        np.testing.assert_array_equal(leg_lengths(p), ref)
        np.testing.assert_array_equal(
            pose_leg_lengths(p, *GEOMETRY.ik_args), ref
        )  # the compiled steps' IK


# ------------------------------------------------------------------------------ pass-through


def test_feasible_command_passes_through_exactly():
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    t = np.arange(1, 1001) * DT
    amp = np.array([0.1, 0.08, 0.05, 0.05, 0.04, 0.06])
    poses = (1 - np.cos(2 * np.pi * 0.3 * t))[:, None] * amp  # starts at rest at neutral
    lengths, vel, pose = run(layer, [cmd(p) for p in poses])
    np.testing.assert_allclose(pose[1:], poses, rtol=0, atol=1e-12)
    np.testing.assert_allclose(lengths[1:], leg_lengths(poses), rtol=0, atol=1e-12)
    assert sum(layer.counters.values()) == 0, layer.counters
    assert set(layer.counters) == set(COUNTER_KINDS)


def test_engage_ramps_authority_in():
    ramp = 2.0
    layer = SafetyLayer(SafetyParams(engage_ramp_s=ramp), dt_s=DT)
    target = np.array([0.05, 0.0, 0.0, 0.0, 0.03, 0.0])
    n = int(4 / DT)
    _, _, pose = run(layer, [cmd(target)] * n)
    k_ramp = int(round(ramp / DT))
    gain = np.array([engage_profile((k + 1) * DT, ramp) for k in range(n)])
    # after the ramp the pose is the target; during it, it follows gain * target
    np.testing.assert_allclose(pose[k_ramp + 2 :], np.tile(target, (n - k_ramp - 1, 1)), atol=1e-12)
    np.testing.assert_allclose(pose[1 : k_ramp + 1], gain[:k_ramp, None] * target, atol=1e-9)
    # zero rate at both ends, peak rate pi/(2 ramp) * amplitude
    v, _ = pose_rates(pose)
    assert np.abs(v[:, 0]).max() == pytest.approx(math.pi / (2 * ramp) * 0.05, rel=2e-3)


def test_a_washout_starting_at_rest_engages_at_once():
    """A first command at the parked pose has nothing to ramp in: a slow motion that starts
    there is passed through unscaled (a ramp would multiply it by the raised cosine)."""
    layer = SafetyLayer(SafetyParams(engage_ramp_s=2.0), dt_s=DT)
    n = int(3 / DT)
    t = np.arange(n) * DT
    amp = np.array([0.05, -0.03, 0.02, 0.02, -0.01, 0.015])
    motion = (1.0 - np.cos(np.pi * t / 3.0))[:, None] * amp  # from rest, within Table 4
    _, _, pose = run(layer, [cmd(m) for m in motion])
    np.testing.assert_allclose(pose[1:], motion, atol=1e-12)
    assert layer.steps_active.get("pose_acc_limit", 0) == 0


def test_profiles():
    assert engage_profile(-1.0, 2.0) == 0.0 and engage_profile(2.0, 2.0) == 1.0
    assert engage_profile(1.0, 2.0) == pytest.approx(0.5)
    assert park_profile(5.0, 10.0, 3.0) == 1.0 and park_profile(10.0, 10.0, 3.0) == 0.0
    assert park_profile(8.5, 10.0, 3.0) == pytest.approx(0.5)
    # the sub-threshold park ramp: peak rates/accelerations at `fraction` of Table 1
    pose = np.array([0.3, -0.2, 0.1, 0.2, -0.3, 0.4])
    t = park_ramp_s_for(pose, TABLE1, 0.5)
    rate = math.pi * np.abs(pose[3:]) / (2 * t)
    acc = math.pi**2 * np.abs(pose[:3]) / (2 * t * t)
    assert np.all(rate <= 0.5 * TABLE1.omega_rad_s + 1e-12)
    assert np.all(acc <= 0.5 * TABLE1.f_mps2 + 1e-12)
    assert np.any(np.isclose(rate, 0.5 * TABLE1.omega_rad_s)) or np.any(
        np.isclose(acc, 0.5 * TABLE1.f_mps2)
    )


# ------------------------------------------------------------------------------ walls


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_slam_into_wall_brakes_smoothly(axis, sign):
    """A step far beyond reach: the legs stop inside the stroke, with leg and pose
    accelerations bounded (no spike), and without the last-resort clip."""
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    target = np.zeros(6)
    target[axis] = sign * 5.0
    lengths, vel, pose = run(layer, [cmd(target)] * 400)
    assert_leg_invariants(layer, lengths, vel)
    assert layer.counters["rod_clip"] == 0 and layer.counters["leg_backstop"] == 0
    # came to rest at an end stop (within 1 mm of the braking limit) or the Table 4 box
    band = layer.planner.plan_margin_m
    at_rod = np.isclose(lengths[-1], layer.leg_max_m - band, atol=1e-3) | np.isclose(
        lengths[-1], layer.leg_min_m + band, atol=1e-3
    )
    at_box = np.isclose(pose[-1, axis], TABLE4.pos_max[axis] if sign > 0 else TABLE4.pos_min[axis])
    assert at_rod.any() or at_box
    assert layer.counters["rod_brake"] >= 1 or not at_rod.any()
    assert np.abs(vel[-50:]).max() < 1e-6
    v, a = pose_rates(pose)
    assert np.all(np.abs(v) <= TABLE4.vel_max * (1 + 1e-6))
    assert np.all(np.abs(a) <= TABLE4.acc_max * (1 + 1e-6))


def test_clipping_would_spike_but_braking_does_not():
    """The same slam with plain IK + position clipping shows the acceleration spike the layer
    avoids (so the previous test can fail)."""
    target = np.array([0, 0, -5.0, 0, 0, 0])  # heave up, legs extend
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    lengths, vel, _ = run(layer, [cmd(target * min(1.0, k * DT / 2.0)) for k in range(400)])
    clipped = np.clip(
        leg_lengths(np.array([target * min(1.0, k * DT / 2.0) for k in range(400)])),
        layer.leg_min_m,
        layer.leg_max_m,
    )
    acc_clip = np.abs(np.diff(clipped, 2, axis=0)).max() / DT**2
    acc_layer = np.abs(np.diff(lengths, 2, axis=0)).max() / DT**2
    assert acc_clip > 5 * layer.params.leg_acc_max_mps2
    assert acc_layer <= layer.params.leg_acc_max_mps2 * (1 + 1e-9)


# ------------------------------------------------------------------------------ faults


def test_nan_burst_holds_then_washes_back_to_park_below_threshold():
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    target = np.array([0.1, -0.05, 0.0, 0.15, -0.1, 0.2])
    cmds = [cmd(target)] * 300 + [cmd(np.full(6, np.nan))] * 6000
    lengths, vel, pose = run(layer, cmds)
    assert_leg_invariants(layer, lengths, vel)
    np.testing.assert_allclose(pose[300], target, atol=1e-12)
    assert layer.counters["nonfinite_cmd"] == 1
    assert layer.steps_active["nonfinite_cmd"] == 6000
    assert layer.counters["fault_hold"] == 1
    assert "nonfinite_cmd" in {k for _, k in layer.events}
    assert layer.is_parked
    np.testing.assert_allclose(pose[-1], Z6, atol=1e-12)
    v, a = pose_rates(pose[300:])
    assert np.all(np.abs(v[:, 3:]) <= layer.params.park_rate_fraction * TABLE1.omega_rad_s + 1e-9)
    assert np.all(np.abs(a[1:, :3]) <= layer.params.park_rate_fraction * TABLE1.f_mps2 + 1e-6)


def test_recovers_after_fault_with_engage_ramp():
    p = SafetyParams(engage_ramp_s=1.0)
    layer = SafetyLayer(p, dt_s=DT)
    target = np.array([0.05, 0, 0, 0, 0, 0])
    cmds = [cmd(target)] * 200 + [None] * 50 + [cmd(target)] * 300
    lengths, vel, pose = run(layer, cmds)
    assert_leg_invariants(layer, lengths, vel)
    assert layer.counters["none_cmd"] == 1 and layer.steps_active["none_cmd"] == 50
    np.testing.assert_allclose(pose[-1], target, rtol=0, atol=1e-12)
    assert pose[250, 0] < target[0]  # was washing back during the gap


@pytest.mark.parametrize(
    "bad",
    [
        None,
        "garbage",
        PoseCommand(np.ones(5), Z6, Z6),
        PoseCommand(Z6, np.full(6, np.inf), Z6),
        PoseCommand(Z6, Z6, np.array([0, 0, 0, 0, 0, np.nan])),
        PoseCommand(np.array([1e308, -1e308, 1e308, 0, 0, 0]), Z6, Z6),
    ],
)
def test_garbage_never_raises(bad):
    layer = SafetyLayer(dt_s=DT)
    for _ in range(20):
        out = layer.step(bad, authority=math.nan)
        assert np.all(np.isfinite(out.lengths_m)) and np.all(np.isfinite(out.pose))
    assert layer.counters["bad_authority"] == 1


def test_estop_stops_within_stroke_at_the_estop_deceleration():
    p = SafetyParams(engage_ramp_s=0.0)
    layer = SafetyLayer(p, dt_s=DT)
    layer.reset()
    # accelerate into a fast heave-up motion towards the upper end of the stroke
    outs = [layer.step(cmd([0, 0, -0.02 * k, 0, 0, 0])) for k in range(1, 25)]
    v0 = np.abs(outs[-1].vel_mps).max()
    assert v0 > 0.5
    layer.estop()
    lengths = [outs[-1].lengths_m]
    vel = [outs[-1].vel_mps]
    for _ in range(300):
        o = layer.step(cmd([0, 0, -5.0, 0, 0, 0]))  # ignored after the e-stop
        lengths.append(o.lengths_m)
        vel.append(o.vel_mps)
    lengths, vel = np.array(lengths), np.array(vel)
    assert lengths.max() <= layer.leg_max_m and lengths.min() >= layer.leg_min_m
    acc = np.abs(np.diff(vel, axis=0)).max() / DT
    assert acc <= p.estop_acc_mps2 * (1 + 1e-9)
    n_stop = int(np.argmax(np.abs(vel).max(axis=1) == 0.0))
    assert n_stop > 0 and n_stop * DT <= v0 / p.estop_acc_mps2 + 2 * DT
    assert np.all(vel[n_stop:] == 0.0)
    assert layer.is_parked and layer.counters["estop"] == 1


def test_begin_park_ramps_to_neutral():
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0, park_ramp_s=2.0), dt_s=DT)
    target = np.array([0.2, 0, 0, 0, 0.1, 0])
    layer.reset()
    for _ in range(200):
        layer.step(cmd(target))
    layer.begin_park()
    poses = []
    for _ in range(4000):
        poses.append(layer.step(cmd(target)).pose)
        if layer.is_parked:
            break
    assert layer.is_parked
    ramp = park_ramp_s_for(target, TABLE1, 0.5, 2.0)
    assert len(poses) * DT == pytest.approx(ramp, abs=0.05)
    v, _ = pose_rates(np.array(poses))
    assert np.abs(v[:, 4]).max() <= 0.5 * TABLE1.omega_rad_s[1] + 1e-9


def test_determinism():
    rng = np.random.default_rng(5)
    cmds = [cmd(p) for p in rng.normal(size=(800, 6)) * 0.4]
    a = run(SafetyLayer(dt_s=DT), cmds)
    b = run(SafetyLayer(dt_s=DT), cmds)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


# ------------------------------------------------------------------------------ cue screening


def _cues(n=50, **over):
    t = np.arange(n) * 0.01
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    w = np.zeros((n, 3))
    c = AircraftCues("unit", t, f, w)
    for k, v in over.items():
        object.__setattr__(c, k, v)
    return c


def test_validate_cues_accepts_good_and_names_first_bad_sample():
    validate_cues(_cues())
    f = _cues().f_mps2.copy()
    f[17, 1] = np.nan
    f[30, 0] = 200.0
    with pytest.raises(UserError, match=r"sample 17 at t = 0\.17 s: f_y_mps2 = nan"):
        validate_cues(_cues(f_mps2=f))
    f[17, 1] = 0.0
    with pytest.raises(UserError, match=r"sample 30 .*f_x_mps2 = 200\.0.*\|value\| <= 98\.0665"):
        validate_cues(_cues(f_mps2=f))
    w = np.zeros((50, 3))
    w[9, 2] = math.radians(800.0)
    with pytest.raises(UserError, match=r"sample 9 .*omega_r_rad_s"):
        validate_cues(_cues(omega_rad_s=w))
    t = np.arange(50) * 0.01
    t[20] = 0.1
    with pytest.raises(UserError, match=r"sample 20 at t = 0\.1 s: t_s .*previous 0\.19 s"):
        validate_cues(_cues(t_s=t))
    # 10 g and 400 deg/s spikes are plausible (the adversarial inputs must get through)
    f = _cues().f_mps2.copy()
    f[5, 2] = -10 * GRAVITY_MPS2
    w = np.zeros((50, 3))
    w[5] = math.radians(400.0)
    validate_cues(_cues(f_mps2=f, omega_rad_s=w))


def test_check_cue_counts_bad_samples():
    layer = SafetyLayer(dt_s=DT)
    g = np.array([0, 0, -GRAVITY_MPS2])
    assert layer.check_cue(CueSample(0.0, g, np.zeros(3)))
    assert layer.check_cue(CueSample(0.01, g, np.zeros(3)))
    assert not layer.check_cue(CueSample(0.005, g, np.zeros(3)))  # time going backwards
    assert not layer.check_cue(CueSample(0.02, g * 11, np.zeros(3)))  # beyond 10 g
    assert not layer.check_cue(CueSample(0.03, g, np.array([np.nan, 0, 0])))
    assert layer.check_cue(CueSample(0.04, g, np.zeros(3)))
    assert not layer.check_cue(CueSample(math.inf, g, np.zeros(3)))
    assert layer.counters["bad_cue"] == 2  # two episodes
    assert layer.steps_active["bad_cue"] == 4


# ------------------------------------------------------------------------------ property tests


def _segment():
    steps = st.tuples(
        st.just("step"), st.lists(st.floats(-3, 3), min_size=6, max_size=6), st.integers(1, 150)
    )
    spike = st.tuples(
        st.just("spike"),
        st.lists(st.sampled_from([-1e300, -50.0, 50.0, 1e12]), min_size=6, max_size=6),
        st.integers(1, 3),
    )
    sine = st.tuples(
        st.just("sine"),
        st.tuples(st.floats(0.01, 20.0), st.lists(st.floats(-2, 2), min_size=6, max_size=6)),
        st.integers(5, 200),
    )
    bad = st.tuples(
        st.just("bad"), st.sampled_from([math.nan, math.inf, -math.inf, None]), st.integers(1, 60)
    )
    return st.one_of(steps, spike, sine, bad)


def _expand(segments):
    out = []
    for kind, arg, n in segments:
        if kind in ("step", "spike"):
            out += [cmd(arg)] * n
        elif kind == "sine":
            f, amp = arg
            k0 = len(out)
            out += [cmd(np.sin(2 * np.pi * f * (k0 + k) * DT) * np.array(amp)) for k in range(n)]
        else:
            out += [None if arg is None else cmd(np.full(6, arg))] * n
    return out


def _check_property(segments, ramp, estop_frac):
    layer = SafetyLayer(SafetyParams(engage_ramp_s=ramp), dt_s=DT)
    cmds = _expand(segments)
    estop_at = None if estop_frac is None else int(estop_frac * len(cmds))
    lengths, vel, pose = run(layer, cmds, estop_at=estop_at)
    assert_leg_invariants(layer, lengths, vel)
    assert np.all(np.isfinite(pose))
    assert layer.counters["rod_clip"] == 0
    v, a = pose_rates(pose)
    if estop_at is not None:
        # at rest within v / a_estop (+ a step) of the e-stop, and still after that
        v0 = np.abs(vel[estop_at - 1]).max() if estop_at > 0 else 0.0
        k_rest = estop_at + int(math.ceil(v0 / layer.params.estop_acc_mps2 / DT)) + 1
        if k_rest < len(vel):
            assert np.all(vel[k_rest:] == 0.0)
        v, a = v[:estop_at], a[:estop_at]  # e-stop brakes in leg space: pose not checked
    if layer.counters["leg_backstop"] == 0:
        # all limiting happened in pose space on Table-4-feasible velocities
        assert np.all(np.abs(v) <= TABLE4.vel_max * (1 + 1e-9))
        assert np.all(np.abs(a) <= TABLE4.acc_max * (1 + 1e-6))
    else:  # the leg-space backstop (rare) may bend the pose; it stays bounded
        assert np.all(np.abs(v) <= TABLE4.vel_max * 1.5)
        assert np.all(np.abs(a) <= TABLE4.acc_max * 5.0)


_ESTOP = st.one_of(st.none(), st.floats(0.0, 0.95))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_segment(), min_size=1, max_size=8), st.sampled_from([0.0, 0.5]), _ESTOP)
def test_property_leg_invariants_under_adversarial_commands(segments, ramp, estop_frac):
    _check_property(segments, ramp, estop_frac)


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_segment(), min_size=1, max_size=25), st.sampled_from([0.0, 0.5, 3.0]), _ESTOP)
def test_property_leg_invariants_under_adversarial_commands_long(segments, ramp, estop_frac):
    _check_property(segments, ramp, estop_frac)


def test_leg_acc_output_is_the_velocity_change():
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    layer.reset()
    prev = np.zeros(6)
    for k in range(300):
        out = layer.step(cmd([0, 0, -3.0 if k < 150 else 3.0, 0.2, 0, 0]))
        np.testing.assert_allclose(out.acc_mps2, (out.vel_mps - prev) / DT, rtol=0, atol=1e-9)
        assert np.abs(out.acc_mps2).max() <= layer.params.leg_acc_max_mps2 * (1 + 1e-9)
        prev = out.vel_mps


@pytest.mark.parametrize("axis", range(6))
@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_parks_from_rest_against_a_wall(axis, sign):
    """Regression: a platform resting against an end stop (legs in the planning band) used to
    find no admissible step back and never parked. Parking ramps out from the actual pose."""
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    target = np.zeros(6)
    target[axis] = sign * 5.0
    run(layer, [cmd(target)] * 400)
    pose0 = layer._pose.copy()
    layer.begin_park()
    ramp_s = park_ramp_s_for(pose0, minimum_s=layer.params.park_ramp_s)
    n = int((ramp_s + 5.0) / DT)
    legs0 = layer._legs.copy()
    outs = [layer.step(None) for _ in range(n)]
    lengths = np.array([legs0] + [o.lengths_m for o in outs])
    vel = np.array([o.vel_mps for o in outs])
    pose = np.array([o.pose for o in outs])
    assert layer.is_parked
    assert lengths.min() >= layer.leg_min_m - 1e-12 and lengths.max() <= layer.leg_max_m + 1e-12
    assert np.abs(vel).max() <= layer.params.leg_vel_max_mps
    v, _ = pose_rates(np.vstack([pose0, pose]))
    # the ramp is sub-threshold from where the platform was (rotations: rate thresholds)
    assert np.all(np.abs(v[:, 3:]) <= 0.5 * TABLE1.omega_rad_s * 1.05 + 1e-9)
    assert layer.counters["none_cmd"] == 0  # commands are not expected while parking


def test_intervention_flags_in_one_call_equal_flag_by_flag() -> None:
    """InterventionLog.flags (with its quiet shortcut) keeps the counts, steps and onset events
    that flag() one kind at a time gives."""
    from stewart_twin.platform.safety.monitor import InterventionLog

    rng = np.random.default_rng(3)
    kinds = COUNTER_KINDS[:7]
    one, many = InterventionLog(), InterventionLog()
    for k in range(400):
        on = tuple(bool(v) for v in rng.random(len(kinds)) < (0.3 if k % 50 < 10 else 0.0))
        for kind, v in zip(kinds, on, strict=True):
            one.flag(kind, v, k * 0.01)
        many.flags(kinds, on, k * 0.01)
    assert one.events and one.events == many.events
    assert one.counters == many.counters and one.steps_active == many.steps_active
    assert one.steps_any == many.steps_any


def test_clip_to_box_reports_a_change() -> None:
    from stewart_twin.platform.safety.braking import clip_to_box

    lo, hi = -np.ones(6), np.ones(6)
    x = np.array([0.5, -2.0, 1.0, 3.0, -1.0, 0.0])
    out, changed = clip_to_box(x, lo, hi)
    assert changed and np.array_equal(out, np.clip(x, lo, hi))
    out, changed = clip_to_box(np.clip(x, lo, hi), lo, hi)
    assert not changed


def _limit_step_calls(monkeypatch, layer: SafetyLayer, commands) -> list:
    """Run ``commands`` (PoseCommand or None; "park" begins the park) through ``layer`` and
    return every call of its compiled step: (arguments, results)."""
    import stewart_twin.platform.safety.layer as layer_mod

    calls = []
    kernel = layer_mod.limit_step

    def recording(*args):
        out = kernel(*args)
        calls.append((args, out))
        return out

    monkeypatch.setattr(layer_mod, "limit_step", recording)
    for c in commands:
        if isinstance(c, str):
            layer.begin_park()
        else:
            layer.step(c)
    return calls


def _limiting_then_stuck_commands() -> list:
    """A 0.5 Hz sine beyond the workspace with random jumps (every limit acts, and on some
    steps no admissible motion along the request is left), then a push towards the heave
    limit and a park from there to rest."""
    rng = np.random.default_rng(11)
    z = np.zeros(6)
    out: list = []
    for k in range(1500):
        pose = np.sin(2 * np.pi * 0.5 * k * DT) * np.array([1.5, 1.5, 1.0, 0.8, 0.8, 1.2])
        out.append(PoseCommand(rng.normal(size=6) if k % 150 == 0 else pose, z, z))
    return (
        out
        + [PoseCommand(np.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0]), z, z)] * 400
        + ["park"]
        + [None] * 1100
    )


def _same_bits(a, b) -> bool:
    return np.asarray(a).tobytes() == np.asarray(b).tobytes()


def test_compiled_step_equals_the_stages_one_by_one(monkeypatch) -> None:
    """``limit_step`` (the step's one compiled call) gives the bits and flags of the pose stage,
    the leg planner and the backstop called one after the other, on every step of a stream
    that drives the Table 4 speed and acceleration limits and every planner limit."""
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    seen = np.zeros(8, dtype=bool)
    for args, out in _limit_step_calls(monkeypatch, layer, _limiting_then_stuck_commands()):
        x, v, target_prev, target, legs, lv = args[:6]
        pose_new, legs_new, v_new, flags, _ = out
        v_pose, pose_flags, lo_b, hi_b = layer.pose_stage.velocity(x, v, target_prev, target)
        legs_a = leg_lengths(x + v_pose * DT)
        plan = layer.planner.limit(x, v, legs, lv, v_pose, legs_a, lo_b, hi_b, False)
        ref = layer.backstop.step(legs, lv, (plan.legs - legs) / DT)
        assert _same_bits(pose_new, x + plan.pose_vel * DT)
        assert _same_bits(legs_new, ref[0]) and _same_bits(v_new, ref[1])
        assert flags == (*pose_flags, *plan.flags, ref[2], ref[3])
        seen |= flags
    assert seen[1:6].all()


def _numpy_plan(planner, x, v, legs, lv_prev, v_a, legs_a, lo_b, hi_b):
    """The leg planner's candidate path in numpy array expressions (the reference for the
    compiled ``plan_velocity``): pose velocity, legs, flags and whether it is stuck."""
    from stewart_twin.platform.safety.leg_stage import _leg_conditions

    s_grid, inv_a4, a_rod, dt, inv_dt, lo, hi, vmax, dvmax = planner.kernel_args
    cond = (inv_a4, a_rod, dt, lo, hi, vmax, dvmax)
    lv_a = (legs_a - legs) * inv_dt
    ok_rod, ok_vel, ok_acc = _leg_conditions(legs, lv_a[None], v_a[None], lv_prev, *cond)[:, 0]
    flags = (not ok_rod, not ok_vel, not ok_acc)
    if not any(flags):
        return v_a, legs_a, flags, False
    t4 = float((np.abs(v) * inv_a4).max())
    t0 = max(t4, float(np.abs(lv_prev).max()) / a_rod)
    v_b = v * max(0.0, 1.0 - dt / t0) if t0 > 0.0 else np.zeros(6)
    v_c = v * max(0.0, 1.0 - dt / t4) if t4 > 0.0 else np.zeros(6)
    v_b = np.minimum(np.maximum(v_b, lo_b), hi_b)
    v_c = np.minimum(np.maximum(v_c, lo_b), hi_b)
    lv_b = (leg_lengths(x + v_b * dt) - legs) * inv_dt
    lv_c = (leg_lengths(x + v_c * dt) - legs) * inv_dt
    s = s_grid[:, None]
    vv = np.where(s >= 0.0, v_b + s * (v_a - v_b), v_b - s * (v_c - v_b))
    lv = np.where(s >= 0.0, lv_b + s * (lv_a - lv_b), lv_b - s * (lv_c - lv_b))
    ok_rod, ok_vel, ok_acc = _leg_conditions(legs, lv, vv, lv_prev, *cond)
    ok = ok_rod & ok_vel & ok_acc
    k = np.flatnonzero(ok)[-1] if ok.any() else (np.flatnonzero(ok_rod)[-1] if ok_rod.any() else 0)
    v_new = vv[k].copy()
    stuck = float(np.abs(v_new).max()) <= 1e-12 and float(np.abs(v_a).max()) > 1e-12
    return v_new, leg_lengths(x + v_new * dt), flags, stuck


def test_compiled_planner_equals_its_numpy_form(monkeypatch) -> None:
    """``plan_velocity`` gives the bits of the planner's numpy form (pose velocity, legs,
    flags, stuck) on every step of a stream that limits, and that sticks while parking."""
    from stewart_twin.platform.safety.leg_stage import plan_velocity

    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    plan_args = (GEOMETRY.ik_args, *layer.planner.kernel_args)
    n_stuck = n_planned = 0
    for args, out in _limit_step_calls(monkeypatch, layer, _limiting_then_stuck_commands()):
        x, v, target_prev, target, legs, lv = args[:6]
        v_pose, _flags, lo_b, hi_b = layer.pose_stage.velocity(x, v, target_prev, target)
        legs_a = leg_lengths(x + v_pose * DT)
        got = plan_velocity(x, v, legs, lv, v_pose, legs_a, lo_b, hi_b, *plan_args)
        ref = _numpy_plan(layer.planner, x, v, legs, lv, v_pose, legs_a, lo_b, hi_b)
        assert _same_bits(got[0], ref[0]) and _same_bits(got[1], ref[1])
        assert got[2:5] == ref[2] and got[5] == ref[3] == out[4]
        n_stuck += ref[3]
        n_planned += any(ref[2])
    assert n_stuck > 0 and n_planned > 100
    assert layer.is_parked
    # random states whose bounds cut the braked velocities (rare on a stream)
    rng = np.random.default_rng(5)
    scale = np.array([0.3, 0.3, 0.2, 0.3, 0.3, 0.4])
    n_cut = 0
    for _ in range(2000):
        x = rng.uniform(-1, 1, 6) * scale
        v, v_a = rng.normal(size=(2, 6)) * scale
        lo_b, hi_b = np.sort(v + rng.normal(size=(2, 6)) * 0.3 * scale, axis=0)
        legs = leg_lengths(x)
        lv = rng.normal(size=6) * 0.3
        legs_a = leg_lengths(x + v_a * DT)
        got = plan_velocity(x, v, legs, lv, v_a, legs_a, lo_b, hi_b, *plan_args)
        ref = _numpy_plan(layer.planner, x, v, legs, lv, v_a, legs_a, lo_b, hi_b)
        assert _same_bits(got[0], ref[0]) and _same_bits(got[1], ref[1])
        assert got[2:5] == ref[2] and got[5] == ref[3]
        n_cut += any(ref[2]) and bool(np.any(v < lo_b) or np.any(v > hi_b))
    assert n_cut > 100
