"""Classical (filter-based) washout: the full Figure 3 structure of the seed paper (eqs 1-9).

Signal flow per :meth:`ClassicalWashout.step` (aircraft convention: x fwd, y right, z down)
-----------------------------------------------------------------------------------------
1. **Scaling and limiting** (body axes). The specific-force *deviation* from level 1 g,
   ``df = f - (0, 0, -g)``, is scaled and clipped per axis; the scaled force is
   ``f_s = (0, 0, -g) + clip(scale * df, -limit, +limit)``. Scaling the deviation (not the whole
   vector) keeps trimmed 1 g flight at exactly 1 g whatever the heave scale. Body rates are
   scaled and clipped the same way.
2. **Coordinate transforms** using the **platform's own** Euler angles ``beta_S`` (the previous
   command), as in the classical Reid & Nahon structure: ``a_I = T_L(beta_S) f_s + (0, 0, g)``
   (eq 1; adding ``g`` removes gravity from the heave channel *before* filtering, so 1 g gives
   ``a_I = 0``) and Euler rates ``T_S(beta_S) omega_s`` (eq 4). The aircraft attitude never
   enters (a :class:`CueSample` does not even carry it): T_S is evaluated at the platform's
   ``|theta| <= 22 deg``, far from its singularity, so an aircraft looping through +-90 deg
   pitch produces nothing singular here.
3. **Translational high-pass** (eq 5), third order, followed by double integration. Because
   ``H(s) / s^2 = k s / ((s + w_m)(s^2 + 2 zeta w s + w^2))`` is proper, the filter and both
   integrators are realised as one 3-state system whose outputs are displacement, velocity and
   (exactly) the high-passed acceleration — no drifting free integrators.
4. **Rotational high-pass** (eq 6), second order, followed by single integration, realised as
   one 2-state system with outputs angle and (high-passed) Euler rate.
5. **Tilt coordination** (eqs 7-9): the tilt the sustained force asks for,
   ``theta_t = asin(f_sx / g)`` and ``phi_t = -asin(f_sy / (g cos theta_t))``, is low-passed by
   eq 7 (state = tilt angle and tilt rate) and the tilt **rate** is limited to the Table 1
   rotational thresholds (3.0 deg/s pitch, 3.6 deg/s roll), so tilt is not felt as rotation.
   Eqs 8-9 are the small-angle form of the asin: the asin makes the tilted gravity vector
   reproduce ``f_sx`` exactly (``g sin theta = f_sx``); for the default limits (tilt <= 15 deg)
   the two differ by < 1.2 %. The low-pass commutes with the constant ``1/g`` of eqs 8-9, so
   applying eq 7 to the tilt angle instead of to ``f`` is the same linear filter; the rate limit
   acts on the filter's own rate state: after each exact step the rate is clipped to the
   threshold and its change to ``tilt_acc_limit * dt`` (so engaging the limit does not step
   the rate); when a clip binds, the angle advances by the trapezoid of the limited rates, and
   the angle increment is clipped to ``rate_limit * dt`` so the threshold is never exceeded.
6. **Final limiter**: pose = high-pass angles + tilt, and every DOF passes a smooth limiter
   (identity up to ``limiter_knee`` of the Table 4 bound, then a tanh knee that approaches the
   bound asymptotically), so the command never leaves Table 4 and stays C1 (no velocity step).
   Velocity and acceleration are passed through the limiter by the chain rule.

Every linear filter is discretised exactly (zero-order hold) by
:meth:`stewart_twin.perception.vestibular.StateSpace.discretize`, the project's one discretisation
code path. :attr:`ClassicalWashout.filters` exposes the continuous and discrete systems so their
frequency responses can be tested against eqs 5-7.

Batch path: :meth:`ClassicalWashout.commands` computes a whole record's commands with the same
kernels as :meth:`~ClassicalWashout.step` (:func:`scale_inputs`, :func:`inertial_acceleration`,
:func:`tilt_targets`, the rotational/tilt recursion with :func:`limit_tilt`,
:func:`soft_limit`): only the rotational and tilt channels, whose attitude feeds back into
``T_S`` and ``T_L``, run sample by sample; the translational filters run over the whole record
(``lfilter``), equal to the step loop up to rounding.

Timing: ``step(sample)`` holds the sample over ``[t, t + dt)`` and returns the pose the platform
should have at ``t + dt`` (causal, no extra sample of delay). Translational accelerations are
exact filter outputs; angular accelerations are the backward difference of the angular rate
over one period (the rotational high-pass output rate has a direct feed-through, so its exact
derivative does not exist for a step in body rate).

Start: :meth:`ClassicalWashout.reset` adapts the high-pass filters to the first sample and starts
the tilt at zero, so the first command is always the neutral pose (the platform is parked there);
a sustained surge/sway force in the first sample (trim pitch) is then tilted in at no more than
the threshold rate.

Coupling through ``T_L(beta_S)``: when the cab is tilted (by tilt coordination or by the
rotational high-pass) the transform asks the translational channel for the inertial acceleration
that keeps the cab's specific force equal to the aircraft's, e.g. a roll-rate pulse also moves
the platform sideways to cancel the false lateral force of the roll angle. That is the intent of
the classical structure, not cross-talk.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal
from numba import njit
from numba.extending import register_jitable
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2, euler_matrix_entries, euler_rates
from stewart_twin.core.limits import TABLE4, WorkspaceLimits
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import TABLE1, DiscreteStateSpace, StateSpace
from stewart_twin.washout.base import PoseCommand

F64 = NDArray[np.float64]

_F_1G = np.array([0.0, 0.0, -GRAVITY_MPS2])
_TRANS = ("x", "y", "z")
_ROT = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class ClassicalParams:
    """Every parameter of the classical washout (eqs 5-9, scaling, limiting), per axis.

    All fields are flat scalars, so a tuner can ``dataclasses.replace(p, lp_tilt_zeta_x=0.9)``
    and parameter sets round-trip through :meth:`to_dict` / :meth:`from_dict` (TOML/JSON).

    Sources. The filter structure and the starting values are those of the classical algorithm
    of Reid & Nahon (1985, UTIAS Report 296; Nahon & Reid 1990, J. Guidance 13(2)), as commonly
    reproduced: critically damped filters (``zeta = 1``), a translational second-order break of
    2.5 rad/s in surge and sway, a tilt low-pass of 5 rad/s, rotational breaks near 1 rad/s and
    high-pass gains 0.4-0.6. Taken as-is: all ``zeta = 1``; ``hp_trans_omega_{x,y} = 2.5``;
    ``lp_tilt_omega = 5``; ``hp_rot_omega_{pitch,yaw} = 1``. Chosen here (not from the
    literature) for *this* platform, whose rod stroke binds at about +-0.55 m surge,
    +0.33/-0.34 m heave and +-21 deg roll/pitch (tighter than Table 4): heave break 4 rad/s,
    first-order breaks ``w_m`` of 0.5 rad/s (surge, sway) and 1 rad/s (heave), the high-pass
    gains, and the input limits (surge deviation 2.5 m/s^2 -> at most 14.8 deg pitch tilt,
    sway 1.5 m/s^2 -> 8.8 deg roll tilt, heave 10 m/s^2; body rates 0.8/0.35/0.35 rad/s).
    ``tilt_rate_limit_*`` default to the Table 1 thresholds (3.6 deg/s roll, 3.0 deg/s pitch)
    as the seed paper prescribes.

    Attributes
    ----------
    f_scale_{x,y,z} : float
        Scale on the specific-force deviation from 1 g (dimensionless, >= 0).
    f_limit_{x,y,z}_mps2 : float
        Clip of the scaled deviation (m/s^2, > 0).
    omega_scale_{roll,pitch,yaw} : float
        Scale on the body rates (>= 0).
    omega_limit_{roll,pitch,yaw}_rad_s : float
        Clip of the scaled body rates (rad/s, > 0).
    hp_trans_gain_{x,y,z} : float
        ``k_ha`` of eq 5 (>= 0).
    hp_trans_zeta_{x,y,z} : float
        ``zeta_ha`` of eq 5 (> 0).
    hp_trans_omega_{x,y,z}_rad_s : float
        ``omega_ha`` of eq 5 (rad/s, > 0).
    hp_trans_omega_m_{x,y,z}_rad_s : float
        ``omega_m`` of eq 5 (rad/s, > 0).
    hp_rot_gain_{roll,pitch,yaw} : float
        ``k_hw`` of eq 6 (>= 0).
    hp_rot_zeta_{roll,pitch,yaw} : float
        ``zeta_hw`` of eq 6 (> 0).
    hp_rot_omega_{roll,pitch,yaw}_rad_s : float
        ``omega_hw`` of eq 6 (rad/s, > 0).
    lp_tilt_zeta_{x,y} : float
        ``zeta_la`` of eq 7 (> 0); x feeds pitch tilt (eq 8), y feeds roll tilt (eq 9).
    lp_tilt_omega_{x,y}_rad_s : float
        ``omega_la`` of eq 7 (rad/s, > 0).
    tilt_rate_limit_roll_rad_s, tilt_rate_limit_pitch_rad_s : float
        Tilt-coordination rate limit (rad/s, > 0); Table 1 by default.
    tilt_acc_limit_roll_rad_s2, tilt_acc_limit_pitch_rad_s2 : float
        Limit on the tilt's angular acceleration (rad/s^2, > 0), so that engaging the rate limit
        does not step the tilt rate (which would be an acceleration spike of ``rate / dt``).
        Not in the seed paper; 0.5 rad/s^2 (29 deg/s^2) is well inside Table 4's 100 deg/s^2.
    limiter_knee : float
        Fraction of the Table 4 bound where the final soft limiter starts to bend, in (0, 1).
    """

    f_scale_x: float = 1.0
    f_scale_y: float = 1.0
    f_scale_z: float = 1.0
    f_limit_x_mps2: float = 2.5
    f_limit_y_mps2: float = 1.5
    f_limit_z_mps2: float = 10.0
    omega_scale_roll: float = 1.0
    omega_scale_pitch: float = 1.0
    omega_scale_yaw: float = 1.0
    omega_limit_roll_rad_s: float = 0.8
    omega_limit_pitch_rad_s: float = 0.35
    omega_limit_yaw_rad_s: float = 0.35
    hp_trans_gain_x: float = 0.6
    hp_trans_gain_y: float = 0.6
    hp_trans_gain_z: float = 0.5
    hp_trans_zeta_x: float = 1.0
    hp_trans_zeta_y: float = 1.0
    hp_trans_zeta_z: float = 1.0
    hp_trans_omega_x_rad_s: float = 2.5
    hp_trans_omega_y_rad_s: float = 2.5
    hp_trans_omega_z_rad_s: float = 4.0
    hp_trans_omega_m_x_rad_s: float = 0.5
    hp_trans_omega_m_y_rad_s: float = 0.5
    hp_trans_omega_m_z_rad_s: float = 1.0
    hp_rot_gain_roll: float = 0.5
    hp_rot_gain_pitch: float = 0.6
    hp_rot_gain_yaw: float = 0.6
    hp_rot_zeta_roll: float = 1.0
    hp_rot_zeta_pitch: float = 1.0
    hp_rot_zeta_yaw: float = 1.0
    hp_rot_omega_roll_rad_s: float = 1.0
    hp_rot_omega_pitch_rad_s: float = 1.0
    hp_rot_omega_yaw_rad_s: float = 1.0
    lp_tilt_zeta_x: float = 1.0
    lp_tilt_zeta_y: float = 1.0
    lp_tilt_omega_x_rad_s: float = 5.0
    lp_tilt_omega_y_rad_s: float = 5.0
    tilt_rate_limit_roll_rad_s: float = float(TABLE1.omega_rad_s[0])
    tilt_rate_limit_pitch_rad_s: float = float(TABLE1.omega_rad_s[1])
    tilt_acc_limit_roll_rad_s2: float = 0.5
    tilt_acc_limit_pitch_rad_s2: float = 0.5
    limiter_knee: float = 0.8

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            name = f.name
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(f"ClassicalParams.{name} must be a number, got {value!r}")
            value = float(value)
            lo, lo_incl, hi, hi_incl = _range(name)
            ok = math.isfinite(value) and (value >= lo if lo_incl else value > lo)
            ok = ok and (value <= hi if hi_incl else value < hi)
            if not ok:
                rng = f"{'[' if lo_incl else '('}{lo}, {hi}{']' if hi_incl else ')'}"
                raise ValueError(f"ClassicalParams.{name} must be in {rng}, got {value!r}")
            object.__setattr__(self, name, value)

    # -- per-axis views ---------------------------------------------------------------------
    def _vec(self, fmt: str, axes: tuple[str, ...]) -> F64:
        """The fields ``fmt.format(axis)`` as a read-only array, built once per instance (the
        step path reads them every period; the fields are frozen)."""
        cache = self.__dict__.setdefault("_vec_cache", {})
        v = cache.get(fmt)
        if v is None:
            v = np.array([getattr(self, fmt.format(a)) for a in axes])
            v.setflags(write=False)
            cache[fmt] = v
        return v

    @property
    def f_scale(self) -> F64:
        """(3,) specific-force deviation scales x, y, z."""
        return self._vec("f_scale_{}", _TRANS)

    @property
    def f_limit_mps2(self) -> F64:
        """(3,) specific-force deviation limits (m/s^2)."""
        return self._vec("f_limit_{}_mps2", _TRANS)

    @property
    def omega_scale(self) -> F64:
        """(3,) body-rate scales."""
        return self._vec("omega_scale_{}", _ROT)

    @property
    def omega_limit_rad_s(self) -> F64:
        """(3,) body-rate limits (rad/s)."""
        return self._vec("omega_limit_{}_rad_s", _ROT)

    @property
    def tilt_rate_limit_rad_s(self) -> F64:
        """(2,) tilt-rate limits (roll, pitch) (rad/s)."""
        return np.array([self.tilt_rate_limit_roll_rad_s, self.tilt_rate_limit_pitch_rad_s])

    @property
    def tilt_acc_limit_rad_s2(self) -> F64:
        """(2,) tilt angular-acceleration limits (roll, pitch) (rad/s^2)."""
        return np.array([self.tilt_acc_limit_roll_rad_s2, self.tilt_acc_limit_pitch_rad_s2])

    # -- serialisation ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Flat ``{field name: value}`` mapping (all floats)."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ClassicalParams:
        """Build from a flat mapping; missing names keep their defaults.

        Raises
        ------
        ValueError
            On an unknown name (listing it and the valid names) or an out-of-range value.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(
                f"ClassicalParams: unknown parameter(s) {unknown}; valid names are {sorted(names)}"
            )
        return cls(**dict(d))


