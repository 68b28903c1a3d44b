"""Classical washout (stewart_twin.washout.classical) against eqs 5-9 and its invariants."""

import dataclasses

import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_twin.core.frames import GRAVITY_MPS2, gravity_specific_force_body
from stewart_twin.core.limits import TABLE4
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import TABLE1
from stewart_twin.washout.base import Washout
from stewart_twin.washout.classical import (
    ClassicalParams,
    ClassicalWashout,
    rotational_filter,
    soft_limit,
    tilt_filter,
    translational_filter,
)

G = GRAVITY_MPS2
F1G = np.array([0.0, 0.0, -G])
ICAO_RAD_S = np.array(
    [0.100, 0.158, 0.251, 0.398, 0.631, 1.000, 1.585, 2.512, 3.981, 6.310, 10.0, 15.85]
)
# Rod envelope of this geometry (tighter than Table 4), which default cues must respect.
ROD_LO = np.array([-0.55, -np.inf, -0.34, *np.radians([-21.0, -21.0]), -np.inf])
ROD_HI = np.array([0.55, np.inf, 0.33, *np.radians([21.0, 21.0]), np.inf])


def eq5(w, k, zeta, wn, wm):
    s = 1j * w
    return k * s**3 / ((s + wm) * (s**2 + 2 * zeta * wn * s + wn**2))


def eq6(w, k, zeta, wn):
    s = 1j * w
    return k * s**2 / (s**2 + 2 * zeta * wn * s + wn**2)


def eq7(w, zeta, wn):
    s = 1j * w
    return wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)


FILTER_CASES = [(1.0, 2.5, 0.5), (0.7, 4.0, 1.0), (1.3, 1.2, 0.3)]


@pytest.mark.parametrize(("zeta", "wn", "wm"), FILTER_CASES)
def test_translational_filter_matches_eq5(zeta, wn, wm):
    k = 0.6
    h = translational_filter(k, zeta, wn, wm).freqresp(ICAO_RAD_S)[:, :, 0]
    ref = eq5(ICAO_RAD_S, k, zeta, wn, wm)
    s = 1j * ICAO_RAD_S
    np.testing.assert_allclose(h[:, 2], ref, rtol=1e-9, atol=0)  # acceleration = eq 5
    np.testing.assert_allclose(h[:, 1], ref / s, rtol=1e-9, atol=0)  # one integration
    np.testing.assert_allclose(h[:, 0], ref / s**2, rtol=1e-9, atol=0)  # two integrations


@pytest.mark.parametrize(("zeta", "wn", "wm"), FILTER_CASES)
def test_rotational_and_tilt_filters_match_eq6_eq7(zeta, wn, wm):
    k = 0.5
    s = 1j * ICAO_RAD_S
    h = rotational_filter(k, zeta, wn).freqresp(ICAO_RAD_S)[:, :, 0]
    np.testing.assert_allclose(h[:, 1], eq6(ICAO_RAD_S, k, zeta, wn), rtol=1e-9, atol=0)
    np.testing.assert_allclose(h[:, 0], eq6(ICAO_RAD_S, k, zeta, wn) / s, rtol=1e-9, atol=0)
    h = tilt_filter(zeta, wn).freqresp(ICAO_RAD_S)[:, :, 0]
    np.testing.assert_allclose(h[:, 0], eq7(ICAO_RAD_S, zeta, wn), rtol=1e-9, atol=0)
    np.testing.assert_allclose(h[:, 1], eq7(ICAO_RAD_S, zeta, wn) * s, rtol=1e-9, atol=0)


