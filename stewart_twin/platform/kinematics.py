"""Stewart platform kinematics (seed paper Section 3.1, eqs 10-15, Table 3).

Geometry
--------
Joint coordinates are in the MuJoCo world frame (x forward, y left, z up), the base joints in
the plane z = 0, the platform joints in the platform frame (same axes, origin at the centre of
the platform joint plane). Table 3 of the seed text is garbled; read literally (b_i <-> q_i) no
height puts all six legs inside the 1.3-1.9 m stroke. :data:`GEOMETRY` is the consistent
reading: the base set as printed (radius 1.251 m, pairs at 90/210/330 deg +-14 deg) and the
platform set mirrored in y (with ``q2 = [-0.9, -0.277]`` restored to symmetry), paired with
b1..b6 in order. It gives six equal 1.600 m legs at a neutral height of about 1.4424 m, a
well-conditioned Jacobian (condition about 3) and about 0.42 m minimum clearance between legs.
``tests/test_kinematics.py`` re-derives these facts.

Pose
----
``pose = [x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad]`` in the aircraft convention of
:mod:`stewart_twin.core.frames` (x forward, y right, z down), relative to the neutral pose (all
legs at
mid-stroke), Z-Y-X Euler angles (eq 1). In world axes the platform frame is at
``t_w = (0, 0, h0) + FLIP @ pose[:3]`` with orientation ``R_w = FLIP @ T_L(euler) @ FLIP``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from stewart_twin.core.errors import ConvergenceError
from stewart_twin.core.frames import (
    FLIP,
    euler_matrix_entries,
    euler_trig,
    flip_conjugate_entries,
)
from stewart_twin.core.limits import DOF_NAMES, TABLE4, WorkspaceLimits

F64 = NDArray[np.float64]

__all__ = [
    "GEOMETRY",
    "StewartGeometry",
    "WorkspaceCheck",
    "check_workspace",
    "forward_kinematics",
    "inverse_jacobian",
    "leg_lengths",
    "leg_vectors",
    "pose_leg_lengths",
    "pose_rate_jacobian",
    "lengths_and_jacobian",
    "pose_to_world",
    "single_axis_reach",
]


@dataclass(frozen=True, eq=False)  # identity eq/hash: usable as a cache key despite arrays
class StewartGeometry:
    """Joint geometry and rod stroke of a 6-UPS platform.

    Attributes
    ----------
    base_joints_m : ndarray (6, 3)
        Base joints b_i in the world frame (x fwd, y left, z up), all with z = 0 (m).
    platform_joints_m : ndarray (6, 3)
        Platform joints q_i^P in the platform frame (same axes), z = 0 (m).
    rod_min_m, rod_max_m : float
        Leg (joint-to-joint) length stroke (m), eq 15.
    """

    base_joints_m: F64 = field(
        default_factory=lambda: np.array(
            [
                [0.302, 1.214, 0.0],
                [-0.302, 1.214, 0.0],
                [-1.202, -0.346, 0.0],
                [-0.901, -0.869, 0.0],
                [0.901, -0.869, 0.0],
                [1.202, -0.346, 0.0],
            ]
        )
    )
    platform_joints_m: F64 = field(
        default_factory=lambda: np.array(
            [
                [0.69, 0.641, 0.0],
                [-0.69, 0.641, 0.0],
                [-0.9, 0.277, 0.0],
                [-0.21, -0.918, 0.0],
                [0.21, -0.918, 0.0],
                [0.9, 0.277, 0.0],
            ]
        )
    )
    rod_min_m: float = 1.3
    rod_max_m: float = 1.9

    def __post_init__(self) -> None:
        for name in ("base_joints_m", "platform_joints_m"):
            a = np.array(getattr(self, name), dtype=float)
            if a.shape != (6, 3) or not np.all(np.isfinite(a)):
                raise ValueError(f"StewartGeometry.{name} must be a finite (6, 3) array, got {a!r}")
            if np.any(np.abs(a[:, 2]) > 1e-12):
                raise ValueError(f"StewartGeometry.{name}: joints must lie in the plane z = 0")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        lo, hi = float(self.rod_min_m), float(self.rod_max_m)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(
                f"StewartGeometry: need 0 < rod_min_m < rod_max_m (finite), got {lo}, {hi}"
            )
        object.__setattr__(self, "rod_min_m", lo)
        object.__setattr__(self, "rod_max_m", hi)
        # Mid-stroke must be reachable by a pure vertical lift of the neutral platform.
        d2 = np.sum((self.platform_joints_m - self.base_joints_m)[:, :2] ** 2, axis=1)
        if np.any(d2 >= self.rod_mid_m**2):
            raise ValueError(
                "StewartGeometry: some leg is longer than mid-stroke with the platform at z = 0; "
                "no neutral height exists"
            )

    @property
    def rod_mid_m(self) -> float:
        """Mid-stroke leg length (m)."""
        return 0.5 * (self.rod_min_m + self.rod_max_m)

    @cached_property
    def neutral_height_m(self) -> float:
        """Height (m) of the platform joint plane above the base at neutral.

        Root of ``mean_i l_i(h) = rod_mid_m`` for a level, centred platform (Brent's method). For
        :data:`GEOMETRY` every leg is then within 0.1 mm of mid-stroke.
        """
        d2 = np.sum((self.platform_joints_m - self.base_joints_m)[:, :2] ** 2, axis=1)

        def f(h: float) -> float:
            return float(np.mean(np.sqrt(d2 + h * h)) - self.rod_mid_m)

        return float(brentq(f, 0.0, self.rod_mid_m, xtol=1e-15, rtol=1e-15, maxiter=200))

    @cached_property
    def ik_args(self) -> tuple[F64, F64, float]:
        """The geometry as the compiled IK takes it (:func:`pose_leg_lengths`):
        ``base_joints_m``, ``platform_joints_m``, ``neutral_height_m``."""
        return (self.base_joints_m, self.platform_joints_m, self.neutral_height_m)

    @cached_property
    def neutral_leg_lengths_m(self) -> F64:
        """Leg lengths (6,) at the neutral pose (m)."""
        out = leg_lengths(np.zeros(6), self)
        out.setflags(write=False)
        return out


GEOMETRY = StewartGeometry()
"""The chosen reading of Table 3 (mirrored platform set, paired b1..b6 in order)."""


_SIGN = np.diag(FLIP).copy()  # FLIP as a sign vector (it is diagonal)


def pose_to_world(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> tuple[F64, F64]:
    """Platform frame position and orientation in the world frame.

    Parameters
    ----------
    pose : array_like (..., 6)
        Aircraft-convention pose relative to neutral (m, rad).
    geom : StewartGeometry

    Returns
    -------
    t_world : ndarray (..., 3)
        Platform frame origin in world (m), ``(0, 0, h0) + FLIP @ pose[:3]``.
    r_world : ndarray (..., 3, 3)
        Rotation platform -> world, ``R_w = FLIP T_L FLIP``.
    """
    p = np.asarray(pose, dtype=float)
    t = p[..., :3] * _SIGN
    t[..., 2] += geom.neutral_height_m
    entries = flip_conjugate_entries(euler_matrix_entries(*euler_trig(p[..., 3:])))
    return t, np.stack(entries, axis=-1).reshape(p.shape[:-1] + (3, 3))


def _cross(a: F64, b: F64) -> F64:
    """Row-wise cross product of (..., 3) arrays (faster than np.cross for small arrays)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


@njit(cache=True)
def _ik(poses: F64, base: F64, plat: F64, h0: float, with_jac: bool) -> tuple[F64, F64, F64, F64]:
    """Inverse kinematics of poses (K, 6): the one implementation, compiled.

    Returns world leg vectors ``L_i = t + R q_i - b_i`` (K, 6, 3), rotated platform joints
    ``R q_i`` (K, 6, 3), leg lengths (K, 6) and, if ``with_jac``, ``d l / d pose`` (K, 6, 6)
    (else an empty (K, 0, 0) array). ``t = (x, -y, h0 - z)``, ``R = FLIP T_L FLIP``; the
    Jacobian's rows are ``[n^T FLIP, ((R q_i) x n)^T FLIP E]`` with ``E`` the map of Euler
    rates to angular velocity in fixed axes (``omega = phi_dot R e_x + theta_dot Rz e_y +
    psi_dot e_z``).
    """
    k_n = poses.shape[0]
    legs = np.empty((k_n, 6, 3))
    rq = np.empty((k_n, 6, 3))
    lengths = np.empty((k_n, 6))
    jac = np.empty((k_n, 6, 6)) if with_jac else np.empty((k_n, 0, 0))
    for k in range(k_n):
        x, y, z, phi, th, psi = poses[k]
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th)
        cp, sp = math.cos(psi), math.sin(psi)
        m = flip_conjugate_entries(euler_matrix_entries(cf, sf, ct, st, cp, sp))  # R_w
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = m
        tx, ty, tz = x, -y, -z + h0
        # E with its rows flipped (world omega from aircraft Euler rates)
        e00, e01 = ct * cp, -sp
        e10, e11 = -(ct * sp), -cp
        e20 = st
        for i in range(6):
            qx, qy, qz = plat[i, 0], plat[i, 1], plat[i, 2]
            ax = qx * r00 + qy * r01 + qz * r02
            ay = qx * r10 + qy * r11 + qz * r12
            az = qx * r20 + qy * r21 + qz * r22
            rq[k, i, 0], rq[k, i, 1], rq[k, i, 2] = ax, ay, az
            lx = ax + tx - base[i, 0]
            ly = ay + ty - base[i, 1]
            lz = az + tz - base[i, 2]
            legs[k, i, 0], legs[k, i, 1], legs[k, i, 2] = lx, ly, lz
            ln = math.sqrt(lx * lx + ly * ly + lz * lz)
            lengths[k, i] = ln
            if with_jac:
                nx, ny, nz = lx / ln, ly / ln, lz / ln
                cx = ay * nz - az * ny
                cy = az * nx - ax * nz
                cz = ax * ny - ay * nx
                jac[k, i, 0], jac[k, i, 1], jac[k, i, 2] = nx, -ny, -nz
                jac[k, i, 3] = cx * e00 + cy * e10 + cz * e20
                jac[k, i, 4] = cx * e01 + cy * e11
                jac[k, i, 5] = -cz
    return legs, rq, lengths, jac


