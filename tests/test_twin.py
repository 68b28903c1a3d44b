"""The MuJoCo twin (stewart_twin.platform.twin) against kinematics, analytic motion and statics."""

import numpy as np
import pytest

from stewart_twin.core import frames
from stewart_twin.core.errors import SimulationError
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    inverse_jacobian,
    leg_lengths,
    pose_rate_jacobian,
    pose_to_world,
)
from stewart_twin.platform.twin import HEAD_OFFSET_AIRCRAFT_M, HEAD_OFFSET_M, StewartTwin

G = frames.GRAVITY_MPS2
W = 2 * np.pi * 0.5  # 0.5 Hz


def sine(amp):
    """Pose trajectory amp * sin(W t): (pose, pose rate, pose acceleration) at t."""
    amp = np.asarray(amp, dtype=float)

    def f(t):
        return amp * np.sin(W * t), amp * W * np.cos(W * t), -amp * W * W * np.sin(W * t)

    return f


def run(tw, traj, seconds, rate_hz=100):
    """Drive the twin with IK of ``traj`` at ``rate_hz`` (velocity setpoints too); read at 1 kHz."""
    tw.reset()
    n_sub = int(round(1.0 / rate_hz / tw.dt_s))
    out = []
    for _ in range(int(round(seconds * rate_hz))):
        t = tw.read().t_s
        pose, vel, _ = traj(t)
        tw.set_leg_commands(leg_lengths(pose), pose_rate_jacobian(pose) @ vel)
        for _ in range(n_sub):
            out.append(tw.step(1))
    return out


def arrays(readings, field):
    return np.array([getattr(r, field) for r in readings])


def head_specific_force(traj, t, offset_m, h=1e-4):
    """Analytic specific force at the head, head frame, aircraft axes, for the pose trajectory."""

    def head_world(tt):
        tw_, rw = pose_to_world(traj(tt)[0])
        return tw_ + rw @ offset_m

    acc = (head_world(t + h) - 2 * head_world(t) + head_world(t - h)) / h**2
    _, rw = pose_to_world(traj(t)[0])
    return frames.FLIP @ (rw.T @ (acc - np.array([0.0, 0.0, -G])))


@pytest.fixture(scope="module")
def twin():
    return StewartTwin()


# Sizable fractions of the single-axis reach (surge 0.545 m, roll 21 deg, heave +0.34/-0.33 m).
CASES = {
    "surge": (0, sine([0.3, 0, 0, 0, 0, 0])),
    "roll": (3, sine([0, 0, 0, np.radians(10.0), 0, 0])),
    "heave": (2, sine([0, 0, 0.2, 0, 0, 0])),
}


@pytest.fixture(scope="module")
def runs(twin):
    return {name: run(twin, traj, 4.0) for name, (_, traj) in CASES.items()}


# --- rest ---------------------------------------------------------------------------------


def test_reset_is_neutral_at_rest_and_accelerometer_reads_minus_g(twin):
    r = twin.reset()
    assert r.t_s == 0.0
    np.testing.assert_allclose(r.pose, 0.0, atol=5e-5)
    np.testing.assert_allclose(r.leg_lengths_m, GEOMETRY.neutral_leg_lengths_m, atol=1e-9)
    np.testing.assert_allclose(r.head_f_mps2, [0.0, 0.0, -G], atol=1e-5)
    np.testing.assert_allclose(r.head_omega_rad_s, 0.0, atol=1e-6)
    np.testing.assert_allclose(r.actuator_force_n, twin.static_force_n, rtol=1e-6)
    r = twin.step(500)
    assert r.t_s == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(r.head_f_mps2, [0.0, 0.0, -G], atol=1e-5)
    np.testing.assert_allclose(r.leg_vel_mps, 0.0, atol=1e-6)
    assert r.constraint_violation_m < 1e-4