def test_washout_filters_built_from_params():
    p = dataclasses.replace(ClassicalParams(), hp_trans_omega_y_rad_s=3.3, hp_rot_zeta_yaw=0.8)
    wo = ClassicalWashout(p)
    h = wo.filters.trans[1].freqresp(ICAO_RAD_S)[:, 2, 0]
    ref = eq5(ICAO_RAD_S, p.hp_trans_gain_y, p.hp_trans_zeta_y, 3.3, p.hp_trans_omega_m_y_rad_s)
    np.testing.assert_allclose(h, ref, rtol=1e-9)
    h = wo.filters.rot[2].freqresp(ICAO_RAD_S)[:, 1, 0]
    ref = eq6(ICAO_RAD_S, p.hp_rot_gain_yaw, 0.8, p.hp_rot_omega_yaw_rad_s)
    np.testing.assert_allclose(h, ref, rtol=1e-9)
    h = wo.filters.tilt[0].freqresp(ICAO_RAD_S)[:, 0, 0]
    np.testing.assert_allclose(
        h, eq7(ICAO_RAD_S, p.lp_tilt_zeta_x, p.lp_tilt_omega_x_rad_s), rtol=1e-9
    )


def _reference_step(num, den, t):
    """Step response by high-accuracy ODE integration of scipy's own realisation of num/den."""
    a, b, c, d = scipy.signal.tf2ss(num, den)
    sol = scipy.integrate.solve_ivp(
        lambda _t, x: a @ x + b[:, 0],
        (0.0, t[-1]),
        np.zeros(a.shape[0]),
        method="DOP853",
        t_eval=t,
        rtol=1e-12,
        atol=1e-14,
    )
    return (c @ sol.y)[0] + d[0, 0]


@pytest.mark.parametrize("dt_s", [0.01, 0.05])
def test_discrete_filters_equal_continuous_step_response_at_samples(dt_s):
    k, zeta, wn, wm = 0.6, 0.8, 2.5, 0.5
    n = int(round(8.0 / dt_s))
    t = np.arange(n) * dt_s
    u = np.ones((n, 1))
    # translational: position output pos/a = k s / ((s + wm)(s^2 + 2 zeta wn s + wn^2))
    den3 = np.polymul([1.0, wm], [1.0, 2 * zeta * wn, wn**2])
    y = translational_filter(k, zeta, wn, wm).discretize(dt_s).simulate(u)
    np.testing.assert_allclose(y[:, 0], _reference_step([k, 0.0], den3, t), atol=1e-10)
    np.testing.assert_allclose(y[:, 1], _reference_step([k, 0.0, 0.0], den3, t), atol=1e-10)
    # rotational: angle/u = k s / (s^2 + ...)
    den2 = [1.0, 2 * zeta * wn, wn**2]
    y = rotational_filter(k, zeta, wn).discretize(dt_s).simulate(u)
    np.testing.assert_allclose(y[:, 0], _reference_step([k, 0.0], den2, t), atol=1e-10)
    y = tilt_filter(zeta, wn).discretize(dt_s).simulate(u)
    np.testing.assert_allclose(y[:, 0], _reference_step([wn**2], den2, t), atol=1e-10)
    # the reference itself is a real step response: pos starts at 0, tilt goes to 1
    assert abs(_reference_step([wn**2], den2, np.array([0.0, 40.0]))[-1] - 1.0) < 1e-9


def test_discrete_frequency_response_matches_scipy_zoh():
    dt_s = 0.01
    sysc = translational_filter(0.6, 1.0, 2.5, 0.5)
    sysd = sysc.discretize(dt_s)
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((sysc.a, sysc.b, sysc.c, sysc.d), dt_s)
    num, den = scipy.signal.ss2tf(ad, bd, cd, dd)
    _, h_ref = scipy.signal.freqz(num[2], den, worN=ICAO_RAD_S * dt_s)
    np.testing.assert_allclose(sysd.freqresp(ICAO_RAD_S)[:, 2, 0], h_ref, rtol=1e-6)


# -- closed behaviour --------------------------------------------------------------------------


