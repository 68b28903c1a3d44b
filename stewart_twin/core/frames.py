"""Frames, rotations and the one place where conventions are converted.

Conventions used throughout the project
---------------------------------------
* **Aircraft / cue convention** ("NED-like body axes"): x forward, y right, z down.
  Specific force in level 1 g flight or at rest reads ``(0, 0, -g)``. Body rates
  ``p, q, r`` are positive for right-wing-down roll, nose-up pitch, nose-right yaw.
* **Platform pose** ``[x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad]`` is expressed in the
  same aircraft convention, relative to the neutral pose: +x surge forward, +y sway right,
  +z heave **down**, Z-Y-X Euler angles (eq 1). A nose-up pitch tilt ``theta > 0`` makes the
  pilot feel ``f_x = +g sin(theta)`` (like a forward acceleration), a right roll ``phi > 0``
  gives ``f_y = -g sin(phi) cos(theta)`` (eqs 8-9 of the seed paper).
* **MuJoCo world** (and the Table 3 geometry): x forward, y left, z up; the base joint plane
  is z = 0. The map between the two is ``M = diag(1, -1, -1)``: a vector ``v_w = M v_a`` and a
  rotation ``R_w = M R_a M``. Under this map roll is unchanged while pitch and yaw change sign.
* **Quaternions**: MuJoCo stores ``(w, x, y, z)``, SciPy uses ``(x, y, z, w)``. Conversions
  happen only in this module (:func:`quat_wxyz_to_matrix`, :func:`matrix_to_quat_wxyz`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.constants import GRAVITY_MPS2  # re-exported: defined in core.constants

FT_TO_M: float = 0.3048
"""Metres per international foot (ft -> m, ft/s -> m/s, ft/s^2 -> m/s^2)."""

FLIP: NDArray[np.float64] = np.diag([1.0, -1.0, -1.0])
"""Aircraft (x fwd, y right, z down) <-> MuJoCo world (x fwd, y left, z up). Self-inverse."""

# Below this |cos(theta)| the Euler-rate transform T_S is treated as singular (about 89.4 deg).
COS_THETA_MIN: float = 1e-2


def rot_x(angle_rad: float) -> NDArray[np.float64]:
    """Active rotation matrix about x by ``angle_rad`` (rad)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> NDArray[np.float64]:
    """Active rotation matrix about y by ``angle_rad`` (rad)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> NDArray[np.float64]:
    """Active rotation matrix about z by ``angle_rad`` (rad)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_to_matrix(euler_rad: ArrayLike) -> NDArray[np.float64]:
    """T_L of eq (1): body -> fixed axes for Z-Y-X Euler angles.

    Parameters
    ----------
    euler_rad : array_like, shape (..., 3)
        ``(phi, theta, psi)`` roll, pitch, yaw (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``R = Rz(psi) Ry(theta) Rx(phi)``; ``v_fixed = R @ v_body``.
    """
    e = np.asarray(euler_rad, dtype=float)
    return matrix_from_trig(euler_trig(e), e.shape[:-1])


def euler_trig(euler_rad: NDArray[np.float64]) -> tuple[Any, ...]:
    """``cos phi, sin phi, cos theta, sin theta, cos psi, sin psi`` of angles (..., 3) (rad)."""
    phi, theta, psi = euler_rad[..., 0], euler_rad[..., 1], euler_rad[..., 2]
    return np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)


def matrix_from_trig(trig: tuple[Any, ...], batch_shape: tuple[int, ...]) -> NDArray[np.float64]:
    """T_L (``batch_shape`` + (3, 3)) from :func:`euler_trig` output."""
    return np.stack(euler_matrix_entries(*trig), axis=-1).reshape(batch_shape + (3, 3))


@register_jitable
def euler_matrix_entries(cf: Any, sf: Any, ct: Any, st: Any, cp: Any, sp: Any) -> tuple[Any, ...]:
    """The nine entries of T_L (eq 1), row-major, from the cosines and sines of the angles.

    The one formula of the rotation: works on floats (a single pose, fast), on arrays
    (batches) and inside compiled kernels (it is jitable) with the same operations in the same
    order.
    """
    return (
        ct * cp,
        sf * st * cp - cf * sp,
        cf * st * cp + sf * sp,
        ct * sp,
        sf * st * sp + cf * cp,
        cf * st * sp - sf * cp,
        -st,
        sf * ct,
        cf * ct,
    )