def _range(name: str) -> tuple[float, bool, float, bool]:
    """Allowed range ``(lo, lo_inclusive, hi, hi_inclusive)`` of a parameter by its name."""
    inf = math.inf
    if name == "limiter_knee":
        return 0.0, False, 1.0, False
    if "_scale_" in name or "_gain_" in name:
        return 0.0, True, inf, False
    return 0.0, False, inf, False  # limits, damping ratios, frequencies, rate limits


# -- the linear filters, continuous time -------------------------------------------------------


def translational_filter(
    gain: float, zeta: float, omega_rad_s: float, omega_m_rad_s: float
) -> StateSpace:
    """Eq 5 followed by double integration: input ``a`` (m/s^2) -> ``[pos_m, vel_mps, acc_mps2]``.

    ``acc/a`` is eq 5, ``vel/a = eq5 / s``, ``pos/a = eq5 / s^2 = k s / den(s)``.
    Controllable canonical form of ``1 / den`` with state ``(z, z', z'')``.
    """
    a2 = omega_m_rad_s + 2.0 * zeta * omega_rad_s
    a1 = omega_rad_s**2 + 2.0 * zeta * omega_rad_s * omega_m_rad_s
    a0 = omega_m_rad_s * omega_rad_s**2
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a0, -a1, -a2]])
    b = np.array([[0.0], [0.0], [1.0]])
    c = gain * np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a0, -a1, -a2]])
    d = np.array([[0.0], [0.0], [gain]])
    return StateSpace(a, b, c, d)


