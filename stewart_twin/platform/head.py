"""Motion of the pilot's head on a platform that follows a pose-command trajectory exactly.

Rigid-body kinematics, no dynamics: the "ideal platform" the MuJoCo twin is compared with, the
tuner's fast path, and the sampling of any command trajectory as the closed loop sees it.

Sampling (:func:`loop_samples`): washout step ``k`` returns the pose for ``t_k + dt``, and the
loop reads the head at ``t_k``, before command ``k`` acts, so head sample ``k`` is the state
commanded by row ``k - 1``; sample 0 is the parked platform (neutral, at rest).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.constants import HEAD_OFFSET_AIRCRAFT_M
from stewart_twin.core.frames import GRAVITY_MPS2, body_rate_matrix, euler_to_matrix

F64 = NDArray[np.float64]

_G_FIXED = np.array([0.0, 0.0, GRAVITY_MPS2])


def loop_samples(*rows: ArrayLike) -> tuple[F64, ...]:
    """Command rows as the loop samples them: sample ``k`` is row ``k - 1``, sample 0 is zero.

    Parameters
    ----------
    *rows : array_like (N, m)
        Command trajectories, row ``k`` returned by washout step ``k`` (e.g. pose, vel, acc).

    Returns
    -------
    tuple of ndarray (N, m)
        The same trajectories delayed by one sample, the first sample zero (parked at rest).
    """
    out = []
    for r in rows:
        a = np.asarray(r, dtype=float)
        out.append(np.vstack([np.zeros((1,) + a.shape[1:]), a[:-1]]))
    return tuple(out)


def _second_difference(x: F64, dt_s: float) -> F64:
    """Central second difference along axis 0 (units / s^2); the two end samples get zero."""
    d2 = np.zeros_like(x)
    if x.shape[0] > 2:
        d2[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (dt_s * dt_s)
    return d2


def head_motion(
    pose: ArrayLike,
    vel: ArrayLike | None,
    acc: ArrayLike | None,
    dt_s: float,
    head_offset_m: ArrayLike = HEAD_OFFSET_AIRCRAFT_M,
) -> tuple[F64, F64]:
    """Specific force and body rates at the head, sampled like the closed loop.

    The command rows are delayed by :func:`loop_samples`; then the head position is
    ``pose[:3] + R(euler) r_head`` (aircraft axes, z down, relative to neutral), its specific
    force ``f = R^T (a_head - (0, 0, g))`` (``(0, 0, -g)`` at rest) and its body rates
    ``T_S^-1(euler) euler_dot``. The lever arm's acceleration is always the second difference
    of ``R r_head``; the platform's own acceleration and Euler rates are the commanded ``acc``
    and ``vel`` when given, else the second (first) difference of the pose.

    Parameters
    ----------
    pose : array_like (N, 6)
        Pose commands relative to neutral (m, rad), aircraft convention; row ``k`` returned by
        washout step ``k`` (the pose for ``t_k + dt_s``).
    vel, acc : array_like (N, 6) or None
        Their first and second time derivatives (m/s, rad/s; m/s^2, rad/s^2), or None.
    dt_s : float
        Sample period (s).
    head_offset_m : array_like (3,)
        Head position in the platform frame, aircraft axes (m).

    Returns
    -------
    f_mps2, omega_rad_s : ndarray (N, 3)
        Head specific force (m/s^2) and body rates (rad/s), aircraft axes.
    """
    (p,) = loop_samples(pose)
    r = euler_to_matrix(p[:, 3:])
    lever = r @ np.asarray(head_offset_m, dtype=float)
    if acc is None:
        a_head = _second_difference(p[:, :3] + lever, dt_s)
    else:
        (a,) = loop_samples(acc)
        a_head = a[:, :3] + _second_difference(lever, dt_s)
    if vel is None:
        euler_dot = np.gradient(p[:, 3:], dt_s, axis=0) if p.shape[0] > 1 else np.zeros((1, 3))
    else:
        (v,) = loop_samples(vel)
        euler_dot = v[:, 3:]
    f = np.einsum("kji,kj->ki", r, a_head - _G_FIXED)
    omega = np.einsum("kij,kj->ki", body_rate_matrix(p[:, 3:]), euler_dot)
    return f, omega
