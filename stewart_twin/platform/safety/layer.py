"""The safety layer: screening, then the pose stage, the leg planner and the leg backstop.

One :meth:`SafetyLayer.step` (period ``dt_s``):

1. **Screening.** A ``None`` or non-finite command (pose, vel or acc) is a fault for the
   :class:`~.park.ParkScheduler`, which also ramps the washout in after :meth:`reset` and out
   after :meth:`begin_park`.
2. **Pose stage** (:class:`~.pose_stage.PoseStage`): ``gain * authority * cmd.pose`` clipped
   to and tracked within Table 4.
3. **Leg planner** (:class:`~.leg_stage.LegPlanner`): the pose velocity slowed down along its
   direction until every leg keeps its speed, acceleration and room to stop.
4. **Leg backstop** (:class:`~.leg_stage.LegBackstop`): per-leg limits that hold exactly; when
   it acts the commanded pose is the forward kinematics of the limited legs.

Emergency stop: after :meth:`SafetyLayer.estop` every leg velocity decays linearly to zero, all
legs together (the fastest at ``estop_acc_mps2``), still under the braking curves; then the
platform holds still until :meth:`SafetyLayer.reset`.

Leg velocity output: ``vel_mps`` is the backward difference of the commanded lengths. A servo
that extrapolates ``l + v tau`` for ``tau < dt`` stays inside the rod stroke as long as
``rod_margin_m >= leg_vel_max_mps * dt`` (0.02 m >= 0.01 m by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from stewart_twin.core.errors import ConvergenceError
from stewart_twin.core.limits import TABLE4, WorkspaceLimits
from stewart_twin.core.numeric import all_finite
from stewart_twin.cues.base import CueSample
from stewart_twin.cues.validation import CueBounds, sample_ok
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    forward_kinematics,
    leg_lengths,
    pose_leg_lengths,
)
from stewart_twin.platform.safety.leg_stage import (
    LegBackstop,
    LegPlanner,
    backstop_step,
    plan_velocity,
)
from stewart_twin.platform.safety.monitor import InterventionLog
from stewart_twin.platform.safety.params import SafetyParams
from stewart_twin.platform.safety.park import ParkScheduler
from stewart_twin.platform.safety.pose_stage import PoseStage, pose_velocity
from stewart_twin.washout.base import PoseCommand

F64 = NDArray[np.float64]

__all__ = ["LegCommand", "SafetyLayer"]


@dataclass(frozen=True)
class LegCommand:
    """Leg set-points of one step: the safety layer's output and the loop's servo command.

    Attributes
    ----------
    lengths_m : ndarray (6,)
        Leg-length set-points (m), inside the rod stroke minus the margin.
    vel_mps : ndarray (6,)
        Leg velocities (m/s): ``lengths_m`` of this step minus those of the previous step,
        over ``dt_s``; feed-forward for the servos.
    pose : ndarray (6,) or None
        Pose actually commanded after limiting (forward kinematics of ``lengths_m``), relative
        to neutral, aircraft convention (m, rad).
    acc_mps2 : ndarray (6,)
        Leg accelerations (m/s^2): change of ``vel_mps`` over ``dt_s``; within
        ``leg_acc_max_mps2`` (for an acceleration / force feed-forward).
    """

    lengths_m: F64
    vel_mps: F64
    pose: F64 | None = None
    acc_mps2: F64 = field(default_factory=lambda: np.zeros(6))


_STEP_KINDS = (
    "bad_authority",
    "none_cmd",
    "nonfinite_cmd",
    "fault_hold",
    "pose_pos_limit",
    "pose_vel_limit",
    "pose_acc_limit",
    "rod_brake",
    "leg_vel_limit",
    "leg_acc_limit",
    "unstick",
    "leg_backstop",
    "rod_clip",
    "fk_fail",
)
"""The interventions one :meth:`SafetyLayer.step` decides, in the order they are logged."""


def _screen(cmd: PoseCommand | None) -> F64 | None:
    """The command's pose if the command is complete and finite, else ``None``."""
    try:
        pose = np.asarray(cmd.pose, dtype=float)  # type: ignore[union-attr]
        vel = np.asarray(cmd.vel, dtype=float).ravel()  # type: ignore[union-attr]
        acc = np.asarray(cmd.acc, dtype=float).ravel()  # type: ignore[union-attr]
        ok = pose.shape == (6,) and all_finite(pose) and all_finite(vel) and all_finite(acc)
    except (TypeError, ValueError, AttributeError):
        ok = False
    return pose if ok else None