def rotational_filter(gain: float, zeta: float, omega_rad_s: float) -> StateSpace:
    """Eq 6 followed by single integration: Euler rate (rad/s) -> ``[angle_rad, rate_rad_s]``.

    ``rate/u`` is eq 6 and ``angle/u = eq6 / s = k s / (s^2 + 2 zeta w s + w^2)``.
    """
    a = np.array([[0.0, 1.0], [-(omega_rad_s**2), -2.0 * zeta * omega_rad_s]])
    b = np.array([[0.0], [1.0]])
    c = gain * np.array([[0.0, 1.0], [-(omega_rad_s**2), -2.0 * zeta * omega_rad_s]])
    d = np.array([[0.0], [gain]])
    return StateSpace(a, b, c, d)


def tilt_filter(zeta: float, omega_rad_s: float) -> StateSpace:
    """Eq 7 on the demanded tilt angle: input angle (rad) -> ``[angle_rad, rate_rad_s]``."""
    w2 = omega_rad_s**2
    a = np.array([[0.0, 1.0], [-w2, -2.0 * zeta * omega_rad_s]])
    b = np.array([[0.0], [w2]])
    return StateSpace(a, b, np.eye(2), np.zeros((2, 1)))


def continuous_filters(
    p: ClassicalParams,
) -> tuple[tuple[StateSpace, ...], tuple[StateSpace, ...], tuple[StateSpace, ...]]:
    """The continuous filters of ``p``: translational (x, y, z), rotational (roll, pitch, yaw)
    and tilt (x, y), as built by :func:`translational_filter`, :func:`rotational_filter` and
    :func:`tilt_filter`."""
    trans = tuple(
        translational_filter(
            getattr(p, f"hp_trans_gain_{a}"),
            getattr(p, f"hp_trans_zeta_{a}"),
            getattr(p, f"hp_trans_omega_{a}_rad_s"),
            getattr(p, f"hp_trans_omega_m_{a}_rad_s"),
        )
        for a in _TRANS
    )
    rot = tuple(
        rotational_filter(
            getattr(p, f"hp_rot_gain_{a}"),
            getattr(p, f"hp_rot_zeta_{a}"),
            getattr(p, f"hp_rot_omega_{a}_rad_s"),
        )
        for a in _ROT
    )
    tilt = tuple(
        tilt_filter(getattr(p, f"lp_tilt_zeta_{a}"), getattr(p, f"lp_tilt_omega_{a}_rad_s"))
        for a in ("x", "y")
    )
    return trans, rot, tilt


