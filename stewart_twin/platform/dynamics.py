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

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2, body_rate_matrix, euler_to_matrix

F64 = NDArray[np.float64]

__all__ = ["PAYLOAD", "PayloadParams", "leg_force_map", "mass_matrix_and_weight"]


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


PAYLOAD = PayloadParams()
"""The 2000 kg cab of ``models/stewart.xml`` on +-30 kN actuators."""


def _com_jacobian(rot: F64, rate_map: F64, height_m: float) -> F64:
    """``d r_com / d euler`` (..., 3, 3): the CoM at ``R c`` (``c = -h e_z``, z down) moves with
    the fixed-axis angular velocity ``R E euler_dot`` as ``omega x R c``, column by column."""
    w = rot @ rate_map
    r_c = -height_m * rot[..., :, 2, None]
    d = np.empty_like(w)
    d[..., 0, :] = w[..., 1, :] * r_c[..., 2, :] - w[..., 2, :] * r_c[..., 1, :]
    d[..., 1, :] = w[..., 2, :] * r_c[..., 0, :] - w[..., 0, :] * r_c[..., 2, :]
    d[..., 2, :] = w[..., 0, :] * r_c[..., 1, :] - w[..., 1, :] * r_c[..., 0, :]
    return d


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
    q = np.asarray(pose, dtype=float)
    e = q[..., 3:]
    m = payload.mass_kg
    jw = body_rate_matrix(e)
    d = _com_jacobian(euler_to_matrix(e), jw, payload.com_height_m)
    d_t = np.swapaxes(d, -1, -2)
    inertia = np.asarray(payload.inertia_kgm2)
    m_q = np.zeros(q.shape[:-1] + (6, 6))
    for i in range(3):
        m_q[..., i, i] = m
    m_q[..., :3, 3:] = m * d
    m_q[..., 3:, :3] = m * d_t
    m_q[..., 3:, 3:] = m * (d_t @ d) + np.swapaxes(jw, -1, -2) @ (inertia[:, None] * jw)
    # V = -m g z_com (z down): G = -m g d z_com / dq
    g_q = np.zeros(q.shape[:-1] + (6,))
    g_q[..., 2] = -m * GRAVITY_MPS2
    g_q[..., 3:] = -m * GRAVITY_MPS2 * d[..., 2, :]
    return m_q, g_q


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
    """
    m_q, g_q = mass_matrix_and_weight(pose, payload)
    jt = np.swapaxes(np.asarray(jac, dtype=float), -1, -2)
    sol = np.linalg.solve(jt, np.concatenate([m_q, g_q[..., None]], axis=-1))
    return sol[..., :6], sol[..., 6]
