"""The safety layer: every washout's pose command passes through here on its way to the legs.

Whatever comes in (steps, spikes, absurd or non-finite values, a washout that fails), the leg
commands that come out stay inside the rod stroke minus a margin, with leg velocity and leg
acceleration bounded at every step, and the commanded pose stays inside Table 4 (except for a
few steps when the rare leg-space backstop acts, see step 4 below).

Pipeline of one :meth:`SafetyLayer.step` (period ``dt_s``)
----------------------------------------------------------
1. **Screening.** A ``None`` or non-finite command (pose, vel or acc) is a *fault*: the layer
   holds the last valid target and washes it back to park with a raised-cosine ramp slow enough
   to stay below the Table 1 perception thresholds (:func:`park_ramp_s_for`). Valid commands
   then ramp back in over ``engage_ramp_s``. The same internal gain ramps the washout in after
   :meth:`SafetyLayer.reset` (engage) and out after :meth:`SafetyLayer.begin_park` (park).
2. **Pose stage (Table 4).** The target ``gain * authority * cmd.pose`` is clipped to the Table 4
   displacement box and tracked by a discrete second-order limiter: feasible commands pass
   through exactly (dead-beat), otherwise the pose velocity is bounded by Table 4's velocity,
   its change per step by Table 4's acceleration, and the distance to each box face by a
   braking curve (below).
3. **Leg limits in pose space.** Inverse kinematics of that pose gives the leg rates. If they
   would exceed ``leg_vel_max_mps``, change by more than ``leg_acc_max_mps2 * dt`` or not leave
   room to stop before an end stop (proportional braking planned with Table 4's accelerations
   and ``rod_brake_acc_mps2`` per leg, to half the margin), the pose velocity is moved along a
   path of Table-4-feasible velocities (hardest proportional braking -> planned braking ->
   request) as far towards the request as all legs allow. This slows the *whole* motion down
   along its direction, so the pose keeps Table 4 while the legs keep theirs.
4. **Leg backstop.** Per leg, independently: speed, acceleration and a braking curve at
   ``leg_acc_max_mps2`` before each end of the stroke minus the margin; then a last-resort
   position clip (``rod_clip``, never seen in tests). These guarantee the leg invariants
   exactly; when the backstop acts (``leg_backstop``, rare: curvature the linear plan of step 3
   missed) the commanded pose is the forward kinematics of the limited legs and may exceed
   Table 4 for a few steps.

Braking curve
-------------
With semi-implicit Euler (``v_k`` applied over step k, ``x_k = x_{k-1} + v_k dt``) and a
deceleration ``a`` per step, a velocity ``v`` towards a wall at distance ``d`` can be stopped
in time if ``d >= (v + a dt / 2)^2 / (2 a)`` (conservative by at most ``a dt^2 / 8``), or
``v <= d / dt`` while ``v <= a dt``. :func:`braking_speed` is the larger of the two bounds. The
set is invariant: if ``v_k`` obeys the bound at ``d_{k-1}``, then ``v_k - a dt`` obeys it at
``d_k``, so the bounds of the next step are never contradictory (``a <= `` the acceleration
limit). Hence the layer decelerates *within the stroke* instead of clipping position into the
wall (which would give a velocity step and an acceleration spike at the head).

Emergency stop
--------------
After :meth:`SafetyLayer.estop` every leg velocity decays linearly to zero, all legs together
(the leg with the largest speed at ``estop_acc_mps2``), still under the braking curves; then the
platform holds still until :meth:`SafetyLayer.reset`.

Interventions are counted per kind in :attr:`SafetyLayer.counters` (episodes: onsets of the
intervention), :attr:`SafetyLayer.steps_active` (steps on which it was active), and their onsets
logged in :attr:`SafetyLayer.events` as ``(t_s, kind)``. Kinds: :data:`COUNTER_KINDS`.

Leg velocity output: ``vel_mps`` is the backward difference of the commanded lengths. A servo
that extrapolates ``l + v tau`` for ``tau < dt`` stays inside the rod stroke as long as
``rod_margin_m >= leg_vel_max_mps * dt`` (0.02 m >= 0.01 m by default).

Everything is deterministic and allocation-light (numpy over six legs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.errors import ConvergenceError, UserError
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import TABLE4, WorkspaceLimits
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import TABLE1, PerceptionThresholds
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    forward_kinematics,
    pose_rate_jacobian,
)
from stewart_twin.washout.base import PoseCommand

F64 = NDArray[np.float64]

__all__ = [
    "COUNTER_KINDS",
    "LegCommand",
    "SafetyLayer",
    "SafetyParams",
    "braking_speed",
    "engage_profile",
    "park_profile",
    "park_ramp_s_for",
    "validate_cues",
]

COUNTER_KINDS: tuple[str, ...] = (
    "none_cmd",  # the washout produced nothing (step(None))
    "nonfinite_cmd",  # NaN/inf in pose, vel or acc
    "bad_authority",  # authority non-finite or outside [0, 1]
    "bad_cue",  # check_cue rejected a sample
    "fault_hold",  # steps spent holding / washing back to park after a fault
    "pose_pos_limit",  # target outside the Table 4 box, or a box braking curve active
    "pose_vel_limit",  # Table 4 velocity bound active
    "pose_acc_limit",  # Table 4 acceleration bound active
    "rod_brake",  # pose slowed down to stop before a rod end stop (pose space)
    "leg_vel_limit",  # pose slowed so no leg exceeds its speed (pose space)
    "leg_acc_limit",  # pose velocity change reduced so no leg exceeds its acceleration
    "leg_backstop",  # leg-space limiting per leg (braking curve, speed, acc): rare backstop
    "rod_clip",  # last-resort position clip (should stay 0: the braking curve prevents it)
    "fk_fail",  # forward kinematics of the limited legs did not converge (pose = IK target)
    "unstick",  # at rest with no admissible step along the request: legs moved to neutral
    "estop",  # emergency stop requested (count of requests)
)
"""Every kind of intervention; all appear in :attr:`SafetyLayer.counters` (zero or more)."""

_TOL = 1e-9  # relative tolerance for deciding that a bound was active
_UNSTICK_LEG_SPEED_MPS = 0.005  # fastest leg of an "unstick" step (gentle: below perception)


@dataclass(frozen=True)
class SafetyParams:
    """Safety-layer settings (validated).

    Attributes
    ----------
    rod_margin_m : float
        Leg commands stay inside ``[rod_min + margin, rod_max - margin]`` (m), ``[0, stroke/4)``.
    leg_vel_max_mps : float
        Leg speed bound (m/s). 1.0 m/s: Table 4's heave velocity (1.1 m/s) maps through the
        neutral pose-rate Jacobian to 0.99 m/s per leg, surge 1.5 m/s to 0.65 m/s, so a single
        axis at its Table 4 rate is never cut; a typical electric cylinder of this size.
    leg_acc_max_mps2 : float
        Leg acceleration bound (m/s^2). 5 m/s^2: measured in the full closed loop (MuJoCo twin,
        four FAA scenarios), 7.5 m/s^2 (about Table 4's heave 8 m/s^2 mapped to a leg, 7.2)
        let the MPC washout drive actuators into their 30 kN forcerange on 10 and 2 samples of
        nose_low and bank_nose_low; 5 m/s^2 removes that saturation and *lowers* the MPC's
        score (3.30 -> 2.92, 3.50 -> 3.30), while the classical washout never reaches either
        bound (identical scores). Pure-heave Table 4 accelerations above ~5.5 m/s^2 are slowed.
    rod_brake_acc_mps2 : float
        Leg deceleration the pose-space braking plans with before an end stop (m/s^2), at most
        ``leg_acc_max_mps2`` (the per-leg backstop brakes at up to ``leg_acc_max_mps2``, so
        there is headroom for the plan's linearisation). 4 m/s^2: one leg braking at that rate
        moves the pose at under Table 4's 100 deg/s^2 (largest inverse-Jacobian entry to a
        rotation is about 0.41 rad/m).
    estop_acc_mps2 : float
        Emergency-stop deceleration of the fastest leg (m/s^2), at most ``leg_acc_max_mps2``.
    approach_fraction : float
        Fraction of the Table 4 acceleration the pose stage plans with when it catches up
        with a target it could not follow, in (0, 1]; the rest is headroom for the target's
        own acceleration.
    f_bound_mps2 : float
        Largest plausible specific-force component of a cue (m/s^2); 10 g.
    omega_bound_rad_s : float
        Largest plausible body-rate component of a cue (rad/s); 720 deg/s.
    engage_ramp_s : float
        Raised-cosine ramp of the washout's authority in, after reset and after a fault (s);
        0 engages at once.
    park_ramp_s : float
        Shortest ramp back to park (s); lengthened so that peak rates stay below
        ``park_rate_fraction`` times the Table 1 thresholds (:func:`park_ramp_s_for`).
    park_rate_fraction : float
        Fraction of the Table 1 thresholds the park ramp may reach, in (0, 1].
    fk_tol_m, fk_max_iter :
        Forward-kinematics tolerance (m) and Newton iterations for the commanded pose.
    """

    rod_margin_m: float = 0.02
    leg_vel_max_mps: float = 1.0
    leg_acc_max_mps2: float = 5.0
    rod_brake_acc_mps2: float = 4.0
    estop_acc_mps2: float = 5.0
    approach_fraction: float = 0.5
    f_bound_mps2: float = 10.0 * GRAVITY_MPS2
    omega_bound_rad_s: float = math.radians(720.0)
    engage_ramp_s: float = 3.0
    park_ramp_s: float = 10.0
    park_rate_fraction: float = 0.5
    fk_tol_m: float = 1e-10
    fk_max_iter: int = 8

    def __post_init__(self) -> None:
        def need(name: str, ok: bool, allowed: str) -> None:
            if not ok:
                raise ValueError(
                    f"SafetyParams.{name} = {getattr(self, name)!r} not allowed; {allowed}"
                )

        for name in (
            "rod_margin_m",
            "leg_vel_max_mps",
            "leg_acc_max_mps2",
            "rod_brake_acc_mps2",
            "estop_acc_mps2",
            "approach_fraction",
            "f_bound_mps2",
            "omega_bound_rad_s",
            "engage_ramp_s",
            "park_ramp_s",
            "park_rate_fraction",
            "fk_tol_m",
        ):
            v = getattr(self, name)
            need(name, isinstance(v, int | float) and math.isfinite(v), "must be a finite number")
            object.__setattr__(self, name, float(v))
        need("rod_margin_m", 0.0 <= self.rod_margin_m < 0.15, "allowed range [0, 0.15) m")
        for name in ("leg_vel_max_mps", "leg_acc_max_mps2", "f_bound_mps2", "omega_bound_rad_s"):
            need(name, getattr(self, name) > 0.0, "must be > 0")
        for name in ("rod_brake_acc_mps2", "estop_acc_mps2"):
            v = getattr(self, name)
            need(name, 0.0 < v <= self.leg_acc_max_mps2, "allowed range (0, leg_acc_max_mps2]")
        for name in ("approach_fraction", "park_rate_fraction"):
            need(name, 0.0 < getattr(self, name) <= 1.0, "allowed range (0, 1]")
        need("engage_ramp_s", self.engage_ramp_s >= 0.0, "must be >= 0 s")
        need("park_ramp_s", self.park_ramp_s > 0.0, "must be > 0 s")
        need("fk_tol_m", 0.0 < self.fk_tol_m <= 1e-4, "allowed range (0, 1e-4] m")
        need(
            "fk_max_iter",
            isinstance(self.fk_max_iter, int) and 1 <= self.fk_max_iter <= 100,
            "an integer in [1, 100]",
        )


@dataclass(frozen=True)
class LegCommand:
    """Output of one safety-layer step.

    Attributes
    ----------
    lengths_m : ndarray (6,)
        Leg-length set-points (m), inside the rod stroke minus the margin.
    vel_mps : ndarray (6,)
        Leg velocities (m/s): ``lengths_m`` of this step minus those of the previous step,
        over ``dt_s``; feed-forward for the servos.
    pose : ndarray (6,)
        Pose actually commanded after limiting (forward kinematics of ``lengths_m``), relative
        to neutral, aircraft convention (m, rad).
    acc_mps2 : ndarray (6,)
        Leg accelerations (m/s^2): change of ``vel_mps`` over ``dt_s``; within
        ``leg_acc_max_mps2`` (for an acceleration / force feed-forward).
    """

    lengths_m: F64
    vel_mps: F64
    pose: F64
    acc_mps2: F64 = field(default_factory=lambda: np.zeros(6))


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def braking_speed(distance: ArrayLike, acc: ArrayLike, dt_s: float) -> F64:
    """Largest velocity towards a wall that can still be stopped before it, per step.

    Parameters
    ----------
    distance : array_like
        Distance to the wall (m or rad), >= 0 (negative values are treated as 0).
    acc : array_like
        Deceleration available (m/s^2 or rad/s^2), > 0.
    dt_s : float
        Step (s); velocities are applied over a step by semi-implicit Euler.

    Returns
    -------
    ndarray
        ``max(min(d / dt, a dt), sqrt(2 a d) - a dt / 2)`` (m/s or rad/s), >= 0. Invariant under
        braking at ``a``: see the module docstring.
    """
    d = np.maximum(np.asarray(distance, dtype=float), 0.0)
    a = np.asarray(acc, dtype=float)
    return np.maximum(np.minimum(d / dt_s, a * dt_s), np.sqrt(2.0 * a * d) - 0.5 * a * dt_s)


def _brake_fast(d: F64, a_dt: float | F64, two_a: float | F64, inv_dt: float) -> F64:
    """:func:`braking_speed` with precomputed constants (hot path, no argument checks)."""
    d = np.maximum(d, 0.0)
    return np.maximum(np.minimum(d * inv_dt, a_dt), np.sqrt(two_a * d) - 0.5 * a_dt)


def _raised_cosine(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * x)


def engage_profile(t_s: float, ramp_s: float) -> float:
    """Authority ramping in: ``0`` at ``t <= 0``, raised cosine to ``1`` at ``t >= ramp_s``.

    Peak slope ``pi / (2 ramp_s)`` (1/s) and zero slope at both ends, so a pose scaled by it
    starts and ends with zero velocity.
    """
    if ramp_s <= 0.0:
        return 1.0 if t_s >= 0.0 else 0.0
    return _raised_cosine(t_s / ramp_s)


def park_profile(t_s: float, t_end_s: float, ramp_s: float) -> float:
    """Authority ramping out: ``1`` until ``t_end_s - ramp_s``, raised cosine to ``0`` at end."""
    return 1.0 - engage_profile(t_s - (t_end_s - ramp_s), ramp_s)


def park_ramp_s_for(
    pose: ArrayLike,
    thresholds: PerceptionThresholds = TABLE1,
    fraction: float = 0.5,
    minimum_s: float = 0.0,
) -> float:
    """Shortest raised-cosine ramp from ``pose`` to neutral that stays below perception.

    A raised cosine of duration ``T`` over amplitude ``A`` peaks at rate ``pi A / (2 T)`` and at
    acceleration ``pi^2 A / (2 T^2)``. Rotations are held below ``fraction`` times the Table 1
    angular-rate thresholds, translations below ``fraction`` times the specific-force
    thresholds.

    Parameters
    ----------
    pose : array_like (6,)
        Pose to park from (m, rad).
    thresholds : PerceptionThresholds
    fraction : float
        Fraction of the thresholds, in (0, 1].
    minimum_s : float
        Lower bound on the result (s).

    Returns
    -------
    float
        Ramp duration (s).
    """
    p = np.abs(np.asarray(pose, dtype=float))
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        return float(minimum_s)
    t_rot = math.pi * p[3:] / (2.0 * fraction * thresholds.omega_rad_s)
    t_tr = math.pi * np.sqrt(p[:3] / (2.0 * fraction * thresholds.f_mps2))
    return float(max(minimum_s, float(np.max(t_rot)), float(np.max(t_tr))))


def validate_cues(
    cues: AircraftCues,
    f_bound_mps2: float = 10.0 * GRAVITY_MPS2,
    omega_bound_rad_s: float = math.radians(720.0),
) -> None:
    """Batch-mode screening of a whole cue series before anything runs.

    Raises
    ------
    UserError
        For the first bad sample: non-finite or non-increasing time, a non-finite value, a
        specific-force component beyond ``+-f_bound_mps2`` or a body rate beyond
        ``+-omega_bound_rad_s``. The message names the series, the sample index and time, the
        channel, the value and the allowed range.
    """
    name = cues.name
    t = np.asarray(cues.t_s, dtype=float)
    channels: list[tuple[str, F64, float, str]] = []
    f = np.asarray(cues.f_mps2, dtype=float)
    w = np.asarray(cues.omega_rad_s, dtype=float)
    for i, axis in enumerate("xyz"):
        channels.append((f"f_{axis}_mps2", f[:, i], f_bound_mps2, "m/s^2"))
    for i, axis in enumerate("pqr"):
        channels.append((f"omega_{axis}_rad_s", w[:, i], omega_bound_rad_s, "rad/s"))
    if cues.euler_rad is not None:
        e = np.asarray(cues.euler_rad, dtype=float)
        for i, axis in enumerate(("phi", "theta", "psi")):
            channels.append((f"{axis}_rad", e[:, i], math.inf, "rad"))

    n = t.shape[0]
    bad_t = ~np.isfinite(t)
    bad_t[1:] |= ~(np.diff(t) > 0.0)
    first = int(np.argmax(bad_t)) if bad_t.any() else n
    what = None
    if first < n:
        what = ("t_s", t[first], "finite and > the previous sample's time")
    for ch, v, bound, unit in channels:
        bad = ~np.isfinite(v) | (np.abs(v) > bound)
        if bad.any():
            k = int(np.argmax(bad))
            if k < first:
                first = k
                rng = f"finite, |value| <= {bound:.6g} {unit}" if math.isfinite(bound) else "finite"
                what = (ch, v[k], rng)
    if what is not None:
        ch, val, rng = what
        t_txt = f"{t[first]:.6g} s" if math.isfinite(t[first]) else "invalid time"
        prev = f" (previous {t[first - 1]:.6g} s)" if ch == "t_s" and first > 0 else ""
        raise UserError(
            f"{name}: bad cue sample {first} at t = {t_txt}: {ch} = {float(val)!r}{prev}; "
            f"allowed: {rng}"
        )


# --------------------------------------------------------------------------------------------
# The layer
# --------------------------------------------------------------------------------------------


class SafetyLayer:
    """Pose command -> leg command, inside rod, leg-rate and Table 4 limits whatever comes in.

    Parameters
    ----------
    params : SafetyParams, optional
    dt_s : float
        Step period (s), the washout's.
    geometry : StewartGeometry, optional
        Platform geometry (default :data:`stewart_twin.platform.kinematics.GEOMETRY`).
    limits : WorkspaceLimits
        Pose limits (default Table 4).

    Notes
    -----
    :meth:`step` never raises. ``counters`` counts episodes (onsets) of each intervention,
    ``steps_active`` the steps it was active (keys :data:`COUNTER_KINDS`), ``events`` lists
    ``(t_s, kind)`` at each onset.
    """

    def __init__(
        self,
        params: SafetyParams | None = None,
        dt_s: float = 0.01,
        geometry: StewartGeometry | None = None,
        limits: WorkspaceLimits = TABLE4,
    ) -> None:
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and 0.0 < dt_s <= 0.1):
            raise ValueError(f"SafetyLayer: dt_s must be in (0, 0.1] s, got {dt_s!r}")
        self.params = params if params is not None else SafetyParams()
        self.dt_s = float(dt_s)
        self.geometry = geometry if geometry is not None else GEOMETRY
        self.limits = limits
        p, g = self.params, self.geometry
        if p.rod_margin_m >= 0.25 * (g.rod_max_m - g.rod_min_m):
            raise ValueError(
                f"SafetyParams.rod_margin_m = {p.rod_margin_m} must be below a quarter stroke "
                f"({0.25 * (g.rod_max_m - g.rod_min_m):.3f} m)"
            )
        self.leg_min_m = g.rod_min_m + p.rod_margin_m
        self.leg_max_m = g.rod_max_m - p.rod_margin_m
        # Precomputed geometry for the fast inverse kinematics.
        self._qp = np.array(g.platform_joints_m, dtype=float)  # platform frame, world axes
        self._b = np.array(g.base_joints_m, dtype=float)
        self._h0 = float(g.neutral_height_m)
        self._neutral_legs = self._ik(np.zeros(6))
        if np.any(self._neutral_legs < self.leg_min_m) or np.any(
            self._neutral_legs > self.leg_max_m
        ):
            raise ValueError("SafetyLayer: the neutral pose is outside the rod stroke minus margin")
        dt = self.dt_s
        self._pose_lo = np.array(limits.pos_min, dtype=float)
        self._pose_hi = np.array(limits.pos_max, dtype=float)
        self._pose_v = np.array(limits.vel_max, dtype=float)
        self._pose_dv = np.array(limits.acc_max, dtype=float) * dt
        self._pose_a = np.array(limits.acc_max, dtype=float)
        self._pose_a_app = self._pose_a * p.approach_fraction
        self._leg_dv = p.leg_acc_max_mps2 * dt
        self._inv_dt = 1.0 / dt
        self._pose_2a = 2.0 * self._pose_a
        self._app_dv = self._pose_a_app * dt
        self._app_2a = 2.0 * self._pose_a_app
        self._leg_2a = 2.0 * p.leg_acc_max_mps2
        self._tol_pose_v = _TOL * self._pose_v
        self._pose_dv_tol = self._pose_dv * (1.0 + _TOL)
        self._inv_a4 = 1.0 / self._pose_a
        # distances beyond which a braking curve cannot bind (it exceeds the speed limit)
        self._pose_dcrit = (self._pose_v + 0.5 * self._pose_dv) ** 2 / self._pose_2a
        vl = p.leg_vel_max_mps + 0.5 * self._leg_dv
        self._leg_dcrit = vl * vl / self._leg_2a
        self._app_small = float((self._pose_a_app * dt * dt).min())
        self._inf6 = np.full(6, np.inf)
        self._minf6 = np.full(6, -np.inf)
        self._plan_margin = 0.5 * p.rod_margin_m
        self._plan_vmax = 0.995 * p.leg_vel_max_mps
        self._plan_dv = 0.995 * self._leg_dv
        self._s_grid = np.linspace(-1.0, 1.0, 49)[:, None]  # 1/24 steps
        self.counters: dict[str, int] = {}
        self.steps_active: dict[str, int] = {}
        self.events: list[tuple[float, str]] = []
        self.reset()

    # ---------------------------------------------------------------- kinematics (fast paths)
    def _ik(self, pose: F64) -> F64:
        """Leg lengths (6,) of one pose; equals :func:`kinematics.leg_lengths` (tested)."""
        x, y, z, phi, th, psi = pose.tolist()
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(th), math.sin(th)
        cp, sp = math.cos(psi), math.sin(psi)
        # R_w = FLIP T_L FLIP (rows/cols 1, 2 of T_L change sign where one index is flipped).
        r = np.array(
            [
                [ct * cp, -(sf * st * cp - cf * sp), -(cf * st * cp + sf * sp)],
                [-ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                [st, sf * ct, cf * ct],
            ]
        )
        legs = self._qp @ r.T
        legs += (x, -y, self._h0 - z)
        legs -= self._b
        return np.sqrt(np.einsum("ij,ij->i", legs, legs))

    def _fk(self, lengths: F64, guess: F64) -> F64 | None:
        """Forward kinematics near ``guess``: chord-Newton with the Jacobian at ``guess``.

        The limited legs differ from ``IK(guess)`` by at most a few mm, so the fixed Jacobian
        converges in 2-3 iterations to ``fk_tol_m``; falls back to the full
        :func:`kinematics.forward_kinematics`; ``None`` if that fails too.
        """
        p = self.params
        x = guess
        try:
            jac = pose_rate_jacobian(x, self.geometry)
            for _ in range(p.fk_max_iter):
                r = self._ik(x) - lengths
                if float(np.abs(r).max()) <= p.fk_tol_m:
                    return x if bool(np.isfinite(x).all()) else None
                x = x - np.linalg.solve(jac, r)
            pose = forward_kinematics(
                lengths, guess=guess, geom=self.geometry, tol=p.fk_tol_m, max_iter=50
            )
        except (ConvergenceError, ValueError, np.linalg.LinAlgError):
            return None
        return pose if bool(np.isfinite(pose).all()) else None

    # ---------------------------------------------------------------- state
    def reset(self) -> LegCommand:
        """Start a new run parked at neutral (at rest); clears counters, events and e-stop.

        The washout's authority then ramps in over ``engage_ramp_s``.
        """
        self._k = 0
        self._pose = np.zeros(6)
        self._pose_vel = np.zeros(6)
        self._target_prev = np.zeros(6)
        self._legs = self._neutral_legs.copy()
        self._leg_vel = np.zeros(6)
        self._held = np.zeros(6)  # last valid, authority-scaled target (before the gain)
        self._phase = 0.0 if self.params.engage_ramp_s > 0.0 else 1.0
        self._fault = False
        self._park_requested = False
        self._ramp_down_s = self.params.park_ramp_s
        self._estopped = False
        self._active: set[str] = set()
        self.counters = dict.fromkeys(COUNTER_KINDS, 0)
        self.steps_active = dict.fromkeys(COUNTER_KINDS, 0)
        self.events = []
        self._last_cue_t = None
        return LegCommand(self._legs.copy(), np.zeros(6), np.zeros(6))

    @property
    def t_s(self) -> float:
        """Time of the last output (s), ``steps * dt_s``."""
        return self._k * self.dt_s

    @property
    def gain(self) -> float:
        """Current internal engage / park gain in [0, 1]."""
        return _raised_cosine(self._phase)

    @property
    def is_parked(self) -> bool:
        """At neutral and at rest (to 1e-9), gain fully ramped out (or e-stopped at rest)."""
        at_rest = float(np.max(np.abs(self._leg_vel))) <= 1e-9
        if self._estopped:
            return at_rest
        return (
            self._phase <= 0.0
            and at_rest
            and float(np.max(np.abs(self._legs - self._neutral_legs))) <= 1e-9
        )

    def begin_park(self) -> None:
        """Ramp the washout out from now on (end of run) at sub-threshold rates, then hold.

        Further commands are ignored; keep calling :meth:`step` until :attr:`is_parked`.
        Logged in :attr:`events` as ``(t_s, "park")`` (not an intervention, not counted).
        """
        if not self._park_requested:
            self._park_requested = True
            if not self._estopped:
                # Ramp out from where the platform *is* (not from the last target, which it
                # may not have reached: after a fault, a limit or a brake), so the ramp's
                # sub-threshold rates are the platform's rates.
                self._held = self._pose.copy()
                self._target_prev = self._pose.copy()
                self._phase = 1.0
            self._start_ramp_down()
            self.events.append((self.t_s, "park"))

    def estop(self) -> None:
        """Emergency stop: from now on brake all legs to rest (within the stroke) and hold."""
        self.counters["estop"] += 1
        self.steps_active["estop"] += 1
        if not self._estopped:
            self.events.append((self.t_s, "estop"))
        self._estopped = True

    def _start_ramp_down(self) -> None:
        p = self.params
        self._ramp_down_s = park_ramp_s_for(
            self._held, fraction=p.park_rate_fraction, minimum_s=p.park_ramp_s
        )

    def _flag(self, kind: str, on: bool) -> None:
        if on:
            self.steps_active[kind] += 1
            if kind not in self._active:
                self._active.add(kind)
                self.counters[kind] += 1
                self.events.append((self.t_s, kind))
        else:
            self._active.discard(kind)

    # ---------------------------------------------------------------- screening
    def check_cue(self, sample: CueSample) -> bool:
        """Step-mode screening of one cue sample; ``False`` (and counted ``bad_cue``) if bad.

        Bad: non-finite time or values, time not after the last accepted sample, a specific
        force component beyond ``f_bound_mps2`` or a body rate beyond ``omega_bound_rad_s``.
        On ``False`` do not feed the sample to the washout; call ``step(None)`` instead.
        """
        p = self.params
        try:
            t = float(sample.t_s)
            f = np.asarray(sample.f_mps2, dtype=float)
            w = np.asarray(sample.omega_rad_s, dtype=float)
            ok = (
                math.isfinite(t)
                and f.shape == (3,)
                and w.shape == (3,)
                and bool(np.all(np.abs(f) <= p.f_bound_mps2))
                and bool(np.all(np.abs(w) <= p.omega_bound_rad_s))
                and (self._last_cue_t is None or t > self._last_cue_t)
            )
        except (TypeError, ValueError, AttributeError):
            ok = False
        if ok:
            self._last_cue_t = t
        self._flag("bad_cue", not ok)
        return ok

    _last_cue_t: float | None = None
    _unstuck: bool = False

    # ---------------------------------------------------------------- the step
    def step(self, cmd: PoseCommand | None, authority: float = 1.0) -> LegCommand:
        """Advance one period with pose command ``cmd``; never raises.

        Parameters
        ----------
        cmd : PoseCommand or None
            The washout's command; ``None`` or non-finite values are a fault (hold, wash back
            to park, counted).
        authority : float
            Extra scale on the command in [0, 1] (e.g. :func:`engage_profile`); non-finite or
            out-of-range values are clipped (``nan`` -> 0) and counted.

        Returns
        -------
        LegCommand
        """
        try:
            return self._step(cmd, authority)
        except Exception:  # pragma: no cover - defensive: the layer must never raise
            return self._safe_fallback()

    def _screen(self, cmd: PoseCommand | None) -> F64 | None:
        if cmd is None:
            self._flag("none_cmd", True)
            self._flag("nonfinite_cmd", False)
            return None
        self._flag("none_cmd", False)
        try:
            pose = np.asarray(cmd.pose, dtype=float)
            ok = (
                pose.shape == (6,)
                and bool(np.isfinite(pose).all())
                and bool(np.isfinite(np.asarray(cmd.vel, dtype=float)).all())
                and bool(np.isfinite(np.asarray(cmd.acc, dtype=float)).all())
            )
        except (TypeError, ValueError, AttributeError):
            ok = False
        self._flag("nonfinite_cmd", not ok)
        return pose if ok else None

    def _step(self, cmd: PoseCommand | None, authority: float) -> LegCommand:
        p, dt = self.params, self.dt_s
        self._k += 1
        self._unstuck = False

        # 1. screening, authority and the engage / park gain
        try:
            auth = float(authority)
        except (TypeError, ValueError):
            auth = math.nan
        bad_auth = not (0.0 <= auth <= 1.0)
        self._flag("bad_authority", bad_auth)
        if bad_auth:
            auth = min(max(auth, 0.0), 1.0) if math.isfinite(auth) else 0.0
        if self._park_requested or self._estopped:
            # commands are ignored while parking / stopped: a missing one is no fault
            pose_cmd = None
            self._flag("none_cmd", False)
            self._flag("nonfinite_cmd", False)
        else:
            pose_cmd = self._screen(cmd)
        if pose_cmd is None and not (self._park_requested or self._estopped or self._fault):
            self._fault = True
            self._start_ramp_down()
        if pose_cmd is not None:
            self._fault = False
            if self._phase < 1.0:
                self._phase = (
                    1.0 if p.engage_ramp_s <= 0.0 else min(1.0, self._phase + dt / p.engage_ramp_s)
                )
            # clip absurd finite values first so no arithmetic below can overflow
            inside = np.minimum(np.maximum(pose_cmd, self._pose_lo), self._pose_hi)
            held_clipped = bool((pose_cmd != inside).any())
            self._held = inside * auth if auth != 1.0 else inside
        else:
            self._phase = max(0.0, self._phase - dt / self._ramp_down_s)
            held_clipped = False
        self._flag("fault_hold", self._fault and not self._park_requested)
        target = self._held * _raised_cosine(self._phase)

        leg_flags = (False, False, False)
        if self._estopped:
            legs_des_vel = self._estop_velocity()
            pose_flags = (False, False, False)
        else:
            # 2. pose stage: Table 4, then the legs' limits, both in pose space
            v_pose, pose_flags, lo_b, hi_b = self._pose_stage(target)
            pose_new = self._pose + v_pose * dt
            legs_des = self._ik(pose_new)
            v_pose, legs_des, leg_flags = self._leg_aware_stage(v_pose, legs_des, lo_b, hi_b)
            if leg_flags[0] or leg_flags[1] or leg_flags[2]:
                pose_new = self._pose + v_pose * dt
            legs_des_vel = (legs_des - self._legs) / dt
        self._target_prev = target
        self._flag("pose_pos_limit", pose_flags[0] or held_clipped)
        self._flag("pose_vel_limit", pose_flags[1])
        self._flag("pose_acc_limit", pose_flags[2])
        self._flag("rod_brake", leg_flags[0])
        self._flag("leg_vel_limit", leg_flags[1])
        self._flag("leg_acc_limit", leg_flags[2])
        self._flag("unstick", self._unstuck)

        # 3. leg stage (rods)
        v_new, changed = self._leg_stage(legs_des_vel)
        legs_new = self._legs + v_new * dt
        low, high = self.leg_min_m, self.leg_max_m
        clipped = np.minimum(np.maximum(legs_new, low), high)
        clip = bool((clipped != legs_new).any())
        self._flag("rod_clip", clip)
        if clip:
            legs_new = clipped
            v_new = (legs_new - self._legs) / dt

        # commanded pose
        if self._estopped or changed or clip:
            guess = self._pose + self._pose_vel * dt if self._estopped else pose_new
            fk = self._fk(legs_new, guess)
            self._flag("fk_fail", fk is None)
            pose_out = fk if fk is not None else guess
        else:
            self._flag("fk_fail", False)
            pose_out = pose_new
        self._pose_vel = (pose_out - self._pose) / dt
        self._pose = pose_out
        leg_acc = (v_new - self._leg_vel) / dt
        self._leg_vel = v_new
        self._legs = legs_new
        return LegCommand(legs_new.copy(), v_new.copy(), pose_out.copy(), leg_acc)

    def _pose_stage(self, target: F64) -> tuple[F64, tuple[bool, bool, bool], F64, F64]:
        """Track ``target`` within Table 4.

        Returns the new pose velocity, the (pos, vel, acc) activity flags and the velocity
        bounds (lo, hi) of this step.
        """
        inv_dt = self._inv_dt
        x, v = self._pose, self._pose_vel
        err = self._target_prev - x
        aerr = np.abs(err)
        if float(aerr.max()) <= self._app_small:  # tracking: the correction is dead-beat
            v_des = (target - x) * inv_dt
        else:
            corr = np.minimum(aerr * inv_dt, _brake_fast(aerr, self._app_dv, self._app_2a, inv_dt))
            v_des = (target - self._target_prev) * inv_dt + np.copysign(corr, err)
        d_hi, d_lo = self._pose_hi - x, x - self._pose_lo
        if bool(((d_hi < self._pose_dcrit) | (d_lo < self._pose_dcrit)).any()):
            wall_hi = _brake_fast(d_hi, self._pose_dv, self._pose_2a, inv_dt)
            wall_lo = -_brake_fast(d_lo, self._pose_dv, self._pose_2a, inv_dt)
        else:  # every box face farther than the braking distance from top speed
            wall_hi, wall_lo = self._inf6, self._minf6
        hi = np.minimum(np.minimum(self._pose_v, v + self._pose_dv), wall_hi)
        lo = np.maximum(np.maximum(-self._pose_v, v - self._pose_dv), wall_lo)
        hi = np.maximum(lo, hi)
        # wall bounds have priority if rounding ever makes the bounds contradict
        v_new = np.minimum(np.maximum(np.minimum(np.maximum(v_des, lo), hi), wall_lo), wall_hi)
        tol_v = self._tol_pose_v
        f_vel = bool((np.abs(v_des) > self._pose_v + tol_v).any())
        f_acc = bool((np.abs(v_des - v) > self._pose_dv_tol).any())
        f_pos = bool(((v_des > wall_hi + tol_v) | (v_des < wall_lo - tol_v)).any())
        return v_new, (f_pos, f_vel, f_acc), lo, hi

    def _leg_aware_stage(
        self, v_a: F64, legs_a: F64, lo_b: F64, hi_b: F64
    ) -> tuple[F64, F64, tuple[bool, bool, bool]]:
        """Keep the Table 4 pose velocity ``v_a`` within the legs' limits, in pose space.

        Conditions on a candidate pose velocity (leg rates ``ldot`` by exact IK):

        * rod end stops: stopping is planned as proportional braking of the pose velocity
          (all DOF reach rest together) within Table 4's accelerations and
          ``rod_brake_acc_mps2`` per leg, taking ``T = max(max_j |v_j| / a_j,
          max_i |ldot_i| / a_rod)``; leg i then travels about ``ldot_i (dt + T / 2)``, which
          must fit before its end stop (minus half the margin);
        * leg speed ``|ldot| <= leg_vel_max`` and leg acceleration
          ``|ldot - ldot_prev| <= leg_acc_max dt`` (each with 0.5 % headroom).

        If ``v_a`` fails, the velocity is taken on the path from the hardest proportional
        braking Table 4 allows, through the planned braking continuation of the current
        velocity, to ``v_a`` (grid of 1/24 per segment, leg rates interpolated linearly), as
        far towards ``v_a`` as satisfies every condition (else the rod condition alone). All
        points of that path obey Table 4, so braking is direction-preserving and the pose stays
        within Table 4; the leg stage after this is only a backstop.

        Returns the pose velocity, its leg lengths and flags (rod, leg speed, leg acc).
        """
        dt, inv_dt = self.dt_s, self._inv_dt
        legs, lv_prev = self._legs, self._leg_vel
        lo, hi = self.leg_min_m + self._plan_margin, self.leg_max_m - self._plan_margin
        inv_a4, a_rod = self._inv_a4, self.params.rod_brake_acc_mps2
        vmax, dvmax = self._plan_vmax, self._plan_dv
        lv_a = (legs_a - legs) * inv_dt
        t_a = max(float((np.abs(v_a) * inv_a4).max()), float(np.abs(lv_a).max()) / a_rod)
        g = legs + lv_a * (dt + 0.5 * t_a)
        # a leg already inside the planning band (between the margin and half of it) may
        # always move back inwards; without that, a platform that came to rest in the band
        # (the linear plan missed some curvature) could find no admissible velocity at all
        # and stay stuck there, never parking
        f_rod = not bool((((g >= lo) | (lv_a >= 0.0)) & ((g <= hi) | (lv_a <= 0.0))).all())
        f_vel = float(np.abs(lv_a).max()) > vmax
        f_acc = float(np.abs(lv_a - lv_prev).max()) > dvmax
        if not (f_rod or f_vel or f_acc):
            return v_a, legs_a, (False, False, False)
        v = self._pose_vel
        t4 = float((np.abs(v) * inv_a4).max())
        t0 = max(t4, float(np.abs(lv_prev).max()) / a_rod)
        v_b = v * max(0.0, 1.0 - dt / t0) if t0 > 0.0 else np.zeros(6)
        v_c = v * max(0.0, 1.0 - dt / t4) if t4 > 0.0 else np.zeros(6)
        v_b = np.minimum(np.maximum(v_b, lo_b), hi_b)
        v_c = np.minimum(np.maximum(v_c, lo_b), hi_b)
        x = self._pose
        lv_b = (self._ik(x + v_b * dt) - legs) * inv_dt
        lv_c = (self._ik(x + v_c * dt) - legs) * inv_dt
        # candidates: s in [-1, 0] from v_c to v_b, s in [0, 1] from v_b to v_a
        s = self._s_grid
        vv = np.where(s >= 0.0, v_b + s * (v_a - v_b), v_b - s * (v_c - v_b))
        lv = np.where(s >= 0.0, lv_b + s * (lv_a - lv_b), lv_b - s * (lv_c - lv_b))
        tt = np.maximum((np.abs(vv) * inv_a4).max(axis=1), np.abs(lv).max(axis=1) / a_rod)
        gg = legs + lv * (dt + 0.5 * tt[:, None])
        ok_rod = (((gg >= lo) | (lv >= 0.0)) & ((gg <= hi) | (lv <= 0.0))).all(axis=1)
        ok = ok_rod & (np.abs(lv).max(axis=1) <= vmax)
        ok &= np.abs(lv - lv_prev).max(axis=1) <= dvmax
        if bool(ok.any()):
            k = int(np.flatnonzero(ok)[-1])
        elif bool(ok_rod.any()):
            k = int(np.flatnonzero(ok_rod)[-1])
        else:
            k = 0
        v_new = vv[k].copy()
        if (
            (self._park_requested or self._fault)
            and float(np.abs(v_new).max()) <= 1e-12
            and float(np.abs(v_a).max()) > 1e-12
        ):
            # Stuck at rest while parking (or washing back after a fault): every step along
            # the request would first push some leg further into the planning band (the
            # request is per-DOF, not a straight line in leg space). Move every leg straight
            # back towards its neutral length instead, gently (fastest leg 5 mm/s, within every
            # limit); the normal path resumes once the legs are out of the band.
            # (During the ride, resting against a limit the washout pushes into is correct.)
            v_new = self._unstick(x, lo_b, hi_b, lv_prev)
        return v_new, self._ik(x + v_new * dt), (f_rod, f_vel, f_acc)

    def _unstick(self, x: F64, lo_b: F64, hi_b: F64, lv_prev: F64) -> F64:
        """Pose velocity moving all legs linearly towards neutral, within every bound."""
        dl = self._neutral_legs - self._legs
        if float(np.abs(dl).max()) <= 1e-9:
            return np.zeros(6)
        try:
            v_dir = np.linalg.solve(pose_rate_jacobian(x, self.geometry), dl)
        except np.linalg.LinAlgError:
            return np.zeros(6)
        if not bool(np.isfinite(v_dir).all()):
            return np.zeros(6)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(v_dir > 0.0, hi_b, lo_b)
            s_pose = np.where(v_dir != 0.0, bound / v_dir, np.inf)
        s = float(np.min(s_pose))
        amax = float(np.abs(dl).max())
        s = min(s, self._plan_vmax / amax, self._plan_dv / amax, _UNSTICK_LEG_SPEED_MPS / amax)
        if float(np.abs(lv_prev).max()) > 0.0:
            return np.zeros(6)  # only from rest: the leg-acc bound above assumes lv_prev = 0
        self._unstuck = True
        return v_dir * max(0.0, s)

    def _estop_velocity(self) -> F64:
        v = self._leg_vel
        vmax = float(np.abs(v).max())
        if vmax <= 0.0:
            return np.zeros(6)
        return v * max(0.0, 1.0 - self.params.estop_acc_mps2 * self.dt_s / vmax)

    def _leg_stage(self, v_des: F64) -> tuple[F64, bool]:
        """Limit the desired leg velocities; returns them and whether anything was limited."""
        p, inv_dt = self.params, self._inv_dt
        legs, v = self._legs, self._leg_vel
        vmax, dv = p.leg_vel_max_mps, self._leg_dv
        d_hi, d_lo = self.leg_max_m - legs, legs - self.leg_min_m
        if bool(((d_hi < self._leg_dcrit) | (d_lo < self._leg_dcrit)).any()):
            wall_hi = _brake_fast(d_hi, dv, self._leg_2a, inv_dt)
            wall_lo = -_brake_fast(d_lo, dv, self._leg_2a, inv_dt)
        else:  # every leg farther than the braking distance from top speed
            wall_hi, wall_lo = self._inf6, self._minf6
        hi = np.minimum(np.minimum(vmax, v + dv), wall_hi)
        lo = np.maximum(np.maximum(-vmax, v - dv), wall_lo)
        hi = np.maximum(lo, hi)
        tol = _TOL * vmax
        if bool(((v_des <= hi + tol) & (v_des >= lo - tol)).all()):
            self._flag("leg_backstop", False)
            return np.minimum(np.maximum(v_des, lo), hi), False
        self._flag("leg_backstop", True)
        # one common scale on the velocity change of the legs whose current velocity is
        # feasible; a leg that must brake (current velocity above its curve) is clipped alone
        delta = v_des - v
        feasible = (v <= hi) & (v >= lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(delta > 0.0, hi - v, lo - v)
            s_i = np.where(feasible & (np.abs(delta) > 0.0), room / delta, 1.0)
        s = min(max(float(s_i.min()), 0.0), 1.0)
        v_new = np.minimum(np.maximum(v + s * delta, lo), hi)
        # the walls win over everything else (only matters if rounding made bounds cross)
        v_new = np.minimum(np.maximum(v_new, wall_lo), wall_hi)
        return v_new, True

    def _safe_fallback(self) -> LegCommand:  # pragma: no cover - defensive
        """If anything unexpected happened: brake the legs along the curves and hold."""
        self._estopped = True
        try:
            v_new, _ = self._leg_stage(self._estop_velocity())
            legs_new = np.clip(self._legs + v_new * self.dt_s, self.leg_min_m, self.leg_max_m)
            v_new = (legs_new - self._legs) / self.dt_s
            self._legs, self._leg_vel = legs_new, v_new
        except Exception:
            v_new = np.zeros(6)
        return LegCommand(self._legs.copy(), v_new.copy(), self._pose.copy())