@njit(cache=True)
def pose_leg_lengths(pose: F64, base: F64, plat: F64, h0: float) -> F64:
    """Leg lengths (6,) (m) of one pose (6,) inside compiled code: :func:`_ik`'s bits, given the
    geometry's :attr:`StewartGeometry.ik_args`."""
    return _ik(np.ascontiguousarray(pose).reshape(1, 6), base, plat, h0, False)[2][0]


@njit(cache=True)
def poses_lengths_and_jacobian(poses: F64, base: F64, plat: F64, h0: float) -> tuple[F64, F64]:
    """Leg lengths (K, 6) (m) and ``d l / d pose`` (K, 6, 6) of poses (K, 6) inside compiled
    code: :func:`_ik`'s bits, given the geometry's :attr:`StewartGeometry.ik_args`."""
    _legs_, _rq, lengths, jac = _ik(poses, base, plat, h0, True)
    return lengths, jac


def _ik_of(pose: ArrayLike, geom: StewartGeometry, with_jac: bool) -> tuple[F64, ...]:
    """:func:`_ik` of poses (..., 6), its outputs shaped (..., 6, ...)."""
    p = np.asarray(pose, dtype=float)
    if p.shape[-1:] != (6,):
        raise ValueError(f"kinematics: poses must have shape (..., 6), got {p.shape}")
    batch = p.shape[:-1]
    out = _ik(np.ascontiguousarray(p.reshape(-1, 6)), *geom.ik_args, with_jac)
    legs, rq, lengths, jac = out
    return (
        legs.reshape(batch + (6, 3)),
        rq.reshape(batch + (6, 3)),
        lengths.reshape(batch + (6,)),
        jac.reshape(batch + jac.shape[1:]),
    )