def run(wo, f_fn, w_fn, t_end_s):
    n = int(round(t_end_s / wo.dt_s))
    wo.reset(CueSample(0.0, f_fn(0.0), w_fn(0.0)))
    pose = np.empty((n, 6))
    vel = np.empty((n, 6))
    acc = np.empty((n, 6))
    for i in range(n):
        t = i * wo.dt_s
        c = wo.step(CueSample(t, f_fn(t), w_fn(t)))
        pose[i], vel[i], acc[i] = c.pose, c.vel, c.acc
    return pose, vel, acc


def zero3(_t):
    return np.zeros(3)


def test_implements_washout_protocol_and_is_deterministic():
    wo = ClassicalWashout()
    assert isinstance(wo, Washout)
    assert wo.dt_s == 0.01

    def f(t):
        return F1G + np.array([np.sin(t), 0.5 * np.cos(2 * t), 3 * np.sin(0.7 * t)])

    def w(t):
        return np.array([0.3 * np.sin(1.3 * t), 0.1, -0.2 * np.cos(t)])

    a = run(ClassicalWashout(), f, w, 5.0)[0]
    b = run(ClassicalWashout(), f, w, 5.0)[0]
    assert np.array_equal(a, b)


def test_adapted_start_1g_is_neutral_without_transient():
    pose, vel, acc = run(ClassicalWashout(), lambda t: F1G, zero3, 5.0)
    assert np.max(np.abs(pose)) == 0.0 and np.max(np.abs(vel)) == 0.0
    assert np.max(np.abs(acc)) == 0.0


def test_start_with_a_sustained_force_is_neutral_then_tilts_imperceptibly():
    """Trim with f_x != 0 (trim pitch): neutral first command, then a sub-threshold tilt."""
    wo = ClassicalWashout()
    f0 = F1G + np.array([1.5, -0.8, 0.3])
    # a steady turn rate on top: adapted too, the first command is still neutral
    w0 = np.array([0.05, -0.02, 0.03])
    wo.reset(CueSample(0.0, f0, w0))
    c = wo.step(CueSample(0.01, f0, w0))
    np.testing.assert_allclose(c.pose, 0.0, atol=1e-4)
    pose, vel, _ = run(wo, lambda t: f0, zero3, 20.0)
    np.testing.assert_allclose(pose[0], 0.0, atol=1e-4)  # no jump at the start
    rates = np.diff(np.vstack([np.zeros(6), pose]), axis=0) / wo.dt_s
    assert np.all(np.abs(rates[:, 3]) <= TABLE1.omega_rad_s[0] * (1 + 1e-9))
    assert np.all(np.abs(rates[:, 4]) <= TABLE1.omega_rad_s[1] * (1 + 1e-9))
    # While the platform tilts, T_L(beta) hands the now-redundant part of f_x from the
    # translational channel to gravity: the high-pass sees a slow 1.5 m/s^2 ramp-down and the
    # platform drifts a few cm (measured 6.5 cm), then washes out.
    assert np.max(np.abs(pose[:, :3])) < 0.1
    assert np.max(np.abs(pose[-1, :3])) < 1e-3
    assert np.max(np.abs(pose[:, 5])) < 1e-9 and np.max(np.abs(vel[:, 5])) < 1e-9
    # the steady tilt reproduces the sustained force through gravity (asin form of eqs 8-9)
    np.testing.assert_allclose(
        gravity_specific_force_body([pose[-1, 3], pose[-1, 4], 0.0])[:2], f0[:2], atol=1e-6
    )