def direct_gains(p: ClassicalParams, omega_rad_s: float = 1.0) -> F64:
    """Gain of each direct high-pass channel at ``omega_rad_s``, before any limiter (6,).

    Surge / sway / heave: ``f_scale * |eq 5(j w)|`` (platform acceleration per aircraft specific
    force, both m/s^2); roll / pitch / yaw: ``omega_scale * |eq 6(j w)|`` (rad/s per rad/s).
    The OMCT direct tests (:mod:`stewart_twin.analysis.omct`) measure this gain on the whole chain;
    this
    is the filter part alone, cheap enough for a tuner's constraint. 1 rad/s is where the OMCT
    literature reads "gain and phase" of a motion system.
    """
    trans, rot, _ = continuous_filters(p)
    acc = [abs(ss.freqresp(omega_rad_s)[0, 2, 0]) for ss in trans]  # output 2: acceleration
    rate = [abs(ss.freqresp(omega_rad_s)[0, 1, 0]) for ss in rot]  # output 1: rate
    return np.concatenate([p.f_scale * acc, p.omega_scale * rate])


@dataclass(frozen=True)
class ClassicalFilters:
    """The linear filters of one parameter set, continuous and ZOH-discretised.

    Attributes
    ----------
    trans, trans_d : tuple of 3
        :func:`translational_filter` for x, y, z (and discretised).
    rot, rot_d : tuple of 3
        :func:`rotational_filter` for roll, pitch, yaw.
    tilt, tilt_d : tuple of 2
        :func:`tilt_filter` for eq 7's x (-> pitch tilt) and y (-> roll tilt).
    """

    trans: tuple[StateSpace, ...]
    rot: tuple[StateSpace, ...]
    tilt: tuple[StateSpace, ...]
    trans_d: tuple[DiscreteStateSpace, ...]
    rot_d: tuple[DiscreteStateSpace, ...]
    tilt_d: tuple[DiscreteStateSpace, ...]

    @staticmethod
    def build(p: ClassicalParams, dt_s: float) -> ClassicalFilters:
        """Construct and discretise every filter of ``p`` at ``dt_s`` (s)."""
        trans, rot, tilt = continuous_filters(p)
        return ClassicalFilters(
            trans,
            rot,
            tilt,
            tuple(s.discretize(dt_s) for s in trans),
            tuple(s.discretize(dt_s) for s in rot),
            tuple(s.discretize(dt_s) for s in tilt),
        )


# -- kernels shared by the step path and the batch path ------------------------------------


def scale_inputs(p: ClassicalParams, f_mps2: ArrayLike, omega_rad_s: ArrayLike) -> tuple[F64, F64]:
    """Step 1: scaled, clipped specific force (about 1 g) and body rates, shapes (..., 3)."""
    return _scale(_scale_vectors(p), f_mps2, omega_rad_s)[:2]