def matrix_to_euler(r: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`euler_to_matrix`: Z-Y-X Euler angles ``(phi, theta, psi)`` (rad)."""
    m = np.asarray(r, dtype=float)
    if m.shape == (3, 3):
        return np.array(euler_from_entries(m[0, 0], m[1, 0], m[2, 0], m[2, 1], m[2, 2]))
    theta = -np.arcsin(np.clip(m[..., 2, 0], -1.0, 1.0))
    phi = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    psi = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([phi, theta, psi], axis=-1)


@register_jitable
def euler_from_entries(
    r00: float, r10: float, r20: float, r21: float, r22: float
) -> tuple[float, float, float]:
    """Z-Y-X Euler angles ``(phi, theta, psi)`` (rad) of one rotation from the five entries of
    T_L that fix them (one matrix, in Python or inside a compiled kernel)."""
    return (
        math.atan2(r21, r22),
        -math.asin(min(max(r20, -1.0), 1.0)),
        math.atan2(r10, r00),
    )


@register_jitable
def flip_conjugate_entries(r: Any) -> tuple[Any, ...]:
    """The 9 row-major entries of ``FLIP R FLIP`` from those of ``R``: a rotation between the
    aircraft convention and MuJoCo's world axes, either way (it is its own inverse). FLIP
    flips axes 1 and 2, so the entries with exactly one flipped index change sign. On floats,
    arrays and inside compiled kernels."""
    return (r[0], -r[1], -r[2], -r[3], r[4], r[5], -r[6], r[7], r[8])


@register_jitable
def aircraft_euler_of_world_matrix(r_world: Any) -> tuple[float, float, float]:
    """Aircraft-convention Euler angles of a platform -> world rotation in MuJoCo axes, given
    as its 9 row-major entries: the angles of :func:`flip_conjugate_entries` of it."""
    r = flip_conjugate_entries(r_world)
    return euler_from_entries(r[0], r[3], r[6], r[7], r[8])


@register_jitable
def _euler_rate_terms(phi: float, theta: float) -> tuple[float, float, float, float, float, float]:
    """Non-trivial entries of T_S: ``sf st / ct, cf st / ct, cf, sf, sf / ct, cf / ct``."""
    ct = math.cos(theta)
    ct = math.copysign(max(abs(ct), COS_THETA_MIN), ct if ct != 0.0 else 1.0)
    st = math.sin(theta)
    cf, sf = math.cos(phi), math.sin(phi)
    return sf * st / ct, cf * st / ct, cf, sf, sf / ct, cf / ct


def euler_rate_matrix(euler_rad: ArrayLike) -> NDArray[np.float64]:
    """T_S of eq (4): body rates (p, q, r) -> Euler rates, guarded at the singularity.

    Near ``theta = +-90 deg`` the exact T_S blows up; ``cos(theta)`` is clamped in magnitude to
    :data:`COS_THETA_MIN` (keeping its sign) so the result stays finite and bounded. Callers that
    can reach that attitude (aircraft upsets) should use body rates directly instead; the
    platform itself never gets near it (|theta| <= 22 deg).

    Parameters
    ----------
    euler_rad : array_like, shape (3,)
        ``(phi, theta, psi)`` (rad).

    Returns
    -------
    ndarray, shape (3, 3)
    """
    a, b, cf, sf, c, d = _euler_rate_terms(float(euler_rad[0]), float(euler_rad[1]))
    return np.array([[1.0, a, b], [0.0, cf, -sf], [0.0, c, d]])


@register_jitable
def euler_rates(euler_rad: ArrayLike, omega_rad_s: ArrayLike) -> tuple[float, float, float]:
    """``T_S(euler) @ omega`` for one attitude, in Python floats (no array overhead; also
    inside compiled kernels).

    The same guarded T_S as :func:`euler_rate_matrix`, for per-sample recursions.

    Parameters
    ----------
    euler_rad : sequence of 3 floats
        ``(phi, theta, psi)`` (rad); ``psi`` does not enter.
    omega_rad_s : sequence of 3 floats
        Body rates ``(p, q, r)`` (rad/s).

    Returns
    -------
    tuple of 3 floats
        Euler rates ``(phi_dot, theta_dot, psi_dot)`` (rad/s).
    """
    a, b, cf, sf, c, d = _euler_rate_terms(float(euler_rad[0]), float(euler_rad[1]))
    p, q, r = omega_rad_s[0], omega_rad_s[1], omega_rad_s[2]
    return p + a * q + b * r, cf * q - sf * r, c * q + d * r


def body_rate_matrix(euler_rad: ArrayLike) -> NDArray[np.float64]:
    """Inverse of T_S (eq 2): Euler rates -> body rates (p, q, r). Never singular.

    ``euler_rad`` of shape (..., 3) gives matrices of shape (..., 3, 3).
    """
    e = np.asarray(euler_rad, dtype=float)
    phi, theta = e[..., 0], e[..., 1]
    ct, st = np.cos(theta), np.sin(theta)
    cf, sf = np.cos(phi), np.sin(phi)
    m = np.zeros(e.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1.0
    m[..., 0, 2], m[..., 1, 1], m[..., 1, 2], m[..., 2, 1], m[..., 2, 2] = body_rate_entries(
        cf, sf, ct, st
    )
    return m


@register_jitable
def body_rate_entries(cf: Any, sf: Any, ct: Any, st: Any) -> tuple[Any, ...]:
    """The non-trivial entries ``(0, 2), (1, 1), (1, 2), (2, 1), (2, 2)`` of
    :func:`body_rate_matrix` (the others are 1 at (0, 0) and 0), from the cosines and sines of
    roll and pitch: on floats, arrays and inside compiled kernels."""
    return -st, cf, sf * ct, -sf, cf * ct


def gravity_specific_force_body(euler_rad: ArrayLike) -> NDArray[np.float64]:
    """Specific force at rest in body axes (aircraft convention), ``-R^T (0, 0, g)``.

    Returns ``(g sin(theta), -g sin(phi) cos(theta), -g cos(phi) cos(theta))`` (m/s^2).
    """
    e = np.asarray(euler_rad, dtype=float)
    phi, theta = e[..., 0], e[..., 1]
    g = GRAVITY_MPS2
    return np.stack(
        [g * np.sin(theta), -g * np.sin(phi) * np.cos(theta), -g * np.cos(phi) * np.cos(theta)],
        axis=-1,
    )


# --- aircraft <-> MuJoCo world -------------------------------------------------------------


def vec_aircraft_to_world(v: ArrayLike) -> NDArray[np.float64]:
    """Vector(s) in aircraft convention (z down) -> MuJoCo world (z up), shape (..., 3)."""
    out = np.array(v, dtype=float)
    out[..., 1:] *= -1.0
    return out


vec_world_to_aircraft = vec_aircraft_to_world
"""The flip is its own inverse."""


def euler_aircraft_to_world(euler_rad: ArrayLike) -> NDArray[np.float64]:
    """Z-Y-X Euler angles in aircraft convention -> the same rotation's angles in world axes."""
    out = np.array(euler_rad, dtype=float)
    out[..., 1:] *= -1.0
    return out


euler_world_to_aircraft = euler_aircraft_to_world


def quat_wxyz_to_matrix(q_wxyz: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion in MuJoCo order ``(w, x, y, z)`` -> rotation matrix (3, 3)."""
    w, x, y, z = (float(c) for c in np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat_wxyz(r: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) -> unit quaternion in MuJoCo order ``(w, x, y, z)``, w >= 0."""
    m = np.asarray(r, dtype=float)
    tr = np.trace(m)
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    qa = np.asarray(q)
    qa /= np.linalg.norm(qa)
    return qa if qa[0] >= 0.0 else -qa