def test_sustained_surge_step_washes_out_and_tilts_at_threshold_rate():
    wo = ClassicalWashout()
    f_step = 2.0  # m/s^2, inside the 2.5 m/s^2 input limit

    def f(t):
        return F1G + (t >= 1.0) * np.array([f_step, 0.0, 0.0])

    pose, vel, _ = run(wo, f, zero3, 40.0)
    theta_ss = np.arcsin(f_step / G)
    assert abs(pose[-1, 0]) < 1e-4  # displacement washed out
    assert np.max(pose[:, 0]) > 0.05  # but there was an onset cue, forward
    np.testing.assert_allclose(pose[-1, 4], theta_ss, rtol=1e-7)  # steady tilt = asin(f/g)
    assert abs(theta_ss - f_step / G) / theta_ss < 0.01  # ... = f/g to 1 % (eq 8)
    assert np.max(pose[:, 4]) <= theta_ss + 1e-9  # no overshoot of the tilt
    tilt_rate = np.diff(np.r_[0.0, pose[:, 4]]) / wo.dt_s
    assert np.max(np.abs(tilt_rate)) <= TABLE1.omega_rad_s[1] * (1 + 1e-9)
    assert np.max(np.abs(vel[:, 4])) <= TABLE1.omega_rad_s[1] * (1 + 1e-9)
    # the rate limit actually binds (the 5 rad/s low-pass alone would be far faster)
    assert np.max(np.abs(tilt_rate)) > 0.99 * TABLE1.omega_rad_s[1]
    np.testing.assert_allclose(pose[-1, [1, 2, 3, 5]], 0.0, atol=1e-4)


def test_sustained_sway_tilts_roll_with_eq9_sign_at_roll_threshold():
    wo = ClassicalWashout()

    def f(t):
        return F1G + (t >= 1.0) * np.array([0.0, 1.0, 0.0])

    pose, _, _ = run(wo, f, zero3, 25.0)
    assert pose[-1, 3] < 0.0  # eq 9: phi = -f_y / g
    np.testing.assert_allclose(pose[-1, 3], -np.arcsin(1.0 / G), rtol=1e-7)
    roll_rate = np.diff(np.r_[0.0, pose[:, 3]]) / wo.dt_s
    assert np.max(np.abs(roll_rate)) <= TABLE1.omega_rad_s[0] * (1 + 1e-9)
    assert abs(pose[-1, 1]) < 1e-4


def test_heave_pull_moves_platform_up_then_back():
    def f(t):
        return F1G + ((t >= 1.0) & (t < 4.0)) * np.array([0.0, 0.0, -1.5 * G])  # 2.5 g pull

    pose, _, acc = run(ClassicalWashout(), f, zero3, 20.0)
    i = int(1.0 / 0.01) + 1
    assert acc[i, 2] < 0.0 and pose[i + 20, 2] < 0.0  # upward (z down) onset
    assert np.max(np.abs(pose[-1])) < 1e-3


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_rotational_rate_pulse_returns_to_neutral(axis):
    rate = np.zeros(3)
    rate[axis] = 0.5

    def w(t):
        return rate * ((t >= 1.0) & (t < 3.0))

    pose, _, _ = run(ClassicalWashout(), lambda t: F1G, w, 20.0)
    assert np.max(np.abs(pose[:, 3 + axis])) > np.radians(3.0)  # it did move
    np.testing.assert_allclose(pose[-1], 0.0, atol=1e-4)


TUNED_STEPS = [
    ("surge +", lambda t: F1G + (t >= 1) * np.array([2.5, 0, 0]), zero3),
    ("surge -", lambda t: F1G + (t >= 1) * np.array([-2.5, 0, 0]), zero3),
    ("sway", lambda t: F1G + (t >= 1) * np.array([0, 1.5, 0]), zero3),
    ("pull 2.5 g", lambda t: F1G + ((t >= 1) & (t < 5)) * np.array([0, 0, -1.5 * G]), zero3),
    ("push 0 g", lambda t: F1G + ((t >= 1) & (t < 5)) * np.array([0, 0, G]), zero3),
    ("roll 0.8", lambda t: F1G, lambda t: ((t >= 1) & (t < 4)) * np.array([0.8, 0, 0])),
    ("pitch 0.35", lambda t: F1G, lambda t: ((t >= 1) & (t < 6)) * np.array([0, 0.35, 0])),
    ("yaw -0.35", lambda t: F1G, lambda t: (t >= 1) * np.array([0, 0, -0.35])),
    (
        "surge + pitch-down",
        lambda t: F1G + (t >= 1) * np.array([-2.5, 0, -0.5 * G]),
        lambda t: ((t >= 1) & (t < 4)) * np.array([0, -0.35, 0]),
    ),
]


