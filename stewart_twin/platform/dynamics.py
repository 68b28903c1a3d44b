"""Rigid-payload inverse dynamics: the leg forces a pose acceleration needs.

The payload (platform and cab) is one rigid body; the legs' own mass, the actuators' reflected
rotor inertia and the velocity-product (Coriolis) terms are left out. In the pose coordinates of
:mod:`stewart_twin.platform.kinematics` (aircraft axes, z down, Z-Y-X Euler angles), virtual work
gives ``J^T f = M(q) q_ddot + G(q)`` with ``J = d l / d q`` the pose-rate Jacobian, ``f`` the leg
forces (positive extending), ``M`` the payload's mass matrix and ``G = dV/dq`` the generalised
force that carries its weight. So
``f = J^-T M q_ddot + J^-T G``: affine in the pose acceleration at a given pose, which is what a
planner needs to keep the actuators inside their force range. :data:`PAYLOAD` matches the
payload and actuators of ``models/stewart.xml`` (``tests/test_dynamics.py`` checks it against the
model and the twin's measured forces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2, body_rate_entries, euler_matrix_entries

F64 = NDArray[np.float64]

__all__ = ["PAYLOAD", "PayloadParams", "force_map", "leg_force_map", "mass_matrix_and_weight"]


@dataclass(frozen=True)
class PayloadParams:
    """Rigid payload on the platform, and the actuators' force range.

    Attributes
    ----------
    mass_kg : float
        Payload mass (kg).
    com_height_m : float
        Height of its centre of mass above the platform joint plane, on the centre line (m).
    inertia_kgm2 : tuple of 3 float
        Principal moments of inertia about the centre of mass, platform axes (kg m^2).
    leg_force_max_n : float
        Actuator force limit, either direction (N).
    """

    mass_kg: float = 2000.0
    com_height_m: float = 0.8
    inertia_kgm2: tuple[float, float, float] = (1473.33, 1626.67, 1766.67)
    leg_force_max_n: float = 30000.0

    def __post_init__(self) -> None:
        inertia = tuple(float(v) for v in self.inertia_kgm2)
        checks = (
            ("mass_kg", self.mass_kg > 0.0, "> 0"),
            ("com_height_m", abs(self.com_height_m) < 10.0, "(-10, 10) m"),
            ("inertia_kgm2", len(inertia) == 3 and min(inertia) > 0.0, "3 values > 0"),
            ("leg_force_max_n", self.leg_force_max_n > 0.0, "> 0"),
        )
        for name, ok, allowed in checks:
            if not ok or not np.all(np.isfinite(np.asarray(getattr(self, name), dtype=float))):
                raise ValueError(f"PayloadParams.{name}: {getattr(self, name)!r} not {allowed}")
        object.__setattr__(self, "inertia_kgm2", inertia)

    @cached_property
    def kernel_args(self) -> tuple[float, float, NDArray[np.float64], float]:
        """The payload as the compiled dynamics (:func:`force_map`) take it: mass (kg), centre
        of mass height (m), principal inertia (3,) (kg m^2), gravity (m/s^2)."""
        inertia = np.array(self.inertia_kgm2, dtype=float)
        inertia.flags.writeable = False
        return float(self.mass_kg), float(self.com_height_m), inertia, GRAVITY_MPS2


PAYLOAD = PayloadParams()
"""The 2000 kg cab of ``models/stewart.xml`` on +-30 kN actuators."""


@njit(cache=True)
def _mass_and_weight(poses: F64, m: float, h: float, inertia: F64, g: float) -> tuple[F64, F64]:
    """:func:`mass_matrix_and_weight` of poses (K, 6), compiled.

    Per pose: ``R = T_L``, ``Jw`` the Euler-rate to body-rate map, ``D = d r_com / d euler``
    whose column j is ``w_j x R c`` (``c = -h e_z``, z down; ``w = R Jw`` the fixed-axis
    angular velocity per unit Euler rate), then ``M = [[m 1, m D], [m D^T, m D^T D +
    Jw^T I Jw]]`` and ``G = (0, 0, -m g, -m g D[2, :])``.
    """
    k_n = poses.shape[0]
    m_q = np.zeros((k_n, 6, 6))
    g_q = np.zeros((k_n, 6))
    rot = np.empty((3, 3))
    jw = np.zeros((3, 3))
    d = np.empty((3, 3))
    for k in range(k_n):
        phi, th, psi = poses[k, 3], poses[k, 4], poses[k, 5]
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
        e = euler_matrix_entries(cf, sf, ct, st, math.cos(psi), math.sin(psi))
        for i in range(3):
            for j in range(3):
                rot[i, j] = e[3 * i + j]
        jw[0, 0] = 1.0
        jw[0, 2], jw[1, 1], jw[1, 2], jw[2, 1], jw[2, 2] = body_rate_entries(cf, sf, ct, st)
        w = rot @ jw
        rc0, rc1, rc2 = -h * rot[0, 2], -h * rot[1, 2], -h * rot[2, 2]
        for j in range(3):
            d[0, j] = w[1, j] * rc2 - w[2, j] * rc1
            d[1, j] = w[2, j] * rc0 - w[0, j] * rc2
            d[2, j] = w[0, j] * rc1 - w[1, j] * rc0
        for i in range(3):
            m_q[k, i, i] = m
            for j in range(3):
                m_q[k, i, 3 + j] = m * d[i, j]
                m_q[k, 3 + j, i] = m * d[i, j]
        for i in range(3):
            for j in range(3):
                acc = 0.0
                rot_part = 0.0
                for a in range(3):
                    acc += d[a, i] * d[a, j]
                    rot_part += jw[a, i] * inertia[a] * jw[a, j]
                m_q[k, 3 + i, 3 + j] = m * acc + rot_part
        g_q[k, 2] = -m * g
        for j in range(3):
            g_q[k, 3 + j] = -m * g * d[2, j]
    return m_q, g_q


@njit(cache=True)
def force_map(poses: F64, jac: F64, m: float, h: float, inertia: F64, g: float) -> tuple[F64, F64]:
    """:func:`leg_force_map` of poses (K, 6) and Jacobians (K, 6, 6), compiled."""
    m_q, g_q = _mass_and_weight(poses, m, h, inertia, g)
    k_n = poses.shape[0]
    f_map = np.empty((k_n, 6, 6))
    f_static = np.empty((k_n, 6))
    lu = np.empty((6, 6))
    rhs = np.empty((6, 7))
    for k in range(k_n):
        lu[:, :] = jac[k].T
        rhs[:, :6] = m_q[k]
        rhs[:, 6] = g_q[k]
        _solve_in_place(lu, rhs)
        f_map[k] = rhs[:, :6]
        f_static[k] = rhs[:, 6]
    return f_map, f_static


@njit(cache=True)
def _solve_in_place(a: F64, b: F64) -> None:
    """``b <- a^-1 b`` by Gaussian elimination with partial pivoting (``a`` is overwritten):
    the 6 x 6 systems here are too small for a LAPACK call's overhead to pay."""
    n = a.shape[0]
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(a[r, c]) > abs(a[piv, c]):
                piv = r
        if a[piv, c] == 0.0:
            raise np.linalg.LinAlgError("leg_force_map: singular Jacobian")
        if piv != c:
            for j in range(n):
                a[c, j], a[piv, j] = a[piv, j], a[c, j]
            for j in range(b.shape[1]):
                b[c, j], b[piv, j] = b[piv, j], b[c, j]
        for r in range(c + 1, n):
            f = a[r, c] / a[c, c]
            for j in range(c, n):
                a[r, j] -= f * a[c, j]
            for j in range(b.shape[1]):
                b[r, j] -= f * b[c, j]
    for c in range(n - 1, -1, -1):
        for j in range(b.shape[1]):
            s = b[c, j]
            for r in range(c + 1, n):
                s -= a[c, r] * b[r, j]
            b[c, j] = s / a[c, c]