def _scale_vectors(p: ClassicalParams) -> F64:
    """Rows ``f_scale, f_limit, omega_scale, omega_limit`` (4, 3) of :func:`scale_inputs`."""
    return np.stack([p.f_scale, p.f_limit_mps2, p.omega_scale, p.omega_limit_rad_s])


def _scale(sv: F64, f_mps2: ArrayLike, omega_rad_s: ArrayLike) -> tuple[F64, F64, bool]:
    """:func:`scale_inputs` with its vectors ``sv``, and whether every input was finite."""
    f = np.asarray(f_mps2, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    if f.shape[-1:] != (3,) or w.shape != f.shape:
        raise ValueError(f"scale_inputs: f and omega must have the same shape (..., 3): {f.shape}")
    f_s, w_s, ok = _scale_rows(_rows(f), _rows(w), sv)
    return f_s.reshape(f.shape), w_s.reshape(w.shape), ok


def _rows(a: F64) -> F64:
    return np.ascontiguousarray(a.reshape(-1, 3))


@njit(cache=True)
def _scale_rows(f: F64, w: F64, sv: F64) -> tuple[F64, F64, bool]:
    """``f_s = f_1g + clip(k_f (f - f_1g), +-f_lim)``, ``w_s = clip(k_w w, +-w_lim)`` per row."""
    n = f.shape[0]
    f_s, w_s = np.empty((n, 3)), np.empty((n, 3))
    ok = True
    for k in range(n):
        for j in range(3):
            ok = ok and math.isfinite(f[k, j]) and math.isfinite(w[k, j])
            g1 = -GRAVITY_MPS2 if j == 2 else 0.0
            f_s[k, j] = g1 + min(max(sv[0, j] * (f[k, j] - g1), -sv[1, j]), sv[1, j])
            w_s[k, j] = min(max(sv[2, j] * w[k, j], -sv[3, j]), sv[3, j])
    return f_s, w_s, ok


def inertial_acceleration(beta_rad: ArrayLike, f_s_mps2: ArrayLike) -> F64:
    """Eq 1 with gravity removed: ``a_I = T_L(beta) f_s + (0, 0, g)`` (m/s^2), shapes (..., 3)."""
    b = np.asarray(beta_rad, dtype=float)
    f = np.asarray(f_s_mps2, dtype=float)
    shape = np.broadcast_shapes(b.shape, f.shape)
    b, f = (np.broadcast_to(x, shape) for x in (b, f))
    return _inertial_rows(_rows(b), _rows(f)).reshape(shape)


@njit(cache=True)
def _inertial_rows(beta: F64, f: F64) -> F64:
    out = np.empty(f.shape)
    for k in range(f.shape[0]):
        phi, th, psi = beta[k, 0], beta[k, 1], beta[k, 2]
        m = euler_matrix_entries(
            math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
        )
        for i in range(3):
            out[k, i] = m[3 * i] * f[k, 0] + m[3 * i + 1] * f[k, 1] + m[3 * i + 2] * f[k, 2]
        out[k, 2] += GRAVITY_MPS2
    return out


def tilt_targets(f_s_mps2: ArrayLike) -> F64:
    """Tilt the sustained force asks for, eq 7's order ``(theta_t, phi_t)`` (rad), (..., 2).

    ``theta_t = asin(f_sx / g)``, ``phi_t = -asin(f_sy / (g cos theta_t))`` (module docstring).
    """
    f = np.asarray(f_s_mps2, dtype=float)
    return _tilt_rows(_rows(f)).reshape(f.shape[:-1] + (2,))


@njit(cache=True)
def _tilt_rows(f: F64) -> F64:
    g = GRAVITY_MPS2
    out = np.empty((f.shape[0], 2))
    for k in range(f.shape[0]):
        theta_t = math.asin(min(max(f[k, 0] / g, -1.0), 1.0))
        out[k, 0] = theta_t
        out[k, 1] = -math.asin(min(max(f[k, 1] / (g * math.cos(theta_t)), -1.0), 1.0))
    return out


@register_jitable
def limit_tilt(
    angle_old: float,
    rate_old: float,
    angle_new: float,
    rate_new: float,
    rate_limit: float,
    acc_limit: float,
    dt_s: float,
) -> tuple[float, float]:
    """Step 5's limiter on one exact step of the eq 7 tilt filter: ``(angle_rad, rate_rad_s)``.

    The rate is clipped to ``rate_limit`` and its change to ``acc_limit * dt_s``; when a clip
    binds, the angle advances by the trapezoid of the limited rates. The angle increment is
    clipped to ``rate_limit * dt_s``, so the threshold rate is never exceeded.
    """
    dv = acc_limit * dt_s
    v = min(rate_limit, max(-rate_limit, min(rate_old + dv, max(rate_old - dv, rate_new))))
    if v != rate_new:
        angle_new = angle_old + 0.5 * (rate_old + v) * dt_s
    step_max = rate_limit * dt_s
    return angle_old + min(step_max, max(-step_max, angle_new - angle_old)), v


def soft_limit(x: F64, v: F64, a: F64, lo: F64, hi: F64, knee: float) -> tuple[F64, F64, F64]:
    """Smooth limiter per element: identity inside ``knee`` of the bound, tanh knee beyond.

    Returns the limited value and its first two time derivatives (chain rule) given the raw
    value ``x`` and raw derivatives ``v``, ``a``. The output lies strictly inside ``(lo, hi)``
    (up to floating-point rounding, where it equals the bound).
    """
    bound = np.where(x >= 0.0, hi, -lo)  # positive magnitude of the bound on x's side
    sgn = np.where(x >= 0.0, 1.0, -1.0)
    m = np.abs(x)
    c = knee * bound
    w = bound - c
    over = m > c
    th = np.tanh(np.where(over, (m - c) / w, 0.0))
    y = np.where(over, sgn * (c + w * th), x)
    d1 = np.where(over, 1.0 - th * th, 1.0)
    d2 = np.where(over, -2.0 * th * (1.0 - th * th) / w * sgn, 0.0)
    y = np.clip(y, lo, hi)
    return y, d1 * v, d1 * a + d2 * v * v


def _stack(systems: tuple[DiscreteStateSpace, ...]) -> DiscreteStateSpace:
    """Block-diagonal union of SISO-input systems (inputs and outputs concatenated)."""
    return DiscreteStateSpace(
        scipy.linalg.block_diag(*(s.a for s in systems)),
        scipy.linalg.block_diag(*(s.b for s in systems)),
        scipy.linalg.block_diag(*(s.c for s in systems)),
        scipy.linalg.block_diag(*(s.d for s in systems)),
        systems[0].dt_s,
    )


def _filter_record(sysd: DiscreteStateSpace, u: F64) -> F64:
    """Outputs (N, n_out) of a zero-DC-gain SISO-input filter over a whole record ``u`` (N,).

    Same as the step path: state adapted to ``u[0]`` (:meth:`DiscreteStateSpace.steady_state`),
    then ``x_{k+1} = A x_k + B u_k`` and ``y_k = C x_{k+1} + D u_k``. With zero DC gain the
    adapted start equals filtering ``u - u[0]`` from rest, which is the system
    ``(A, B, C A, C B + D)`` as a transfer function, run by ``lfilter``.
    """
    a, b, c, d = sysd.a, sysd.b, sysd.c, sysd.d
    du = u - u[0]
    out = np.empty((u.size, c.shape[0]))
    for i in range(c.shape[0]):
        num, den = scipy.signal.ss2tf(a, b, c[i : i + 1] @ a, c[i : i + 1] @ b + d[i : i + 1])
        out[:, i] = scipy.signal.lfilter(num[0], den, du)
    return out


class _RotationalChannels:
    """Steps 2 (``T_S``), 4 and 5 of the module docstring for one period, compiled.

    The platform attitude feeds back through ``T_S``, so this part is a recursion in the batch
    path as well: one kernel call per sample in both paths. The state is a (5, 2) array: the
    roll, pitch and yaw filters, then eq 7's x and y tilt filters.
    """

    def __init__(self, filters: ClassicalFilters, p: ClassicalParams, dt_s: float) -> None:
        self._rot_d = filters.rot_d
        rot, tilt = filters.rot_d, filters.tilt_d
        self.coef = (
            np.stack([s.a for s in rot]),
            np.stack([s.b[:, 0] for s in rot]),
            np.stack([s.c for s in rot]),
            np.stack([s.d[:, 0] for s in rot]),
            np.stack([s.a for s in tilt]),
            np.stack([s.b[:, 0] for s in tilt]),
            # eq 7's x drives the pitch tilt, its y the roll tilt
            np.array([p.tilt_rate_limit_pitch_rad_s, p.tilt_rate_limit_roll_rad_s]),
            np.array([p.tilt_acc_limit_pitch_rad_s2, p.tilt_acc_limit_roll_rad_s2]),
            float(dt_s),
        )

    def initial_state(self, w_s: ArrayLike) -> F64:
        """Reset: rotational filters adapted to ``w_s`` at the neutral attitude, tilt at rest."""
        er = euler_rates(np.zeros(3), np.asarray(w_s, dtype=float))
        state = np.zeros((5, 2))
        for j in range(3):
            state[j] = self._rot_d[j].steady_state([er[j]])
        return state

    def step(self, state: F64, beta: F64, w_s: F64, tilt_t: F64) -> tuple[F64, F64]:
        """Advance ``state`` one period; return the raw attitude (rad) and rate (rad/s) (3,).

        ``beta`` is the platform's (limited) attitude, ``w_s`` the scaled body rates and
        ``tilt_t`` the :func:`tilt_targets` of this sample.
        """
        return _rotational_step(state, beta, w_s, tilt_t, *self.coef)


@njit(cache=True)
def _rotational_step(
    state: F64,
    beta: F64,
    w_s: F64,
    tilt_t: F64,
    rot_a: F64,
    rot_b: F64,
    rot_c: F64,
    rot_d: F64,
    tilt_a: F64,
    tilt_b: F64,
    rate_limit: F64,
    acc_limit: F64,
    dt_s: float,
) -> tuple[F64, F64]:
    """:meth:`_RotationalChannels.step`: the Euler rates through the three rotational
    high-passes (angle and rate outputs), the tilt targets through eq 7 and step 5's limiter,
    tilt added to roll and pitch."""
    er = euler_rates(beta, w_s)
    ang = np.empty(3)
    rate = np.empty(3)
    for j in range(3):
        a, b, c, d = rot_a[j], rot_b[j], rot_c[j], rot_d[j]
        x0, x1 = state[j, 0], state[j, 1]
        u = er[j]
        n0 = a[0, 0] * x0 + a[0, 1] * x1 + b[0] * u
        n1 = a[1, 0] * x0 + a[1, 1] * x1 + b[1] * u
        state[j, 0], state[j, 1] = n0, n1
        ang[j] = c[0, 0] * n0 + c[0, 1] * n1 + d[0] * u
        rate[j] = c[1, 0] * n0 + c[1, 1] * n1 + d[1] * u
    for j in range(2):
        a, b = tilt_a[j], tilt_b[j]
        o0, o1 = state[3 + j, 0], state[3 + j, 1]
        u = tilt_t[j]
        new0 = a[0, 0] * o0 + a[0, 1] * o1 + b[0] * u
        new1 = a[1, 0] * o0 + a[1, 1] * o1 + b[1] * u
        t, tr = limit_tilt(o0, o1, new0, new1, rate_limit[j], acc_limit[j], dt_s)
        state[3 + j, 0], state[3 + j, 1] = t, tr
        # x (j = 0) is the pitch tilt, y (j = 1) the roll tilt
        ang[1 - j] += t
        rate[1 - j] += tr
    return ang, rate


@njit(cache=True)
def _step(
    f: F64,
    w: F64,
    sv: F64,
    pose_prev: F64,
    xt: F64,
    trans: tuple[F64, F64, F64, F64],
    rot_state: F64,
    rot_coef: tuple,
    rate_prev: F64,
) -> tuple[F64, F64, F64, bool]:
    """:meth:`ClassicalWashout.step` before the final limiter, from the batch path's kernels.

    Updates the translational state ``xt``, ``rot_state`` and ``rate_prev`` in place, unless
    the sample is not finite. Returns the raw command ``x, v, a`` (6,) and whether the sample
    was finite.
    """
    f_s, w_s, ok = _scale_rows(f.reshape(1, 3), w.reshape(1, 3), sv)
    x, v, a = np.empty(6), np.empty(6), np.empty(6)
    if not ok:
        return x, v, a, False
    beta = pose_prev[3:]
    a_i = _inertial_rows(beta.reshape(1, 3), f_s)[0]
    ta, tb, tc, td = trans
    n = xt.shape[0]
    xt_new = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += ta[i, j] * xt[j]
        for j in range(3):
            acc += tb[i, j] * a_i[j]
        xt_new[i] = acc
    xt[:] = xt_new
    for axis in range(3):
        for order in range(3):
            i = 3 * axis + order
            acc = 0.0
            for j in range(n):
                acc += tc[i, j] * xt[j]
            for j in range(3):
                acc += td[i, j] * a_i[j]
            (x, v, a)[order][axis] = acc
    ang, rate = _rotational_step(rot_state, beta, w_s[0], _tilt_rows(f_s)[0], *rot_coef)
    dt_s = rot_coef[-1]
    for j in range(3):
        x[3 + j] = ang[j]
        v[3 + j] = rate[j]
        a[3 + j] = (rate[j] - rate_prev[j]) / dt_s
        rate_prev[j] = rate[j]
    return x, v, a, True


class ClassicalWashout:
    """Classical washout of the seed paper's Figure 3 (see the module docstring).

    :meth:`step` runs one period; :meth:`commands` runs a whole record at once (the same
    kernels, vectorised where the attitude does not feed back).

    Parameters
    ----------
    params : ClassicalParams, optional
        Defaults if omitted.
    dt_s : float
        Step period (s); 100 Hz by default.
    limits : WorkspaceLimits
        Displacement box of the final limiter (Table 4 by default).
    filters : ClassicalFilters, optional
        ``ClassicalFilters.build(params, dt_s)``, if already built (a tuner reuses it).
    """

    def __init__(
        self,
        params: ClassicalParams | None = None,
        dt_s: float = 0.01,
        limits: WorkspaceLimits = TABLE4,
        filters: ClassicalFilters | None = None,
    ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"ClassicalWashout.dt_s must be finite and > 0, got {dt_s!r}")
        self.params = params or ClassicalParams()
        self.dt_s = float(dt_s)
        self.limits = limits
        if filters is not None and filters.trans_d[0].dt_s != self.dt_s:
            raise ValueError(f"ClassicalWashout: filters built for dt_s {filters.trans_d[0].dt_s}")
        self.filters = filters or ClassicalFilters.build(self.params, self.dt_s)
        self._trans = _stack(self.filters.trans_d)
        self._rot = _RotationalChannels(self.filters, self.params, self.dt_s)
        self._scale_v = _scale_vectors(self.params)
        knee = self.params.limiter_knee
        self._knee_lo = knee * limits.pos_min
        self._knee_hi = knee * limits.pos_max
        self.reset(CueSample(0.0, _F_1G.copy(), np.zeros(3)))

    # -- internals --------------------------------------------------------------------------
    @staticmethod
    def _inputs(sample: CueSample) -> tuple[F64, F64]:
        """The sample's specific force and body rates as contiguous float (3,) arrays."""
        f = np.ascontiguousarray(sample.f_mps2, dtype=float)
        w = np.ascontiguousarray(sample.omega_rad_s, dtype=float)
        if f.shape != (3,) or w.shape != (3,):
            raise ValueError("CueSample.f_mps2 and omega_rad_s must have shape (3,)")
        return f, w

    def _scaled(self, sample: CueSample) -> tuple[F64, F64]:
        f, w = self._inputs(sample)
        f_s, w_s, ok = _scale(self._scale_v, f, w)
        if not ok:
            raise ValueError(f"ClassicalWashout: non-finite cue sample at t = {sample.t_s}")
        return f_s, w_s

    def _limited(self, x: F64, v: F64, a: F64) -> tuple[F64, F64, F64]:
        """Step 6 (the final limiter) on one pose or on rows of poses."""
        if (x >= self._knee_lo).all() and (x <= self._knee_hi).all():
            return x, v, a  # the limiter is the identity here
        lim = self.limits
        return soft_limit(x, v, a, lim.pos_min, lim.pos_max, self.params.limiter_knee)

    # -- Washout protocol -------------------------------------------------------------------
    def reset(self, first: CueSample) -> None:
        """Start at the neutral pose with the high-pass filters adapted to ``first``.

        The translational and rotational filters are put in their steady state for ``first``
        held forever (their outputs are then exactly zero, since eqs 5-6 have zero DC gain), so
        trimmed flight starts without a transient. The tilt channel starts at zero tilt: if
        ``first`` carries a sustained surge/sway force (e.g. the trim pitch's ``g sin(theta)``),
        the platform then tilts towards it at no more than the Table 1 threshold rate, i.e.
        imperceptibly. So the first command is always neutral, matching a platform parked at
        neutral when the run starts.
        """
        f_s, w_s = self._scaled(first)
        self._xt = self._trans.steady_state(inertial_acceleration(np.zeros(3), f_s))
        self._rot_state = self._rot.initial_state(w_s)
        self._rate_prev = np.zeros(3)
        self._last = PoseCommand.neutral()

    def step(self, sample: CueSample) -> PoseCommand:
        """Advance one period with ``sample``; return the command for ``t + dt_s``."""
        f, w = self._inputs(sample)
        tr = self._trans
        x, v, a, ok = _step(
            f,
            w,
            self._scale_v,
            self._last.pose,
            self._xt,
            (tr.a, tr.b, tr.c, tr.d),
            self._rot_state,
            self._rot.coef,
            self._rate_prev,
        )
        if not ok:
            raise ValueError(f"ClassicalWashout: non-finite cue sample at t = {sample.t_s}")
        self._last = PoseCommand(*self._limited(x, v, a))
        return self._last

    def commands(self, f_mps2: ArrayLike, omega_rad_s: ArrayLike) -> tuple[F64, F64, F64]:
        """Commands for a whole cue record: ``reset(sample 0)``, then ``step`` every sample.

        The batch path of :meth:`step`: inputs, tilt targets, the translational filters
        (``lfilter``) and the final limiter run on whole arrays; only the rotational and tilt
        channels, whose attitude feeds back into ``T_S`` and ``T_L``, step sample by sample.
        Equal to the step loop up to the rounding of the ``lfilter`` form. The washout's own
        state is not touched.

        Parameters
        ----------
        f_mps2, omega_rad_s : array_like (N, 3)
            Aircraft specific force (m/s^2) and body rates (rad/s), finite.

        Returns
        -------
        pose, vel, acc : ndarray (N, 6)
            Row ``k`` is the command of step ``k`` (for ``t_k + dt_s``) and its derivatives
            (m, rad; aircraft convention).
        """
        f = np.asarray(f_mps2, dtype=float)
        w = np.asarray(omega_rad_s, dtype=float)
        if f.ndim != 2 or f.shape[1:] != (3,) or w.shape != f.shape or f.shape[0] < 1:
            raise ValueError("ClassicalWashout.commands: f_mps2 and omega_rad_s must be (N, 3)")
        f_s, w_s, ok = _scale(self._scale_v, f, w)
        if not ok:
            raise ValueError("ClassicalWashout.commands: non-finite cue samples")
        n = f_s.shape[0]
        tt = tilt_targets(f_s)
        ang = np.empty((n, 3))
        rate = np.empty((n, 3))
        beta = np.zeros((n + 1, 3))  # beta[k]: the limited attitude step k sees (0 at reset)
        lo, hi = self._knee_lo[3:], self._knee_hi[3:]
        lim = self.limits
        state = self._rot.initial_state(w_s[0])
        b = np.zeros(3)
        z = np.zeros(3)
        for k in range(n):
            a_k, r_k = self._rot.step(state, b, w_s[k], tt[k])
            ang[k], rate[k] = a_k, r_k
            if np.all(a_k >= lo) and np.all(a_k <= hi):
                b = a_k
            else:
                b = soft_limit(
                    a_k, z, z, lim.pos_min[3:], lim.pos_max[3:], self.params.limiter_knee
                )[0]
            beta[k + 1] = b
        a_i = inertial_acceleration(beta[:-1], f_s)
        trans = np.stack(
            [_filter_record(s, a_i[:, j]) for j, s in enumerate(self.filters.trans_d)], axis=1
        )
        ang_acc = np.diff(rate, axis=0, prepend=np.zeros((1, 3))) / self.dt_s
        x = np.hstack([trans[:, :, 0], ang])
        v = np.hstack([trans[:, :, 1], rate])
        a = np.hstack([trans[:, :, 2], ang_acc])
        return self._limited(x, v, a)


def classical_commands(
    params: ClassicalParams,
    f_mps2: ArrayLike,
    omega_rad_s: ArrayLike,
    dt_s: float = 0.01,
    limits: WorkspaceLimits = TABLE4,
    filters: ClassicalFilters | None = None,
) -> tuple[F64, F64, F64]:
    """:meth:`ClassicalWashout.commands` of a fresh washout: pose, vel, acc (N, 6) each."""
    return ClassicalWashout(params, dt_s, limits, filters).commands(f_mps2, omega_rad_s)