@pytest.mark.parametrize(("name", "f", "w"), TUNED_STEPS, ids=[c[0] for c in TUNED_STEPS])
def test_tuned_steps_stay_inside_table4_and_rod_envelope(name, f, w):
    pose, vel, acc = run(ClassicalWashout(), f, w, 20.0)
    assert np.all(pose >= TABLE4.pos_min) and np.all(pose <= TABLE4.pos_max)
    assert np.all(pose >= ROD_LO) and np.all(pose <= ROD_HI), name
    assert np.all(np.abs(vel) <= TABLE4.vel_max), name
    assert np.all(np.abs(acc[:, :3]) <= TABLE4.acc_max[:3]), name


def _loop_cues(q_rad_s=0.3, v_mps=100.0):
    """A loop: constant pitch rate, aircraft pitch passes +90, 180 and 270 deg in 20 s."""

    def f(t):
        theta_a = q_rad_s * t
        # specific force = centripetal (v q, towards the loop centre = body -z) - gravity,
        # gravity rotating in body axes as the attitude goes round
        return np.array([G * np.sin(theta_a), 0.0, -G * np.cos(theta_a) - v_mps * q_rad_s])

    def w(_t):
        return np.array([0.0, q_rad_s, 0.0])

    return f, w


def test_loop_through_vertical_has_no_nan_inf_or_spike():
    wo = ClassicalWashout()
    f, w = _loop_cues()
    pose, vel, acc = run(wo, f, w, 20.0)
    assert np.all(np.isfinite(pose)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(acc))
    assert np.all(pose >= TABLE4.pos_min) and np.all(pose <= TABLE4.pos_max)
    step = np.abs(np.diff(np.vstack([np.zeros(6), pose]), axis=0))
    # no spike: the pose never moves faster than Table 4's velocity limits in one step
    assert np.all(step <= TABLE4.vel_max * wo.dt_s), np.max(step / wo.dt_s, axis=0)
    # and the second difference stays bounded by Table 4 accelerations (smooth command)
    d2 = np.abs(np.diff(pose, n=2, axis=0)) / wo.dt_s**2
    assert np.all(d2 <= TABLE4.acc_max), np.max(d2, axis=0)
    # vertical climb: hold the aircraft at exactly 90 deg pitch (f along +x body)
    pose_v, _, _ = run(ClassicalWashout(), lambda t: np.array([G, 0.0, 0.0]), zero3, 10.0)
    assert np.all(np.isfinite(pose_v))


def test_soft_limiter_is_bounded_and_consistent():
    rng = np.random.default_rng(1)
    lo, hi = TABLE4.pos_min, TABLE4.pos_max
    for _ in range(50):
        x = rng.normal(0.0, 2.0, 6)
        v = rng.normal(0.0, 1.0, 6)
        y, yv, _ = soft_limit(x, v, np.zeros(6), lo, hi, 0.8)
        assert np.all(y >= lo) and np.all(y <= hi)
        h = 1e-6
        yp = soft_limit(x + h * v, v, np.zeros(6), lo, hi, 0.8)[0]
        ym = soft_limit(x - h * v, v, np.zeros(6), lo, hi, 0.8)[0]
        np.testing.assert_allclose(yv, (yp - ym) / (2 * h), atol=1e-6)
    # identity inside the knee
    x = 0.5 * hi
    assert np.array_equal(soft_limit(x, x, x, lo, hi, 0.8)[0], x)


