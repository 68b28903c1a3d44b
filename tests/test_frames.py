"""Frame and rotation conventions (stewart_twin.core.frames)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from stewart_twin.core import frames

angles = st.floats(-3.0, 3.0)


@given(angles, st.floats(-1.5, 1.5), angles)
def test_euler_matrix_is_zyx_product_and_roundtrips(phi, theta, psi):
    r = frames.euler_to_matrix([phi, theta, psi])
    expected = frames.rot_z(psi) @ frames.rot_y(theta) @ frames.rot_x(phi)
    np.testing.assert_allclose(r, expected, atol=1e-12)
    np.testing.assert_allclose(frames.matrix_to_euler(r), [phi, theta, psi], atol=1e-9)


@given(angles, st.floats(-1.5, 1.5), angles)
def test_quaternion_boundary_roundtrip(phi, theta, psi):
    r = frames.euler_to_matrix([phi, theta, psi])
    q = frames.matrix_to_quat_wxyz(r)
    assert q[0] >= 0.0
    np.testing.assert_allclose(frames.quat_wxyz_to_matrix(q), r, atol=1e-12)


@given(angles, st.floats(-1.4, 1.4), angles)
def test_euler_rate_matrix_inverts_body_rate_matrix(phi, theta, psi):
    e = [phi, theta, psi]
    np.testing.assert_allclose(
        frames.euler_rate_matrix(e) @ frames.body_rate_matrix(e), np.eye(3), atol=1e-9
    )


def test_euler_rate_matrix_is_finite_at_vertical_pitch():
    for theta in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-12):
        ts = frames.euler_rate_matrix([0.3, theta, 0.0])
        assert np.all(np.isfinite(ts))
        assert np.max(np.abs(ts)) <= 1.0 / frames.COS_THETA_MIN + 1.0


def test_euler_rates_match_finite_difference_of_rotation():
    e = np.array([0.2, -0.4, 0.7])
    edot = np.array([0.3, -0.1, 0.5])
    h = 1e-6
    rdot = (frames.euler_to_matrix(e + h * edot) - frames.euler_to_matrix(e - h * edot)) / (2 * h)
    w_hat = frames.euler_to_matrix(e).T @ rdot  # body-frame skew matrix
    w_body = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
    np.testing.assert_allclose(frames.body_rate_matrix(e) @ edot, w_body, atol=1e-8)


@pytest.mark.parametrize(
    ("euler", "expected"),
    [
        ([0.0, 0.0, 0.0], [0.0, 0.0, -frames.GRAVITY_MPS2]),
        (
            [0.0, 0.1, 0.0],
            [frames.GRAVITY_MPS2 * np.sin(0.1), 0.0, -frames.GRAVITY_MPS2 * np.cos(0.1)],
        ),
        (
            [0.1, 0.0, 0.0],
            [0.0, -frames.GRAVITY_MPS2 * np.sin(0.1), -frames.GRAVITY_MPS2 * np.cos(0.1)],
        ),
    ],
)
def test_gravity_specific_force_signs(euler, expected):
    """Nose-up pitch reads +f_x (eq 8), right roll reads -f_y (eq 9)."""
    f = frames.gravity_specific_force_body(euler)
    g_body = frames.euler_to_matrix(euler).T @ np.array([0.0, 0.0, frames.GRAVITY_MPS2])
    np.testing.assert_allclose(f, -g_body, atol=1e-12)
    np.testing.assert_allclose(f, expected, atol=1e-12)


def test_aircraft_world_flip_is_a_proper_rotation_map():
    e = np.array([0.2, 0.3, -0.4])
    r_a = frames.euler_to_matrix(e)
    r_w = frames.FLIP @ r_a @ frames.FLIP
    np.testing.assert_allclose(frames.euler_to_matrix(frames.euler_aircraft_to_world(e)), r_w)
    np.testing.assert_allclose(frames.vec_aircraft_to_world([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