def test_constants_are_exposed(twin):
    np.testing.assert_allclose(twin.head_offset_m, HEAD_OFFSET_M)
    np.testing.assert_allclose(HEAD_OFFSET_AIRCRAFT_M, [0.0, 0.0, -1.0])
    assert twin.dt_s == pytest.approx(1e-3)
    np.testing.assert_allclose(twin.leg_range_m, [[1.3, 1.9]] * 6)
    assert np.all(twin.slew_limit_mps == pytest.approx(1.0))
    assert np.all(twin.force_range_n[:, 1] > 3 * twin.static_force_n)


# --- statics --------------------------------------------------------------------------------


def _exact_static_leg_forces(tw):
    """Exact statics at neutral: platform, cylinder and rod weights; U joints carry no moment
    about their hinge axes (both perpendicular to the leg). Masses and CoMs from the model."""
    m = tw.model
    pf = m.body("platform")
    t0, r0 = pose_to_world(np.zeros(6))
    g = np.array([0.0, 0.0, -G])
    c = t0 + r0 @ m.body_ipos[pf.id]
    wp = pf.mass[0] * g
    n_all = []
    # Unknowns: F_i (force of the platform on leg i's tip), 18.
    a = np.zeros((18, 18))
    b = np.zeros(18)
    q_w = t0 + GEOMETRY.platform_joints_m @ r0.T
    for i in range(6):
        leg = q_w[i] - GEOMETRY.base_joints_m[i]
        length = np.linalg.norm(leg)
        n = leg / length
        n_all.append(n)
        # Platform equilibrium: sum(-F_i) + W = 0 ; sum (q_i - c) x (-F_i) = 0 about the CoG.
        a[0:3, 3 * i : 3 * i + 3] = -np.eye(3)
        rx = q_w[i] - c
        a[3:6, 3 * i : 3 * i + 3] = -np.array(
            [[0, -rx[2], rx[1]], [rx[2], 0, -rx[0]], [-rx[1], rx[0], 0]]
        )
        # Leg moments about b_i, perpendicular to n: L n x F + sum_k m_k (s_k n) x g = 0.
        cyl, rod = m.body(f"leg_{i + 1}_cylinder"), m.body(f"leg_{i + 1}_rod")
        s_cyl = m.body_ipos[cyl.id][2]
        s_rod = length + m.body_ipos[rod.id][2]
        grav_moment = np.cross((cyl.mass[0] * s_cyl + rod.mass[0] * s_rod) * n, g)
        e1 = np.cross(n, [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        nx = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
        for j, e in enumerate((e1, e2)):
            a[6 + 2 * i + j, 3 * i : 3 * i + 3] = e @ (length * nx)
            b[6 + 2 * i + j] = -e @ grav_moment
    b[0:3] = -wp
    f = np.linalg.solve(a, b).reshape(6, 3)
    # Rod axial balance: actuator force + F_i . n + m_rod g . n = 0 (F on the tip, g weight).
    rods = [m.body(f"leg_{i + 1}_rod").mass[0] for i in range(6)]
    return np.array([-(f[i] @ n_all[i]) - rods[i] * (g @ n_all[i]) for i in range(6)])


def test_statics_match_exact_analysis_and_the_jacobian_transpose(twin):
    twin.reset()
    twin.set_leg_commands(GEOMETRY.neutral_leg_lengths_m, force_ff_n=np.zeros(6))
    r = twin.step(2000)  # settle on the servo alone (no feed-forward)
    assert np.max(np.abs(r.leg_vel_mps)) < 1e-6
    exact = _exact_static_leg_forces(twin)
    np.testing.assert_allclose(r.actuator_force_n, exact, rtol=2e-3)
    # Eq 14 transposed with only the payload weight: J^-T f = wrench (world, about the origin).
    m = twin.model
    pf = m.body("platform")
    c = m.body_ipos[pf.id]
    w = pf.mass[0] * np.array([0.0, 0.0, G])
    f_payload = np.linalg.solve(inverse_jacobian(np.zeros(6)).T, np.r_[w, np.cross(c, w)])
    # The legs weigh 330 kg: payload alone comes out 4.7 % low; adding each rod's weight along
    # its leg (carried axially by the actuator) brings J^-T within 1.5 %.
    n_z = (GEOMETRY.neutral_height_m) / GEOMETRY.neutral_leg_lengths_m
    rod = np.array([m.body(f"leg_{i}_rod").mass[0] for i in range(1, 7)])
    assert np.all(np.abs(r.actuator_force_n / f_payload - 1.0) < 0.06)
    np.testing.assert_allclose(r.actuator_force_n, f_payload + rod * G * n_z, rtol=0.015)
    # And the home keyframe feeds forward exactly the static forces.
    np.testing.assert_allclose(twin.static_force_n, exact, rtol=2e-3)


# --- kinematic consistency, constraint, tracking --------------------------------------------


@pytest.mark.parametrize("name", list(CASES))
def test_mujoco_legs_equal_ik_of_measured_pose(runs, name):
    rs = runs[name]
    ik = leg_lengths(arrays(rs, "pose"))
    assert np.max(np.abs(ik - arrays(rs, "leg_lengths_m"))) < 5e-4
    assert max(r.constraint_violation_m for r in rs) < 1e-3


# Bounds measured with kp 4e6 N/m, kv 2e5 N s/m, 2000 kg cab, commands at 100 Hz (README):
# RMS error surge 3.3 mm, roll 0.59 mrad, heave 0.16 mm; fitted lag < 1 ms on all three.
TRACK = {"surge": (5e-3, 0.03), "roll": (1.5e-3, 0.02), "heave": (5e-4, 0.01)}


@pytest.mark.parametrize("name", list(CASES))
def test_tracking_error_and_lag_are_bounded(runs, name):
    axis, traj = CASES[name]
    rs = runs[name]
    t = arrays(rs, "t_s")
    y = arrays(rs, "pose")
    keep = t > 1.0
    ref = np.array([traj(tt)[0] for tt in t[keep]])
    err = y[keep] - ref
    rms_bound, gain_tol = TRACK[name]
    assert np.sqrt(np.mean(err[:, axis] ** 2)) < rms_bound
    # Fit amplitude and phase of the response on the commanded axis.
    basis = np.stack([np.sin(W * t[keep]), np.cos(W * t[keep])], axis=1)
    coef = np.linalg.lstsq(basis, y[keep, axis], rcond=None)[0]
    amp = np.max(np.abs(ref[:, axis]))
    assert abs(np.hypot(*coef) / amp - 1.0) < gain_tol
    lag_s = -np.arctan2(coef[1], coef[0]) / W
    assert -1e-3 < lag_s < 2e-3
    # Cross-axis motion stays small (surge excites pitch through the coupled mode).
    others = [k for k in range(6) if k != axis]
    assert np.max(np.abs(err[:, others])) < 0.01 * max(amp, 0.1) + 2e-3


def test_accelerometer_matches_second_difference_of_head_position(runs, twin):
    rs = runs["surge"]
    heads = []
    for r in rs:
        t_w, r_w = pose_to_world(r.pose)
        heads.append(t_w + r_w @ twin.head_offset_m)
    heads = np.array(heads)
    acc = (heads[2:] - 2 * heads[1:-1] + heads[:-2]) / twin.dt_s**2
    fd = []
    for k, r in enumerate(rs[1:-1]):
        _, r_w = pose_to_world(r.pose)
        fd.append(frames.FLIP @ (r_w.T @ (acc[k] - np.array([0.0, 0.0, -G]))))
    meas = arrays(rs, "head_f_mps2")[1:-1]
    assert np.max(np.abs(meas[100:] - np.array(fd)[100:])) < 2e-3


@pytest.mark.parametrize("name", list(CASES))
def test_accelerometer_matches_analytic_specific_force(runs, twin, name):
    """Measured head specific force vs the commanded trajectory's, after the 1 s transient.

    Tolerance: 0.1 m/s^2 max (RMS 0.05): the servo's gain error (surge +1.6 %, i.e. about
    0.05 m/s^2 of the 3 m/s^2 surge acceleration) and the lightly damped surge-pitch mode."""
    _, traj = CASES[name]
    rs = [r for r in runs[name] if r.t_s > 1.0]
    meas = arrays(rs, "head_f_mps2")
    ana = np.array([head_specific_force(traj, r.t_s, twin.head_offset_m) for r in rs])
    err = meas - ana
    assert np.max(np.abs(err)) < 0.1
    assert np.sqrt(np.mean(err**2)) < 0.05
    # The test is not vacuous: the motion's own specific-force swing is large.
    assert np.ptp(ana, axis=0).max() > 1.0


@pytest.mark.parametrize("name", ["roll", "surge"])
def test_gyro_matches_analytic_body_rate(runs, name):
    _, traj = CASES[name]
    rs = [r for r in runs[name] if r.t_s > 1.0]
    meas = arrays(rs, "head_omega_rad_s")
    ana = []
    for r in rs:
        pose, vel, _ = traj(r.t_s)
        ana.append(frames.body_rate_matrix(pose[3:]) @ vel[3:])
    err = meas - np.array(ana)
    assert np.max(np.abs(err)) < 5e-3
    if name == "roll":
        assert np.ptp(meas[:, 0]) > 0.5  # 10 deg at 0.5 Hz: +-0.55 rad/s roll rate
        # The servo's +0.5 % roll gain error on a 0.55 rad/s rate: RMS about 2e-3 on p.
        assert np.sqrt(np.mean(err[:, 0] ** 2)) < 3e-3
        assert np.max(np.abs(err[:, 1:])) < 1e-3


def _full_stroke(t):
    # Heave near both rod limits (legs 1.32-1.89 m over 10 s) plus a surge/sway/roll/pitch/yaw
    # mix, 0.3-0.4 Hz.
    w1, w2 = 2 * np.pi * 0.4, 2 * np.pi * 0.3
    amp = np.array([0.04, 0.04, 0.26, 0.03, 0.03, 0.04])
    ph = np.array([0.0, 1.0, 0.0, 2.0, 0.5, 1.5])
    wv = np.array([w2, w2, w1, w2, w2, w2])
    return (
        amp * np.sin(wv * t + ph),
        amp * wv * np.cos(wv * t + ph),
        None,
    )


def _check_full_stroke(twin, seconds):
    rs = run(twin, _full_stroke, seconds)
    legs = arrays(rs, "leg_lengths_m")
    assert legs.min() < 1.36 and legs.max() > 1.84  # close to the full 1.3-1.9 m stroke
    assert max(r.constraint_violation_m for r in rs) < 1e-3
    ik = leg_lengths(arrays(rs, "pose"))
    assert np.max(np.abs(ik - legs)) < 5e-4


def test_constraint_holds_at_full_stroke_short(twin):
    _check_full_stroke(twin, 3.0)


def test_constraint_holds_at_full_stroke_10s(twin):
    _check_full_stroke(twin, 10.0)


# --- servo limits, determinism, errors ------------------------------------------------------


def test_slew_limit_bounds_leg_rate_on_a_step_command(twin):
    twin.reset()
    twin.set_leg_commands(GEOMETRY.neutral_leg_lengths_m + 0.2)
    vmax = 0.0
    for _ in range(400):
        vmax = max(vmax, float(np.max(np.abs(twin.step(1).leg_vel_mps))))
    r = twin.read()
    assert vmax <= 1.05 * twin.slew_limit_mps[0]
    assert vmax > 0.9 * twin.slew_limit_mps[0]  # the limit, not the servo, set the rate
    np.testing.assert_allclose(r.leg_lengths_m, GEOMETRY.neutral_leg_lengths_m + 0.2, atol=2e-3)


def test_same_commands_give_bit_identical_trajectories():
    a, b = StewartTwin(), StewartTwin()
    traj = sine([0.1, 0.05, 0.05, 0.05, 0.05, 0.05])
    ra, rb = run(a, traj, 0.5), run(b, traj, 0.5)
    for field in ("pose", "leg_lengths_m", "head_f_mps2", "head_omega_rad_s", "actuator_force_n"):
        assert np.array_equal(arrays(ra, field), arrays(rb, field))
    rc = run(a, traj, 0.5)  # after reset, again identical
    assert np.array_equal(arrays(ra, "pose"), arrays(rc, "pose"))


def test_bad_commands_raise_value_error(twin):
    twin.reset()
    good = GEOMETRY.neutral_leg_lengths_m
    with pytest.raises(ValueError, match="finite"):
        twin.set_leg_commands(np.r_[good[:5], np.nan])
    with pytest.raises(ValueError, match="stroke"):
        twin.set_leg_commands(np.r_[good[:5], 2.0])
    with pytest.raises(ValueError, match="slew"):
        twin.set_leg_commands(good, np.full(6, 1.5))
    with pytest.raises(ValueError, match="finite"):
        twin.set_leg_commands(good, np.r_[np.zeros(5), np.inf])
    with pytest.raises(ValueError, match="n_steps"):
        twin.step(0)


def test_divergence_raises_simulation_error(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    tw = StewartTwin()
    tw.data.qvel[:] = 1e12
    with pytest.raises(SimulationError):
        tw.step(5)


def test_head_offset_is_configurable():
    off = np.array([-0.3, 0.0, 1.2])
    tw = StewartTwin(head_offset_m=off)
    np.testing.assert_allclose(tw.head_offset_m, off)
    np.testing.assert_allclose(tw.head_offset_aircraft_m, [-0.3, 0.0, -1.2])
    traj = sine([0, 0, 0, np.radians(8.0), 0, 0])
    rs = [r for r in run(tw, traj, 2.5) if r.t_s > 1.0]
    ana = np.array([head_specific_force(traj, r.t_s, off) for r in rs])
    assert np.max(np.abs(arrays(rs, "head_f_mps2") - ana)) < 0.1
    with pytest.raises(ValueError, match="head_offset_m"):
        StewartTwin(head_offset_m=[0.0, np.nan, 1.0])


def test_reading_matches_mujocos_fields() -> None:
    """The compiled reading against MuJoCo's arrays converted in numpy: pose from the platform
    frame (frames' batch Euler formula), legs, IMU in aircraft axes, forces, chain gap."""
    from stewart_twin.core.frames import FLIP, matrix_to_euler

    tw = StewartTwin()
    rng = np.random.default_rng(2)
    pose = np.array([0.1, -0.05, 0.04, 0.05, -0.03, 0.08])
    tw.set_leg_commands(leg_lengths(pose), rng.normal(size=6) * 0.05)
    r = tw.step(30)
    m, d = tw.model, tw.data
    plat = m.body("platform").id
    r_air = FLIP @ d.xmat[plat].reshape(3, 3) @ FLIP
    euler = matrix_to_euler(r_air[None])[0]
    x = d.xpos[plat]
    np.testing.assert_allclose(r.pose[:3], [x[0], -x[1], tw._neutral_z - x[2]], atol=1e-15)
    np.testing.assert_allclose(r.pose[3:], euler, atol=1e-14)
    acc = d.sensordata[m.sensor("head_accel").adr[0] :][:3]
    gyro = d.sensordata[m.sensor("head_gyro").adr[0] :][:3]
    np.testing.assert_array_equal(r.head_f_mps2, FLIP @ acc)
    np.testing.assert_array_equal(r.head_omega_rad_s, FLIP @ gyro)
    slide = [m.joint(f"leg_{i}_slide") for i in range(1, 7)]
    np.testing.assert_array_equal(r.leg_lengths_m, [d.qpos[j.qposadr[0]] for j in slide])
    np.testing.assert_array_equal(r.leg_vel_mps, [d.qvel[j.dofadr[0]] for j in slide])
    ids = [m.actuator(f"leg_{i}").id for i in range(1, 7)]
    np.testing.assert_array_equal(r.actuator_force_n, d.actuator_force[ids])
    tips = [d.site_xpos[m.site(f"leg_{i}_tip").id] for i in range(1, 7)]
    joints = [d.site_xpos[m.site(f"platform_joint_{i}").id] for i in range(1, 7)]
    gap = max(np.linalg.norm(a - b) for a, b in zip(tips, joints, strict=True))
    assert r.constraint_violation_m == pytest.approx(gap, rel=1e-12, abs=1e-18)