LOUD = ClassicalParams(
    f_limit_x_mps2=30.0,
    f_limit_y_mps2=30.0,
    f_limit_z_mps2=30.0,
    omega_limit_roll_rad_s=3.0,
    omega_limit_pitch_rad_s=3.0,
    omega_limit_yaw_rad_s=3.0,
    hp_trans_gain_x=3.0,
    hp_trans_gain_y=3.0,
    hp_trans_gain_z=3.0,
    hp_rot_gain_roll=3.0,
    hp_rot_gain_pitch=3.0,
    hp_rot_gain_yaw=3.0,
    tilt_rate_limit_roll_rad_s=1.0,
    tilt_rate_limit_pitch_rad_s=1.0,
)


@settings(max_examples=20, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.lists(st.floats(-40.0, 40.0), min_size=3, max_size=3),
            st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
            st.integers(1, 80),
        ),
        min_size=1,
        max_size=8,
    ),
    st.booleans(),
)
def test_random_bounded_inputs_never_nan_or_outside_limiter(segments, loud):
    wo = ClassicalWashout(LOUD if loud else None)
    wo.reset(CueSample(0.0, F1G, np.zeros(3)))
    t = 0.0
    for df, w, n in segments:
        f = F1G + np.array(df)
        for _ in range(n):
            t += wo.dt_s
            c = wo.step(CueSample(t, f, np.array(w)))
            assert np.all(np.isfinite(c.pose)) and np.all(np.isfinite(c.vel))
            assert np.all(np.isfinite(c.acc))
            assert np.all(c.pose >= TABLE4.pos_min) and np.all(c.pose <= TABLE4.pos_max)


def test_loud_params_reach_the_limiter():
    """The property test above is not vacuous: these inputs do press on the limiter."""
    wo = ClassicalWashout(LOUD)

    def f(t):
        return F1G + (t >= 0.1) * np.array([40.0, -40.0, 40.0])

    pose, _, _ = run(wo, f, lambda t: np.array([3.0, 3.0, 3.0]), 3.0)
    assert np.any(np.max(np.abs(pose), axis=0) > 0.9 * np.minimum(-TABLE4.pos_min, TABLE4.pos_max))


# -- parameters --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("hp_trans_omega_x_rad_s", -1.0),
        ("hp_trans_omega_m_z_rad_s", 0.0),
        ("hp_rot_zeta_pitch", -0.5),
        ("lp_tilt_zeta_y", float("nan")),
        ("tilt_rate_limit_roll_rad_s", 0.0),
        ("f_limit_x_mps2", -2.0),
        ("hp_trans_gain_y", -0.1),
        ("limiter_knee", 1.0),
    ],
)
def test_invalid_parameters_name_field_and_range(field, value):
    with pytest.raises(ValueError, match=field) as err:
        ClassicalParams(**{field: value})
    assert "must be in" in str(err.value)


def test_defaults_and_serialisation():
    p = ClassicalParams()
    np.testing.assert_allclose(p.tilt_rate_limit_rad_s, np.radians([3.6, 3.0]))
    d = p.to_dict()
    assert len(d) > 20 and all(isinstance(v, float) for v in d.values())
    assert ClassicalParams.from_dict(d) == p
    q = ClassicalParams.from_dict({"hp_trans_omega_x_rad_s": 2.0})
    assert q == dataclasses.replace(p, hp_trans_omega_x_rad_s=2.0)
    with pytest.raises(ValueError, match="unknown parameter.*hp_omega_x"):
        ClassicalParams.from_dict({"hp_omega_x": 1.0})
    with pytest.raises(ValueError, match="dt_s"):
        ClassicalWashout(dt_s=0.0)
    with pytest.raises(ValueError, match="non-finite"):
        ClassicalWashout().step(CueSample(0.0, np.array([np.nan, 0.0, -G]), np.zeros(3)))


