"""Stewart kinematics (stewart_twin.platform.kinematics): geometry facts, IK/FK, Jacobians,
workspace."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_twin.core import frames
from stewart_twin.core.errors import ConvergenceError
from stewart_twin.core.limits import DOF_NAMES, TABLE4
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    check_workspace,
    forward_kinematics,
    inverse_jacobian,
    leg_lengths,
    leg_vectors,
    lengths_and_jacobian,
    pose_rate_jacobian,
    pose_to_world,
    single_axis_reach,
)


def _segment_distance(p1, q1, p2, q2):
    """Minimum distance between segments p1-q1 and p2-q2 (dense sampling + refinement)."""
    s = np.linspace(0.0, 1.0, 401)
    a = p1 + s[:, None] * (q1 - p1)
    b = p2 + s[:, None] * (q2 - p2)
    return float(np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)))


def _min_clearance(pose, geom=GEOMETRY):
    t, r = pose_to_world(pose, geom)
    tops = t + geom.platform_joints_m @ r.T
    bots = geom.base_joints_m
    return min(
        _segment_distance(bots[i], tops[i], bots[j], tops[j])
        for i, j in itertools.combinations(range(6), 2)
    )


# --- geometry facts claimed in the issue / README ------------------------------------------


def test_neutral_height_puts_all_legs_at_mid_stroke():
    h = GEOMETRY.neutral_height_m
    assert h == pytest.approx(1.4424, abs=1e-3)
    ll = GEOMETRY.neutral_leg_lengths_m
    np.testing.assert_allclose(ll, 1.6, atol=2e-4)
    assert np.mean(ll) == pytest.approx(1.6, abs=1e-12)


def test_chosen_geometry_is_well_conditioned_and_legs_clear():
    j = inverse_jacobian(np.zeros(6))
    assert 2.5 < np.linalg.cond(j) < 3.5
    assert 0.40 < _min_clearance(np.zeros(6)) < 0.45


def test_literal_table3_pairing_cannot_reach_mid_stroke_and_radial_is_near_singular():
    """Why the mirrored set was chosen: the literal platform set fails."""
    b = GEOMETRY.base_joints_m
    q_lit = np.array(
        [
            [-0.21, 0.918],
            [-0.9, -0.277],
            [-0.69, -0.641],
            [0.69, -0.641],
            [0.9, -0.277],
            [0.21, 0.918],
        ]
    )
    q_lit = np.hstack([q_lit, np.zeros((6, 1))])
    # Literal b_i <-> q_i: horizontal offsets differ so much that no height fits 1.3-1.9 m.
    d = np.linalg.norm((q_lit - b)[:, :2], axis=1)
    hs = np.linspace(0.0, 2.0, 2001)
    ll = np.sqrt(d[None, :] ** 2 + hs[:, None] ** 2)
    assert not np.any(np.all((ll >= 1.3) & (ll <= 1.9), axis=1))
    # Radial pairing (each b with the q nearest in azimuth): singular-ish in yaw.
    az_b = np.arctan2(b[:, 1], b[:, 0])
    az_q = np.arctan2(q_lit[:, 1], q_lit[:, 0])
    idx = [int(np.argmin(np.abs(np.angle(np.exp(1j * (az_q - a)))))) for a in az_b]
    assert sorted(idx) == list(range(6))
    g = StewartGeometry(b, q_lit[idx])
    assert np.linalg.cond(inverse_jacobian(np.zeros(6), g)) > 50.0


def test_geometry_validation_names_the_field():
    with pytest.raises(ValueError, match="base_joints_m"):
        StewartGeometry(base_joints_m=np.zeros((5, 3)))
    with pytest.raises(ValueError, match="rod_min_m"):
        StewartGeometry(rod_min_m=2.0, rod_max_m=1.9)
    with pytest.raises(ValueError, match="plane z = 0"):
        StewartGeometry(platform_joints_m=np.ones((6, 3)))


# --- IK / FK ----------------------------------------------------------------------------------

pose_strategy = st.tuples(
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(-0.3, 0.3),
).map(np.array)


def test_leg_lengths_match_definition_and_are_vectorised():
    rng = np.random.default_rng(0)
    poses = rng.uniform(-0.2, 0.2, size=(4, 5, 6))
    ll = leg_lengths(poses)
    assert ll.shape == (4, 5, 6)
    p = poses[2, 3]
    t = np.array([0, 0, GEOMETRY.neutral_height_m]) + frames.vec_aircraft_to_world(p[:3])
    r = frames.FLIP @ frames.euler_to_matrix(p[3:]) @ frames.FLIP
    direct = [
        np.linalg.norm(t + r @ GEOMETRY.platform_joints_m[i] - GEOMETRY.base_joints_m[i])
        for i in range(6)
    ]
    np.testing.assert_allclose(ll[2, 3], direct, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(leg_vectors(p), axis=1), ll[2, 3], atol=1e-14)


def test_heave_down_shortens_all_legs_and_pitch_up_lifts_the_nose():
    assert np.all(leg_lengths([0, 0, 0.05, 0, 0, 0]) < 1.6 - 0.04)
    t, r = pose_to_world([0, 0, 0, 0, 0.1, 0])
    nose = r @ np.array([1.0, 0, 0])
    assert nose[2] > 0.09  # nose-up pitch raises the +x axis in world (z up)


@settings(max_examples=60, deadline=None)
@given(pose_strategy)
def test_ik_fk_round_trip(pose):
    back = forward_kinematics(leg_lengths(pose))
    np.testing.assert_allclose(back, pose, atol=1e-9)


def test_fk_failure_is_a_clear_convergence_error():
    with pytest.raises(ConvergenceError, match="no convergence"):
        forward_kinematics(np.array([1.3, 1.9, 1.3, 1.9, 1.3, 1.9]) * 3.0, max_iter=5)
    with pytest.raises(ValueError, match="lengths_m"):
        forward_kinematics([1.6] * 5)


@settings(max_examples=30, deadline=None)
@given(pose_strategy)
def test_pose_rate_jacobian_equals_finite_differences(pose):
    eps = 1e-6
    fd = np.stack(
        [
            (leg_lengths(pose + eps * e) - leg_lengths(pose - eps * e)) / (2 * eps)
            for e in np.eye(6)
        ],
        axis=1,
    )
    np.testing.assert_allclose(pose_rate_jacobian(pose), fd, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(pose_strategy, st.tuples(*[st.floats(-1, 1)] * 6).map(np.array))
def test_inverse_jacobian_maps_world_twist_to_leg_rates(pose, twist):
    """l_dot from eq 14 (world v, omega) equals the FD of IK along the induced pose motion."""
    dt = 1e-6
    t0, r0 = pose_to_world(pose)
    v, w = twist[:3], twist[3:]

    def lengths_at(s):
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        ang = np.linalg.norm(w) * s
        k = wx / max(np.linalg.norm(w), 1e-300)
        rot = np.eye(3) + np.sin(ang) * k + (1 - np.cos(ang)) * k @ k
        t = t0 + v * s
        r = rot @ r0
        tops = t + GEOMETRY.platform_joints_m @ r.T
        return np.linalg.norm(tops - GEOMETRY.base_joints_m, axis=1)

    fd = (lengths_at(dt) - lengths_at(-dt)) / (2 * dt)
    np.testing.assert_allclose(inverse_jacobian(pose) @ twist, fd, atol=1e-7)


def test_pose_rate_jacobian_is_vectorised():
    rng = np.random.default_rng(1)
    poses = rng.uniform(-0.2, 0.2, size=(3, 4, 6))
    jj = pose_rate_jacobian(poses)
    assert jj.shape == (3, 4, 6, 6)
    np.testing.assert_allclose(jj[1, 2], pose_rate_jacobian(poses[1, 2]), atol=1e-15)


# --- workspace ------------------------------------------------------------------------------


def test_single_axis_reach_matches_rod_limits_and_is_inside_table4():
    reach = single_axis_reach()
    assert list(reach) == list(DOF_NAMES)
    for k, (name, (lo, hi)) in enumerate(reach.items()):
        assert lo < 0 < hi
        for s in (lo, hi):
            p = np.zeros(6)
            p[k] = s
            ll = leg_lengths(p)
            # On the boundary one leg is at a rod limit, none beyond.
            assert np.min(np.minimum(np.abs(ll - 1.3), np.abs(ll - 1.9))) < 1e-8
            assert np.all((ll >= 1.3 - 1e-8) & (ll <= 1.9 + 1e-8))
        # The rods bind before Table 4 on every axis except yaw's Table-4 bound.
        if name != "yaw":
            assert TABLE4.pos_min[k] < lo and hi < TABLE4.pos_max[k]
    assert reach["surge"][1] == pytest.approx(0.545, abs=0.01)
    assert reach["yaw"][1] > TABLE4.pos_max[5]
    margin = single_axis_reach(rod_margin_m=0.05)
    assert all(margin[n][1] < reach[n][1] for n in DOF_NAMES)


def test_check_workspace_flags_rods_and_table4():
    assert check_workspace(np.zeros(6)).ok
    bad = check_workspace([0.8, 0, 0, 0, 0, 0])
    assert not bad.ok and bad.rod_violations.any() and not bad.table4_violations.any()
    yaw = check_workspace([0, 0, 0, 0, 0, np.radians(30.0)])
    assert not yaw.ok and yaw.table4_violations[5] and not yaw.rod_violations.any()
    with pytest.raises(ValueError, match="rod_margin_m"):
        check_workspace(np.zeros(6), rod_margin_m=0.31)


def test_one_pose_has_the_bits_of_a_batch() -> None:
    """One compiled IK serves single poses and batches: the same bits either way."""
    rng = np.random.default_rng(5)
    poses = rng.uniform(-0.3, 0.3, (25, 6))
    lengths, jac = lengths_and_jacobian(poses)
    for k, p in enumerate(poses):
        assert np.array_equal(leg_lengths(p), lengths[k])
        assert np.array_equal(pose_rate_jacobian(p), jac[k])
    assert np.array_equal(leg_lengths(poses.reshape(5, 5, 6)).reshape(25, 6), lengths)