@njit(cache=True)
def limit_step(
    x: F64,
    v: F64,
    target_prev: F64,
    target: F64,
    legs: F64,
    lv_prev: F64,
    dt: float,
    ik_args: tuple[F64, F64, float],
    pose_args: tuple,
    plan_args: tuple,
    backstop_args: tuple,
) -> tuple[F64, F64, F64, tuple[bool, ...], bool]:
    """Pose stage, leg planner and leg backstop of one step, compiled from their kernels.

    From pose ``x``, pose velocity ``v``, legs ``legs`` moving at ``lv_prev`` towards
    ``target``: the pose reached (before any forward kinematics of limited legs), the leg
    lengths and velocities, the flags (pose position, velocity, acceleration; rod brake, leg
    speed, leg acceleration; backstop, rod clip), and whether the platform is stuck at rest
    (:meth:`LegPlanner.limit` may then move it towards neutral instead). After the state come
    the step ``dt`` (s), the geometry's ``ik_args`` and the stages'
    ``kernel_args``.
    """
    v_a, f_pos, f_vel, f_acc, lo_b, hi_b = pose_velocity(x, v, target_prev, target, *pose_args)
    legs_a = pose_leg_lengths(x + v_a * dt, *ik_args)
    v_plan, legs_des, f_rod, f_lv, f_la, stuck = plan_velocity(
        x, v, legs, lv_prev, v_a, legs_a, lo_b, hi_b, ik_args, *plan_args
    )
    pose_new = x + v_plan * dt
    legs_new, v_new, changed, clip = backstop_step(
        legs, lv_prev, (legs_des - legs) / dt, *backstop_args
    )
    return pose_new, legs_new, v_new, (f_pos, f_vel, f_acc, f_rod, f_lv, f_la, changed, clip), stuck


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
        self.params = p = params if params is not None else SafetyParams()
        self.dt_s = dt = float(dt_s)
        self.geometry = g = geometry if geometry is not None else GEOMETRY
        self.limits = limits
        if p.rod_margin_m >= 0.25 * (g.rod_max_m - g.rod_min_m):
            raise ValueError(
                f"SafetyParams.rod_margin_m = {p.rod_margin_m} must be below a quarter stroke "
                f"({0.25 * (g.rod_max_m - g.rod_min_m):.3f} m)"
            )
        self.leg_min_m = g.rod_min_m + p.rod_margin_m
        self.leg_max_m = g.rod_max_m - p.rod_margin_m
        self._neutral_legs = leg_lengths(np.zeros(6), g)
        if np.any(self._neutral_legs < self.leg_min_m) or np.any(
            self._neutral_legs > self.leg_max_m
        ):
            raise ValueError("SafetyLayer: the neutral pose is outside the rod stroke minus margin")
        self._cue_bounds = CueBounds(p.f_bound_mps2, p.omega_bound_rad_s)
        self.pose_stage = PoseStage(limits, dt, p.approach_fraction)
        self.planner = LegPlanner(
            p,
            dt,
            g,
            self.pose_stage.inv_a,
            self.leg_min_m,
            self.leg_max_m,
            self._neutral_legs,
        )
        self.backstop = LegBackstop(p, dt, self.leg_min_m, self.leg_max_m)
        self.park = ParkScheduler(p, dt)
        self.log = InterventionLog()
        self.reset()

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
        self._estopped = False
        self._last_cue_t: float | None = None
        self.park.reset()
        self.log.reset()
        return LegCommand(self._legs.copy(), np.zeros(6), np.zeros(6))

    @property
    def counters(self) -> dict[str, int]:
        """Episodes (onsets) per intervention kind (:data:`COUNTER_KINDS`)."""
        return self.log.counters

    @property
    def steps_active(self) -> dict[str, int]:
        """Steps on which each intervention kind was active."""
        return self.log.steps_active

    @property
    def events(self) -> list[tuple[float, str]]:
        """``(t_s, kind)`` at each onset, and ``(t_s, "park")`` / ``(t_s, "estop")``."""
        return self.log.events

    @property
    def t_s(self) -> float:
        """Time of the last output (s), ``steps * dt_s``."""
        return self._k * self.dt_s

    @property
    def gain(self) -> float:
        """Current internal engage / park gain in [0, 1]."""
        return self.park.gain

    @property
    def is_parked(self) -> bool:
        """At neutral and at rest (to 1e-9), gain fully ramped out (or e-stopped at rest)."""
        at_rest = float(np.max(np.abs(self._leg_vel))) <= 1e-9
        if self._estopped:
            return at_rest
        return (
            self.park.phase <= 0.0
            and at_rest
            and float(np.max(np.abs(self._legs - self._neutral_legs))) <= 1e-9
        )

    def begin_park(self) -> None:
        """Ramp the washout out from now on (end of run) at sub-threshold rates, then hold.

        Further commands are ignored; keep calling :meth:`step` until :attr:`is_parked`.
        Logged in :attr:`events` as ``(t_s, "park")`` (not an intervention, not counted).
        """
        if self.park.park_requested:
            return
        if self._estopped:
            self.park.begin_park(None)
        else:
            self.park.begin_park(self._pose)
            self._target_prev = self._pose.copy()
        self.log.mark(self.t_s, "park")

    def estop(self) -> None:
        """Emergency stop: from now on brake all legs to rest (within the stroke) and hold."""
        self.counters["estop"] += 1
        self.steps_active["estop"] += 1
        if not self._estopped:
            self.log.mark(self.t_s, "estop")
        self._estopped = True

    def _flag(self, kind: str, on: bool) -> None:
        self.log.flags((kind,), (on,), self.t_s)

    # ---------------------------------------------------------------- screening
    def check_cue(self, sample: CueSample) -> bool:
        """Step-mode screening of one cue sample; ``False`` (and counted ``bad_cue``) if bad.

        Bad (:func:`stewart_twin.cues.validation.sample_ok`): non-finite time or values, time
        not after the last accepted sample, a specific force component beyond
        ``f_bound_mps2`` or a body rate beyond ``omega_bound_rad_s``. On ``False`` do not feed
        the sample to the washout; call ``step(None)`` instead.
        """
        ok = sample_ok(sample, self._last_cue_t, self._cue_bounds)
        if ok:
            self._last_cue_t = float(sample.t_s)
        self._flag("bad_cue", not ok)
        return ok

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

    @staticmethod
    def _authority(authority: float) -> tuple[float, bool]:
        """The authority clipped to [0, 1] (``nan`` -> 0), and whether it had to be."""
        try:
            auth = float(authority)
        except (TypeError, ValueError):
            auth = math.nan
        bad = not (0.0 <= auth <= 1.0)
        if bad:
            auth = min(max(auth, 0.0), 1.0) if math.isfinite(auth) else 0.0
        return auth, bad

    def _target(
        self, cmd: PoseCommand | None, auth: float
    ) -> tuple[F64, bool, tuple[bool, bool, bool]]:
        """Screening and the park scheduler: this step's target pose, whether it was clipped,
        and the ``none_cmd``, ``nonfinite_cmd`` and ``fault_hold`` flags."""
        park = self.park
        if park.park_requested or self._estopped:
            # commands are ignored while parking / stopped: a missing one is no fault
            pose_cmd = None
            none_cmd = nonfinite = False
        else:
            pose_cmd = None if cmd is None else _screen(cmd)
            none_cmd = cmd is None
            nonfinite = cmd is not None and pose_cmd is None
        held_clipped = False
        if pose_cmd is not None:
            # clip absurd finite values first so no arithmetic below can overflow
            inside, held_clipped = self.pose_stage.clip(pose_cmd)
            pose_cmd = inside * auth if auth != 1.0 else inside
        target = park.target(pose_cmd, self._estopped)
        return target, held_clipped, (none_cmd, nonfinite, park.fault and not park.park_requested)

    def _step(self, cmd: PoseCommand | None, authority: float) -> LegCommand:
        dt = self.dt_s
        self._k += 1
        auth, bad_authority = self._authority(authority)
        target, held_clipped, cmd_flags = self._target(cmd, auth)
        unstuck = False
        if self._estopped:
            stop_vel = self.backstop.estop_velocity(self._leg_vel)
            legs_new, v_new, changed, clip = self.backstop.step(self._legs, self._leg_vel, stop_vel)
            limits = (False, False, False, False, False, False, changed, clip)
            pose_new = self._pose + self._pose_vel * dt  # the guess of the FK below
        else:
            pose_new, legs_new, v_new, limits, stuck = limit_step(
                self._pose,
                self._pose_vel,
                self._target_prev,
                target,
                self._legs,
                self._leg_vel,
                dt,
                self.geometry.ik_args,
                self.pose_stage.kernel_args,
                self.planner.kernel_args,
                self.backstop.kernel_args,
            )
            if stuck and (self.park.park_requested or self.park.fault):
                pose_new, legs_new, v_new, limits, unstuck = self._step_towards_neutral(target)
        self._target_prev = target
        changed, clip = limits[6], limits[7]

        # commanded pose
        fk_fail = False
        if self._estopped or changed or clip:
            fk = self._fk(legs_new, pose_new)
            fk_fail = fk is None
            pose_out = fk if fk is not None else pose_new
        else:
            pose_out = pose_new
        self.log.flags(
            _STEP_KINDS,
            (
                bad_authority,
                *cmd_flags,
                limits[0] or held_clipped,
                *limits[1:6],
                unstuck,
                changed,
                clip,
                fk_fail,
            ),
            self.t_s,
        )
        self._pose_vel = (pose_out - self._pose) / dt
        self._pose = pose_out
        leg_acc = (v_new - self._leg_vel) / dt
        self._leg_vel = v_new
        self._legs = legs_new
        return LegCommand(legs_new.copy(), v_new.copy(), pose_out.copy(), leg_acc)

    def _step_towards_neutral(self, target: F64) -> tuple[F64, F64, F64, tuple[bool, ...], bool]:
        """:func:`limit_step` stage by stage for a platform stuck at rest while parking or
        washing back after a fault, with :meth:`LegPlanner.limit`'s move towards neutral."""
        dt = self.dt_s
        v_pose, pose_flags, lo_b, hi_b = self.pose_stage.velocity(
            self._pose, self._pose_vel, self._target_prev, target
        )
        legs_des = leg_lengths(self._pose + v_pose * dt, self.geometry)
        plan = self.planner.limit(
            self._pose,
            self._pose_vel,
            self._legs,
            self._leg_vel,
            v_pose,
            legs_des,
            lo_b,
            hi_b,
            may_unstick=True,
        )
        pose_new = self._pose + plan.pose_vel * dt
        legs_des_vel = (plan.legs - self._legs) / dt
        legs_new, v_new, changed, clip = self.backstop.step(self._legs, self._leg_vel, legs_des_vel)
        limits = (*pose_flags, *plan.flags, changed, clip)
        return pose_new, legs_new, v_new, limits, plan.unstuck

    def _fk(self, lengths: F64, guess: F64) -> F64 | None:
        """Pose of the limited legs near ``guess`` (chord Newton first); ``None`` on failure."""
        p = self.params
        try:
            pose = forward_kinematics(
                lengths,
                guess=guess,
                geom=self.geometry,
                tol=p.fk_tol_m,
                max_iter=50,
                chord_iter=p.fk_max_iter,
            )
        except (ConvergenceError, ValueError):
            return None
        return pose if bool(np.isfinite(pose).all()) else None

    def _safe_fallback(self) -> LegCommand:  # pragma: no cover - defensive
        """If anything unexpected happened: brake the legs along the curves and hold."""
        self._estopped = True
        try:
            stop_vel = self.backstop.estop_velocity(self._leg_vel)
            legs_new, _, _, _ = self.backstop.step(self._legs, self._leg_vel, stop_vel)
            v_new = (legs_new - self._legs) / self.dt_s
            self._legs, self._leg_vel = legs_new, v_new
        except Exception:
            v_new = np.zeros(6)
        return LegCommand(self._legs.copy(), v_new.copy(), self._pose.copy())