def test_strided_and_fortran_ordered_samples_step_like_contiguous_ones():
    """Rows of a Fortran-ordered record and strided views give the same commands."""
    rng = np.random.default_rng(5)
    f = F1G + rng.normal(0.0, 2.0, (40, 3))
    w = rng.normal(0.0, 0.2, (40, 3))
    f_fortran, w_wide = np.asfortranarray(f), np.repeat(w, 2, axis=1)
    plain, strided = ClassicalWashout(), ClassicalWashout()
    for k in range(40):
        a = plain.step(CueSample(0.01 * k, f[k].copy(), w[k].copy()))
        b = strided.step(CueSample(0.01 * k, f_fortran[k], w_wide[k, ::2]))
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.acc, b.acc)


def test_rejected_sample_leaves_the_state_untouched():
    """A non-finite sample raises before any filter moves: the next commands are unchanged."""
    good = [
        CueSample(0.01 * k, F1G + np.array([2.0, -1.0, 0.5]), np.full(3, 0.2)) for k in range(5)
    ]
    clean, hit = ClassicalWashout(), ClassicalWashout()
    for k, s in enumerate(good):
        if k == 2:
            with pytest.raises(ValueError, match="non-finite"):
                hit.step(CueSample(s.t_s, s.f_mps2, np.array([0.0, np.inf, 0.0])))
        a, b = clean.step(s), hit.step(s)
        for u, v in ((a.pose, b.pose), (a.vel, b.vel), (a.acc, b.acc)):
            np.testing.assert_array_equal(u, v)
    assert np.any(a.pose != 0.0)


def test_configurable_rate():
    """At 50 Hz the same sustained cue reaches the same steady tilt at the threshold rate."""
    wo = ClassicalWashout(dt_s=0.02)
    pose, _, _ = run(wo, lambda t: F1G + (t >= 1) * np.array([1.0, 0, 0]), zero3, 40.0)
    np.testing.assert_allclose(pose[-1, 4], np.arcsin(1.0 / G), rtol=1e-7)
    rate = np.diff(np.r_[0.0, pose[:, 4]]) / 0.02
    assert np.max(np.abs(rate)) <= TABLE1.omega_rad_s[1] * (1 + 1e-9)


def test_velocity_and_acceleration_are_derivatives_of_the_pose():
    """vel/acc in the command are the pose's own time derivatives (smooth input)."""
    wo = ClassicalWashout()

    def c(w_rad_s, t):  # smooth start: value and slope 0 at t = 0
        return 1.0 - np.cos(w_rad_s * t)

    def f(t):
        return F1G + np.array([1.2 * c(0.8, t), -0.7 * c(1.1, t), 4.0 * c(1.7, t)])

    def w(t):
        return np.array([0.3 * c(0.9, t), -0.15 * c(1.2, t), 0.1 * c(1.0, t)])

    pose, vel, acc = run(wo, f, w, 10.0)
    dt = wo.dt_s
    fd_vel = (pose[2:] - pose[:-2]) / (2 * dt)
    scale_v = np.max(np.abs(vel), axis=0)
    assert np.all(np.max(np.abs(fd_vel - vel[1:-1]), axis=0) <= 0.02 * scale_v + 1e-12)
    # acc is the value at the end of each held-input period (translation: exact filter output
    # incl. eq 5's feed-through k*a; rotation: backward difference). The period-mean
    # acceleration (backward difference of vel) differs from it by the half-period timing of
    # that feed-through, k * da/dt * dt / 2: a few percent here (measured 3.6-7.3 %).
    bd_acc = (vel[1:] - vel[:-1]) / dt
    err = np.max(np.abs(bd_acc - acc[1:]), axis=0)
    assert np.all(err <= 0.1 * np.max(np.abs(acc), axis=0) + 1e-12), err