def _poses(pose: ArrayLike) -> tuple[F64, tuple[int, ...]]:
    """Poses (..., 6) as a contiguous (K, 6) array, and the batch shape."""
    q = np.asarray(pose, dtype=float)
    if q.shape[-1:] != (6,):
        raise ValueError(f"dynamics: poses must have shape (..., 6), got {q.shape}")
    return np.ascontiguousarray(q.reshape(-1, 6)), q.shape[:-1]


def mass_matrix_and_weight(pose: ArrayLike, payload: PayloadParams = PAYLOAD) -> tuple[F64, F64]:
    """Payload mass matrix ``M`` (..., 6, 6) and weight ``G = dV/dq`` (..., 6) in pose coordinates.

    Parameters
    ----------
    pose : array_like (..., 6)
        ``[x, y, z, roll, pitch, yaw]`` (m, rad), aircraft axes.
    payload : PayloadParams

    Returns
    -------
    m_q : ndarray (..., 6, 6)
        ``m Jr^T Jr + Jw^T I Jw`` (kg, kg m, kg m^2 blocks), ``Jr = [1, D]`` the CoM Jacobian
        (``D`` its part in the angles) and ``Jw`` the Euler-rate to body-rate map.
    g_q : ndarray (..., 6)
        Generalised weight (N, N m): the generalised force that holds the payload still.
    """
    q, batch = _poses(pose)
    m_q, g_q = _mass_and_weight(q, *payload.kernel_args)
    return m_q.reshape(batch + (6, 6)), g_q.reshape(batch + (6,))


def leg_force_map(
    pose: ArrayLike, jac: ArrayLike, payload: PayloadParams = PAYLOAD
) -> tuple[F64, F64]:
    """Leg forces as an affine map of the pose acceleration: ``f = F @ q_ddot + f0`` (N).

    Parameters
    ----------
    pose : array_like (..., 6)
        Pose (m, rad), aircraft axes.
    jac : array_like (..., 6, 6)
        :func:`~stewart_twin.platform.kinematics.pose_rate_jacobian` at ``pose``.
    payload : PayloadParams

    Returns
    -------
    f_map : ndarray (..., 6, 6)
        ``J^-T M`` (N per m/s^2 or per rad/s^2).
    f_static : ndarray (..., 6)
        ``J^-T G``: the forces that hold the payload still at ``pose`` (N).

    Raises
    ------
    numpy.linalg.LinAlgError
        If a Jacobian is singular.
    """
    q, batch = _poses(pose)
    j = np.ascontiguousarray(np.asarray(jac, dtype=float).reshape(-1, 6, 6))
    if j.shape[0] != q.shape[0]:
        raise ValueError(f"leg_force_map: {q.shape[0]} poses but {j.shape[0]} Jacobians")
    f_map, f_static = force_map(q, j, *payload.kernel_args)
    return f_map.reshape(batch + (6, 6)), f_static.reshape(batch + (6,))