def _legs(pose: ArrayLike, geom: StewartGeometry) -> tuple[F64, F64]:
    """World leg vectors (..., 6, 3) and rotated platform joints R q_i (..., 6, 3)."""
    legs, rq, _l, _j = _ik_of(pose, geom, False)
    return legs, rq


def leg_vectors(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> F64:
    """Leg vectors ``L_i = t + R q_i - b_i`` (eqs 10-12) in world (m), shape (..., 6, 3)."""
    return _legs(pose, geom)[0]


def leg_lengths(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> F64:
    """Inverse kinematics: leg lengths (m) for pose(s) of shape (..., 6) -> (..., 6).

    One compiled kernel serves one pose and batches, so a pose gives the same bits alone and
    inside a batch; one pose takes :func:`pose_leg_lengths` (without the batch reshapes).
    """
    p = np.asarray(pose, dtype=float)
    if p.shape == (6,):
        return pose_leg_lengths(p, *geom.ik_args)
    return _ik_of(p, geom, False)[2]


def inverse_jacobian(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> F64:
    """Eq 14: leg rates from the platform's twist, ``l_dot = J^-1 [v; omega]``.

    ``v`` is the velocity of the platform frame origin and ``omega`` the angular velocity, both
    expressed in the **MuJoCo world frame** (x fwd, y left, z up). Row i is
    ``[n_i^T, ((R q_i) x n_i)^T]``. (To use aircraft-axis twists, right-multiply by
    ``blockdiag(FLIP, FLIP)``.)

    Parameters
    ----------
    pose : array_like (..., 6)

    Returns
    -------
    ndarray (..., 6, 6)
    """
    legs, rq = _legs(pose, geom)
    n = legs / np.sqrt(np.sum(legs * legs, axis=-1, keepdims=True))
    return np.concatenate([n, _cross(rq, n)], axis=-1)


def pose_rate_jacobian(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> F64:
    """``d l / d pose``: leg rates (m/s) from pose rates (aircraft convention, Euler rates).

    ``l_dot = J_p @ pose_dot`` with ``pose_dot = [x_dot, y_dot, z_dot, phi_dot, theta_dot,
    psi_dot]`` (m/s, rad/s). Vectorised: pose (..., 6) -> (..., 6, 6).
    """
    return lengths_and_jacobian(pose, geom)[1]


def lengths_and_jacobian(pose: ArrayLike, geom: StewartGeometry = GEOMETRY) -> tuple[F64, F64]:
    """Leg lengths (..., 6) (m) and :func:`pose_rate_jacobian` (..., 6, 6) from one IK pass.

    The lengths have the bits of :func:`leg_lengths`.
    """
    _legs_, _rq, lengths, jac = _ik_of(pose, geom, True)
    return lengths, jac


def forward_kinematics(
    lengths_m: ArrayLike,
    guess: ArrayLike | None = None,
    geom: StewartGeometry = GEOMETRY,
    tol: float = 1e-12,
    max_iter: int = 50,
    chord_iter: int = 0,
) -> F64:
    """Pose (6,) whose leg lengths equal ``lengths_m``, by Newton iteration on IK.

    Parameters
    ----------
    lengths_m : array_like (6,)
        Leg lengths (m).
    guess : array_like (6,), optional
        Starting pose (default neutral).
    tol : float
        Convergence threshold on the max leg-length residual (m) and on the Newton step.
    max_iter : int
    chord_iter : int
        First try up to this many chord-Newton steps (Jacobian fixed at ``guess``): for lengths
        within a few mm of ``IK(guess)`` they converge in 2-3 steps at a third of the cost;
        if they do not reach ``tol``, full Newton starts again from ``guess``.

    Raises
    ------
    ConvergenceError
        If the iteration does not reach ``tol`` in ``max_iter`` steps, the Jacobian is
        singular, or the result is not finite.
    """
    target = np.asarray(lengths_m, dtype=float)
    if target.shape != (6,) or not np.all(np.isfinite(target)):
        raise ValueError(f"forward_kinematics: lengths_m must be 6 finite numbers, got {target!r}")
    x = np.zeros(6) if guess is None else np.array(guess, dtype=float)
    if x.shape != (6,) or not np.all(np.isfinite(x)):
        raise ValueError(f"forward_kinematics: guess must be 6 finite numbers, got {x!r}")
    if chord_iter > 0:
        chord = _chord_newton(target, x, geom, tol, chord_iter)
        if chord is not None:
            return chord
    res = np.inf
    for _ in range(max_iter):
        r = leg_lengths(x, geom) - target
        res = float(np.max(np.abs(r)))
        if res <= tol:
            return x
        try:
            dx = np.linalg.solve(pose_rate_jacobian(x, geom), r)
        except np.linalg.LinAlgError as exc:
            raise ConvergenceError(
                f"forward_kinematics: singular Jacobian at pose {x!r} (residual {res:.3e} m)"
            ) from exc
        x = x - dx
        if not np.all(np.isfinite(x)):
            break
        if float(np.max(np.abs(dx))) <= tol * 1e-3:
            r = leg_lengths(x, geom) - target
            res = float(np.max(np.abs(r)))
            if res <= max(tol, 1e-13):
                return x
    raise ConvergenceError(
        f"forward_kinematics: no convergence in {max_iter} iterations for lengths "
        f"{np.array2string(target, precision=4)} m (last residual {res:.3e} m, tol {tol:.1e} m); "
        "the lengths may be outside the assembly space or the guess too far"
    )


def _chord_newton(
    target: F64, guess: F64, geom: StewartGeometry, tol: float, n_iter: int
) -> F64 | None:
    """Chord-Newton iteration for :func:`forward_kinematics`; ``None`` if not converged."""
    x = guess
    try:
        jac = pose_rate_jacobian(x, geom)
        for _ in range(n_iter):
            r = leg_lengths(x, geom) - target
            if float(np.abs(r).max()) <= tol:
                if not bool(np.isfinite(x).all()):
                    raise ConvergenceError("forward_kinematics: chord iteration diverged")
                return x
            x = x - np.linalg.solve(jac, r)
    except np.linalg.LinAlgError:
        return None
    return None


@dataclass(frozen=True)
class WorkspaceCheck:
    """Result of :func:`check_workspace`.

    Attributes
    ----------
    ok : bool
        No rod and no Table-4 violation.
    leg_lengths_m : ndarray (6,)
    rod_violations : ndarray (6,) of bool
        Leg outside ``[rod_min + margin, rod_max - margin]``.
    table4_violations : ndarray (6,) of bool
        DOF outside the Table-4 displacement box.
    """

    ok: bool
    leg_lengths_m: F64
    rod_violations: NDArray[np.bool_]
    table4_violations: NDArray[np.bool_]


def check_workspace(
    pose: ArrayLike,
    geom: StewartGeometry = GEOMETRY,
    limits: WorkspaceLimits = TABLE4,
    rod_margin_m: float = 0.0,
) -> WorkspaceCheck:
    """Check one pose (6,) against the rod stroke (eq 15) and Table 4 displacements."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        raise ValueError(f"check_workspace: pose must be 6 finite numbers, got {p!r}")
    if not (0.0 <= rod_margin_m < 0.5 * (geom.rod_max_m - geom.rod_min_m)):
        raise ValueError(
            f"check_workspace: rod_margin_m must be in [0, half stroke), got {rod_margin_m}"
        )
    ll = leg_lengths(p, geom)
    rod = (ll < geom.rod_min_m + rod_margin_m) | (ll > geom.rod_max_m - rod_margin_m)
    t4 = (p < limits.pos_min) | (p > limits.pos_max)
    return WorkspaceCheck(bool(not rod.any() and not t4.any()), ll, rod, t4)


def single_axis_reach(
    geom: StewartGeometry = GEOMETRY, rod_margin_m: float = 0.0
) -> dict[str, tuple[float, float]]:
    """Excursion reachable from neutral along each DOF alone within the rod limits.

    For each DOF of :data:`~stewart_twin.core.limits.DOF_NAMES` the first crossing of a rod limit
    (minus ``rod_margin_m``) along the negative and positive axis, found by a scan of 1 mm /
    1 mrad steps and bisection to 1e-10. Units m (translations) and rad (rotations).
    """
    lo, hi = geom.rod_min_m + rod_margin_m, geom.rod_max_m - rod_margin_m

    def inside(axis: int, s: float) -> bool:
        p = np.zeros(6)
        p[axis] = s
        ll = leg_lengths(p, geom)
        return bool(np.all((ll >= lo) & (ll <= hi)))

    out: dict[str, tuple[float, float]] = {}
    for axis, name in enumerate(DOF_NAMES):
        ends = []
        for sign in (-1.0, 1.0):
            step, s = 1e-3, 0.0
            while inside(axis, s + sign * step):
                s += sign * step
                if abs(s) > 3.0:
                    raise ConvergenceError(f"single_axis_reach: {name} unbounded")
            a, b = s, s + sign * step
            while abs(b - a) > 1e-10:
                mid = 0.5 * (a + b)
                a, b = (mid, b) if inside(axis, mid) else (a, mid)
            ends.append(a)
        out[name] = (ends[0], ends[1])
    return out