def test_step_implements_the_discrete_filters_in_the_linear_regime():
    """Heave and yaw alone keep T_L, T_S at identity: step() is then exactly eqs 5-6 (ZOH),
    returning the filter state at the end of each held-input period. (Roll is not linear in
    this sense: a rolled cab makes T_L(beta) ask the sway channel to cancel the false lateral
    force, which is the classical structure's intent.)"""
    wo = ClassicalWashout()
    n = 600
    t = np.arange(n) * wo.dt_s
    dfz = 3.0 * np.sin(1.3 * t) + 1.0 * (t > 2.0)
    r_rate = 0.2 * (t > 1.0) + 0.1 * np.sin(0.7 * t)
    wo.reset(CueSample(0.0, F1G, np.zeros(3)))
    pose = np.empty((n, 6))
    vel = np.empty((n, 6))
    for k in range(n):
        f = F1G + np.array([0.0, 0.0, dfz[k]])
        c = wo.step(CueSample(t[k], f, np.array([0.0, 0.0, r_rate[k]])))
        pose[k], vel[k] = c.pose, c.vel
    # inside the limiter knee, so the limiter is the identity
    assert np.all(np.abs(pose) < 0.8 * np.minimum(-TABLE4.pos_min, TABLE4.pos_max))
    y = wo.filters.trans_d[2].simulate(np.r_[dfz, 0.0][:, None])
    np.testing.assert_allclose(pose[:, 2], y[1:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel[:, 2], y[1:, 1], rtol=0, atol=1e-12)
    rot = wo.filters.rot_d[2]
    u = np.r_[r_rate, 0.0]
    y = rot.simulate(u[:, None])
    np.testing.assert_allclose(pose[:, 5], y[1:, 0], rtol=0, atol=1e-12)
    # the rate output's feed-through uses the input held over the period (u[k], not u[k+1])
    np.testing.assert_allclose(
        vel[:, 5], y[1:, 1] - rot.d[1, 0] * (u[1:] - u[:-1]), rtol=0, atol=1e-12
    )
    assert np.max(np.abs(pose[:, [0, 1, 3, 4]])) < 1e-12  # no cross-talk


def test_input_kernels_against_their_formulas() -> None:
    """Step 1, eq 1 and the tilt targets (compiled row kernels) against the formulas in numpy,
    one sample and a batch alike."""
    from stewart_twin.core.frames import euler_to_matrix
    from stewart_twin.washout.classical import inertial_acceleration, scale_inputs, tilt_targets

    rng = np.random.default_rng(9)
    f = F1G + rng.normal(size=(30, 3)) * 4.0
    w = rng.normal(size=(30, 3))
    beta = rng.uniform(-0.3, 0.3, (30, 3))
    p = ClassicalParams(f_scale_x=0.7, omega_scale_pitch=0.5)
    f_s, w_s = scale_inputs(p, f, w)
    np.testing.assert_allclose(
        f_s, F1G + np.clip(p.f_scale * (f - F1G), -p.f_limit_mps2, p.f_limit_mps2), atol=1e-15
    )
    np.testing.assert_allclose(
        w_s, np.clip(p.omega_scale * w, -p.omega_limit_rad_s, p.omega_limit_rad_s), atol=1e-15
    )
    a_i = inertial_acceleration(beta, f_s)
    ref = np.einsum("kij,kj->ki", euler_to_matrix(beta), f_s) + np.array([0.0, 0.0, G])
    np.testing.assert_allclose(a_i, ref, atol=1e-12)
    assert np.array_equal(inertial_acceleration(beta[3], f_s[3]), a_i[3])
    tt = tilt_targets(f_s)
    theta = np.arcsin(np.clip(f_s[:, 0] / G, -1.0, 1.0))
    phi = -np.arcsin(np.clip(f_s[:, 1] / (G * np.cos(theta)), -1.0, 1.0))
    np.testing.assert_allclose(tt, np.column_stack([theta, phi]), atol=1e-14)
    assert np.array_equal(tilt_targets(f_s[4]), tt[4])
