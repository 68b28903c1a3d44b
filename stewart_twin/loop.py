"""The closed loop, in one place: cues -> washout -> legs -> MuJoCo twin -> head IMU -> score.

Data flow of :func:`run_closed_loop`
------------------------------------
1. Aircraft cues (uniform at the washout rate, 100 Hz default) are perceived with the
   vestibular model: the *reference* (:func:`stewart_twin.perception.vestibular.perceive`, adapted).
2. Each washout period ``k`` the washout gets cue sample ``k`` and returns a pose command.
3. :class:`LegStage` (the single place where a pose becomes leg commands; the safety layer of
   :mod:`stewart_twin.platform.safety` sits inside it when installed) turns it into leg lengths
   and leg velocities via inverse kinematics and the pose-rate Jacobian.
4. Between washout samples the twin runs at its own rate (1 kHz) in one ``step(m)`` call: the
   twin extrapolates the leg-length set-point with the commanded leg velocity,
   ``l(t_k + tau) = l_k + v_k tau``, and feeds the velocity forward, so the servo sees a ramp
   rather than a 100 Hz staircase (no per-1 kHz-step Python in this loop).
5. The twin's head IMU (specific force and body rate, aircraft axes) is sampled at the washout
   instants: ``sim[k]`` is the state at ``t_k``, i.e. before command ``k`` acts (the command is
   computed from the cue at ``t_k`` and applied over ``[t_k, t_k + dt)``).
6. The measured head motion is perceived with the same vestibular model (the *perceived
   simulator*) and scored against the reference (:mod:`stewart_twin.perception.scoring`).

Commanded leg limits are checked on the 1 kHz set-point trace ``l_k + v_k tau``; measured legs,
actuator forces and the closed-chain error at the washout instants (100 Hz).

Engage and park: the safety layer ramps the washout's authority in over its ``engage_ramp_s``
from the parked neutral pose (at once when the washout's first command is that pose). After
the last cue sample the loop calls ``begin_park()`` and keeps stepping the layer (no command:
the washout is not stepped, the layer ignores commands while parking) and the twin until the
layer reports ``is_parked``: a raised-cosine ramp from
the pose the platform actually holds, at most half the Table 1 thresholds. This tail is not
scored and not in ``timeseries.csv`` (one row per cue sample); it is in the leg-limit, force
and saturation metrics, and summarised in ``metrics.json["park"]`` (parked, duration, peak head
rate over the Table 1 threshold after the tail's first second, which still carries the run's
own motion). ``safety`` holds episodes per intervention kind (plus ``actuator_saturation``:
washout-rate samples with an actuator at >= 99.9 % of its forcerange, and
``washout_exception`` if any), ``safety_steps_active`` the steps each was active, and
``safety_washout_phase`` the layer's activity on the washout's commands alone (cue record, no
park ramp): steps with any intervention, their share, and the steps per kind.

State fed to the MPC: by default the MPC runs on **its own prediction** of the platform state (the
pose it commanded, integrated by its own model), not an oracle and not the twin's state. With
``LoopConfig(feed_measurement=True)`` a washout that has ``observe(pose, vel)`` gets the twin's
measured pose and pose rate (:func:`measured_pose_rate`) each period instead. That is off by default
because re-synchronising a position-command generator to the measured position integrates the
servo's tracking error (static sag, servo lag) into the commands, so zero cues drift (numbers in
docs/design-notes.md). The choice is recorded in ``metrics.json`` under ``solver.state_source``.

Compute only: nothing here writes files or imports plotting or logging.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numba import njit
from numpy.typing import NDArray

from stewart_twin.core.errors import UserError
from stewart_twin.core.limits import DOF_NAMES, TABLE4, WorkspaceLimits
from stewart_twin.core.numeric import clip_value
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.cues.validation import validate_cues
from stewart_twin.perception import scoring
from stewart_twin.perception.vestibular import TABLE1, perceive
from stewart_twin.platform import kinematics
from stewart_twin.platform.head import HEAD_OFFSET_AIRCRAFT_M, head_motion
from stewart_twin.platform.safety import LegCommand, SafetyLayer
from stewart_twin.registry import DEFAULT_WASHOUT_DT_S, make_washout
from stewart_twin.washout.base import PoseCommand, Washout

F64 = NDArray[np.float64]

# --------------------------------------------------------------------------------------------
# Pose -> legs: the single place where the safety layer slots in
# --------------------------------------------------------------------------------------------


class _SafetyLike(Protocol):
    counters: dict[str, int]

    def reset(self) -> None: ...

    def step(self, cmd: PoseCommand | None) -> Any: ...


@njit(cache=True)
def _servo_velocity(vel_mps: F64, acc_mps2: F64, half_dt_s: float, limit_mps: float) -> F64:
    """``vel + acc dt / 2`` clipped to ``+-limit`` (m/s): :meth:`LegStage._sample_velocity`."""
    out = np.empty(vel_mps.shape[0])
    for i in range(vel_mps.shape[0]):
        out[i] = clip_value(vel_mps[i] + half_dt_s * acc_mps2[i], -limit_mps, limit_mps)
    return out


class LegStage:
    """Pose command -> leg command: the safety layer when installed, else plain IK.

    Parameters
    ----------
    dt_s : float
        Washout period (s).
    safety : object, optional
        A safety layer (``reset()``, ``step(cmd) -> LegCommand-like``, ``.counters``). When
        ``None`` and ``use_safety`` is true, :class:`stewart_twin.platform.safety.SafetyLayer` is
        used
        if that module exists.
    use_safety : bool
        ``False`` forces plain inverse kinematics (for tests of the raw chain).
    vel_limit_mps : float
        Without a safety layer, leg velocities are clipped to this (m/s) and lengths to the rod
        stroke, each clip counted in :attr:`counters` (``ik_rod_clip``, ``ik_vel_clip``) so a
        run never asks the servo for the impossible.
    """

    def __init__(
        self,
        dt_s: float,
        safety: _SafetyLike | None = None,
        use_safety: bool = True,
        vel_limit_mps: float = 1.0,
    ) -> None:
        self.dt_s = dt_s
        self.vel_limit_mps = float(vel_limit_mps)
        self._clips = {"ik_rod_clip": 0, "ik_vel_clip": 0}
        if safety is None and use_safety:
            safety = SafetyLayer(dt_s=dt_s)
        self.safety = safety

    @property
    def events(self) -> tuple[tuple[float, str], ...]:
        """Onsets ``(t_s, kind)`` of interventions (empty without a safety layer)."""
        if self.safety is None:
            return ()
        return tuple((float(t), str(k)) for t, k in getattr(self.safety, "events", ()))

    @property
    def counters(self) -> dict[str, int]:
        """Interventions by kind (empty without a safety layer)."""
        if self.safety is None:
            return {k: v for k, v in self._clips.items() if v}
        return {str(k): int(v) for k, v in dict(self.safety.counters).items()}

    @property
    def steps_active(self) -> dict[str, int]:
        """Steps on which each intervention was active (empty without a safety layer)."""
        if self.safety is None:
            return {}
        return {str(k): int(v) for k, v in dict(getattr(self.safety, "steps_active", {})).items()}

    @property
    def washout_phase_activity(self) -> dict[str, object]:
        """Steps with any intervention, and per kind, before the park ramp (empty: no layer)."""
        log = getattr(self.safety, "log", None)
        if log is None:
            return {}
        snap = log.washout_phase()
        return {"steps_any": int(snap["steps_any"]), "steps_active": dict(snap["steps_active"])}

    @property
    def can_park(self) -> bool:
        """Whether the stage can ramp back to park (a safety layer with ``begin_park``)."""
        return self.safety is not None and hasattr(self.safety, "begin_park")

    def begin_park(self) -> None:
        """Start the end-of-run ramp back to park (no-op without a safety layer)."""
        if self.can_park:
            self.safety.begin_park()  # type: ignore[union-attr]

    @property
    def is_parked(self) -> bool:
        """At neutral and at rest (always true without a safety layer: nothing to park)."""
        if not self.can_park:
            return True
        return bool(self.safety.is_parked)  # type: ignore[union-attr]

    def _sample_velocity(self, out: Any) -> F64:
        """Leg velocity *at* the sample, for the twin's forward extrapolation ``l + v tau``.

        The safety layer integrates semi-implicitly, so its ``vel_mps`` is the slope of the
        segment that *ends* at the sample, half a step behind the instantaneous velocity.
        Extrapolating with it leaves the set-point short by ``a dt^2`` at every 100 Hz update, a
        sawtooth proportional to leg acceleration that the head IMU sees (it inverted the OMCT
        heave response). ``v + a dt / 2`` is the velocity of the constant-acceleration path
        through the samples; the clip keeps it within the twin's slew limit.
        """
        vel = np.ascontiguousarray(out.vel_mps, dtype=float)
        acc = getattr(out, "acc_mps2", None)
        lim = self.vel_limit_mps
        if acc is not None:
            acc = np.ascontiguousarray(acc, dtype=float)
            if acc.shape == vel.shape == (6,):
                return _servo_velocity(vel, acc, 0.5 * self.dt_s, lim)
            vel = vel + 0.5 * self.dt_s * acc  # another safety layer's shapes: numpy's rules
        return np.minimum(np.maximum(vel, -lim), lim)

    def reset(self) -> None:
        """Re-initialise for a new run (platform parked at neutral)."""
        if self.safety is not None:
            self.safety.reset()
        self._clips = dict.fromkeys(self._clips, 0)

    def step(self, cmd: PoseCommand | None) -> LegCommand:
        """Leg command for pose command ``cmd`` (``None``: the washout produced nothing)."""
        if self.safety is not None:
            out = self.safety.step(cmd)
            pose = getattr(out, "pose", None)
            return LegCommand(
                np.asarray(out.lengths_m, dtype=float),
                self._sample_velocity(out),
                None if pose is None else np.asarray(pose, dtype=float),
            )
        if cmd is None:
            cmd = PoseCommand.neutral()
        geom = kinematics.GEOMETRY
        lengths = kinematics.leg_lengths(cmd.pose)
        vel = kinematics.pose_rate_jacobian(cmd.pose) @ np.asarray(cmd.vel, dtype=float)
        clipped = np.clip(lengths, geom.rod_min_m, geom.rod_max_m)
        if np.any(clipped != lengths):
            self._clips["ik_rod_clip"] += 1
            vel = np.where(clipped != lengths, 0.0, vel)
        v = np.clip(vel, -self.vel_limit_mps, self.vel_limit_mps)
        if np.any(v != vel):
            self._clips["ik_vel_clip"] += 1
        return LegCommand(clipped, v, np.asarray(cmd.pose, dtype=float))


# --------------------------------------------------------------------------------------------
# The twin interface the loop needs (stewart_twin.platform.twin.StewartTwin implements it)
# --------------------------------------------------------------------------------------------


class TwinLike(Protocol):
    """What the loop uses of :class:`stewart_twin.platform.twin.StewartTwin`."""

    dt_s: float

    def reset(self) -> Any: ...

    def set_leg_commands(self, lengths_m: F64, vel_mps: F64 | None = None) -> None: ...

    def step(self, n_steps: int = 1) -> Any: ...


def _make_twin() -> TwinLike:
    from stewart_twin.platform.twin import StewartTwin

    return StewartTwin()


def measured_pose_rate(reading: Any) -> F64:
    """Pose rate (6,) of the twin from its measured leg rates: ``J_p(pose)^-1 l_dot``.

    Instantaneous (no finite difference); Euler-angle rates like :class:`PoseCommand.vel`.
    """
    pose = np.asarray(reading.pose, dtype=float)
    return np.linalg.solve(kinematics.pose_rate_jacobian(pose), reading.leg_vel_mps)


def _feed_measurement(washout: Washout, reading: Any) -> bool:
    """Give the washout the measured platform state if it accepts one (``observe``)."""
    observe = getattr(washout, "observe", None)
    if observe is None:
        return False
    observe(np.asarray(reading.pose, dtype=float), measured_pose_rate(reading))
    return True


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LoopConfig:
    """Settings of the closed loop.

    Attributes
    ----------
    washout_dt_s : float
        Washout period (s); the cues must be uniform at this rate.
    use_safety : bool
        Route pose commands through the safety layer (when installed).
    limits : WorkspaceLimits
        Table 4 box used for the workspace-use metric.
    settle_s : float
        Time (s) the parked twin is held at its neutral leg lengths after reset, before the
        run's t = 0, so the first head IMU sample is the settled 1 g rest reading (the reset
        state is statically balanced only to about 1 m/s^2 at the head).
    feed_measurement : bool
        Each period, give a washout that has ``observe(pose, vel)`` (the MPC) the twin's
        measured platform pose and pose rate before it plans; ``False`` lets it run on its own
        prediction.
    park : bool
        At the end of the cue record, ramp back to park through the safety layer
        (:meth:`stewart_twin.platform.safety.SafetyLayer.begin_park`, sub-threshold rates) and keep
        stepping the twin until the layer reports ``is_parked``. The washout is not stepped in
        this tail (the layer ignores commands once parking), the tail is not scored and not in
        ``timeseries.csv``; it *is* in the leg, force and saturation metrics and summarised
        under ``park`` in ``metrics.json``.
    park_max_s : float
        Longest parking tail (s); a layer not parked by then is reported ``parked: false``.
    """

    washout_dt_s: float = DEFAULT_WASHOUT_DT_S
    use_safety: bool = True
    limits: WorkspaceLimits = field(default_factory=lambda: TABLE4)
    settle_s: float = 0.2
    feed_measurement: bool = False
    park: bool = True
    park_max_s: float = 60.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.park_max_s) and 0.0 < self.park_max_s <= 600.0):
            raise ValueError(
                f"LoopConfig.park_max_s must be in (0, 600] s, got {self.park_max_s!r}"
            )
        if not (np.isfinite(self.settle_s) and 0.0 <= self.settle_s <= 10.0):
            raise ValueError(f"LoopConfig.settle_s must be in [0, 10] s, got {self.settle_s!r}")
        if not (np.isfinite(self.washout_dt_s) and 1e-4 <= self.washout_dt_s <= 0.1):
            raise ValueError(
                f"LoopConfig.washout_dt_s must be in [1e-4, 0.1] s, got {self.washout_dt_s!r}"
            )


@dataclass(frozen=True)
class RunResult:
    """Everything a closed-loop run computed; outputs, plots, rerun and reports only read it.

    All (N, 6) arrays are sampled at the washout instants ``t_s`` in aircraft body axes,
    columns surge/sway/heave specific force (m/s^2) then roll/pitch/yaw rate (rad/s) for
    ``aircraft``, ``reference``, ``sim`` and ``perceived``.

    Attributes
    ----------
    scenario, washout : str
        Names.
    dt_s, twin_dt_s : float
        Washout and physics periods (s).
    t_s : ndarray (N,)
        Time (s).
    aircraft : ndarray (N, 6)
        Aircraft cues at the pilot station.
    reference : ndarray (N, 6)
        Perceived aircraft motion.
    command : ndarray (N, 6)
        Washout pose command relative to neutral (m, rad), aircraft convention.
    leg_cmd_m, leg_m : ndarray (N, 6)
        Commanded and measured leg lengths (m).
    sim : ndarray (N, 6)
        Head IMU: measured specific force and body rate.
    perceived : ndarray (N, 6)
        Perceived simulator motion.
    pose_m : ndarray (N, 6)
        Measured platform pose relative to neutral (m, rad), aircraft convention.
    actuator_force_n : ndarray (N, 6)
        Actuator forces at the washout instants (N).
    metrics : dict
        The ``metrics.json`` content (see :func:`build_metrics`).
    safety_events : tuple of (float, str)
        Onsets ``(t_s, kind)`` of safety-layer interventions.
    limited_pose : ndarray (N, 6) or None
        The pose the safety layer actually commanded (after its limits), relative to neutral.
    """

    scenario: str
    washout: str
    dt_s: float
    twin_dt_s: float
    t_s: F64
    aircraft: F64
    reference: F64
    command: F64
    leg_cmd_m: F64
    leg_m: F64
    sim: F64
    perceived: F64
    pose_m: F64
    actuator_force_n: F64
    metrics: dict[str, Any]
    safety_events: tuple[tuple[float, str], ...] = ()
    limited_pose: F64 | None = None

    @property
    def score(self) -> float:
        """The overall score (lower is better, 0 = perfect)."""
        return float(self.metrics["score"])


ProgressFn = Callable[[float], None]
"""Called with the fraction of the run done (0..1), at most every few percent."""


def _check_uniform(cues: AircraftCues, dt_s: float) -> None:
    d = np.diff(cues.t_s)
    if not np.allclose(d, dt_s, rtol=1e-6, atol=1e-9):
        raise UserError(
            f"{cues.name}: cues must be uniformly sampled at the washout period {dt_s} s "
            f"(got steps {d.min():.6g}..{d.max():.6g} s); resample with scenario_cues()"
        )
    if not (np.all(np.isfinite(cues.f_mps2)) and np.all(np.isfinite(cues.omega_rad_s))):
        raise UserError(f"{cues.name}: non-finite cue samples")


def _ideal_score(pose: F64, ref: F64, dt_s: float, head_offset_aircraft_m: F64) -> float | None:
    """Score of the perfect platform following ``pose`` (None if the pose has gaps).

    The head motion is sampled like the twin's IMU (:func:`stewart_twin.platform.head.head_motion`:
    sample ``k`` is the pose commanded by step ``k - 1``).
    """
    if pose.shape[0] < 3 or not np.all(np.isfinite(pose)):
        return None
    f, omega = head_motion(pose, None, None, dt_s, head_offset_aircraft_m)
    per = perceive(f, omega, dt_s).all6
    return scoring.perception_score(ref, per)


def _validate_cues(cues: AircraftCues) -> None:
    """Batch screening before anything runs (:func:`stewart_twin.cues.validation.validate_cues`)."""
    validate_cues(cues)


def _solver_metrics(washout: Washout) -> dict[str, Any] | None:
    """``solver`` block of metrics.json from a washout's ``stats`` (None if it has none)."""
    stats = getattr(washout, "stats", None)
    if stats is None:
        return None
    get = stats.get if isinstance(stats, dict) else lambda k, d=None: getattr(stats, k, d)
    times = None
    for key in ("solve_times_s", "solve_time_s", "solve_times"):
        times = get(key, None)
        if times is not None:
            break
    pct = scoring.percentiles_ms(np.asarray(times if times is not None else [], dtype=float))
    out: dict[str, Any] = dict(pct or {"median_ms": None, "p99_ms": None, "max_ms": None})
    fallbacks = get("fallbacks", None)
    if fallbacks is None:
        fallbacks = get("n_fallbacks", 0)
    if isinstance(fallbacks, dict):
        kinds = {str(k): int(v) for k, v in fallbacks.items()}
        actions = [kinds[k] for k in ("shifted", "brake") if k in kinds]
        # each fallback step takes exactly one action (shifted plan or brake)
        out["fallbacks"] = int(sum(actions) if actions else sum(kinds.values()))
        out["fallbacks_by_kind"] = kinds
    else:
        out["fallbacks"] = int(fallbacks if np.isscalar(fallbacks) else len(fallbacks))
    step_times = get("step_times_s", None)
    if step_times is not None and len(step_times):
        st = scoring.percentiles_ms(np.asarray(step_times, dtype=float)) or {}
        out["step_p99_ms"] = st.get("p99_ms")
    for key in ("max_box_violation", "max_rod_violation_m", "max_qp_violation", "max_slack"):
        v = get(key, None)
        if v is not None:
            out[key] = float(v)
    for key in ("soft_solves", "rough_steps", "rough_switches"):
        v = get(key, None)
        if v is not None:
            out[key] = int(v)
    return out


SATURATION_FRACTION: float = 0.999
"""An actuator force at or beyond this fraction of its forcerange bound counts as saturated."""


def _washout_phase(activity: dict[str, Any], n_steps: int) -> dict[str, Any] | None:
    """``metrics["safety_washout_phase"]``: the safety layer's activity on the washout's
    commands (the cue record, without the park ramp): steps with any intervention active,
    their share of the record's steps, and the active steps of each kind that acted."""
    if not activity:
        return None
    n_any = int(activity["steps_any"])
    return {
        "steps": int(n_steps),
        "steps_any_active": n_any,
        "active_fraction": n_any / n_steps if n_steps else 0.0,
        "steps_active": {k: int(v) for k, v in activity["steps_active"].items() if v},
    }


def _saturated(force: F64, force_range: Any) -> NDArray[np.bool_]:
    """Per sample (row of ``force``): any actuator at its force limit (none if unknown range)."""
    if force_range is None or force.size == 0:
        return np.zeros(len(force), dtype=bool)
    fr = np.asarray(force_range, dtype=float).reshape(-1, 2)
    lo, hi = SATURATION_FRACTION * fr[:, 0], SATURATION_FRACTION * fr[:, 1]
    return ((force <= lo) | (force >= hi)).any(axis=1)


def _saturation_onsets(
    sat: NDArray[np.bool_], dt_s: float, t0_s: float
) -> tuple[tuple[float, str], ...]:
    """``(t_s, "actuator_saturation")`` at the start of each run of saturated samples."""
    starts = np.flatnonzero(sat & ~np.concatenate([[False], sat[:-1]]))
    return tuple((float(t0_s + k * dt_s), "actuator_saturation") for k in starts)


def _force_margin(force: F64, force_range: Any) -> float | None:
    """Smallest distance (N) of a sampled actuator force to its forcerange bound."""
    if force_range is None or force.size == 0:
        return None
    fr = np.asarray(force_range, dtype=float).reshape(-1, 2)
    return float(min((force - fr[:, 0]).min(), (fr[:, 1] - force).min()))


@dataclass(frozen=True)
class ParkTail:
    """The end-of-run ramp back to park (after the cue record), sampled at the washout rate.

    Attributes
    ----------
    steps : int
        Washout periods stepped after :meth:`LegStage.begin_park`.
    parked : bool
        Whether the safety layer reported ``is_parked`` within ``LoopConfig.park_max_s``.
    leg_cmd_m, leg_vel_mps, leg_m, force_n, pose_m, head_omega_rad_s : ndarray (steps, ...)
        Commanded leg lengths and rates, and the twin's measured legs, actuator forces, pose
        and head body rate at the start of each tail period.
    final_pose_m : ndarray (6,)
        Measured pose at the end of the tail (m, rad).
    """

    steps: int
    parked: bool
    leg_cmd_m: F64
    leg_vel_mps: F64
    leg_m: F64
    force_n: F64
    pose_m: F64
    head_omega_rad_s: F64
    final_pose_m: F64

    def summary(self, dt_s: float) -> dict[str, Any]:
        """The ``park`` block of ``metrics.json``."""
        thr = TABLE1.omega_rad_s
        k1 = min(self.steps, int(round(1.0 / dt_s)))
        w = np.abs(self.head_omega_rad_s)
        first = w[:k1].max(axis=0) if k1 else np.zeros(3)
        rest = w[k1:].max(axis=0) if self.steps > k1 else np.zeros(3)
        return {
            "parked": bool(self.parked),
            "duration_s": float(self.steps * dt_s),
            "leg_speed_max_mps": float(np.abs(self.leg_vel_mps).max()) if self.steps else 0.0,
            "head_rate_max_rad_s": [float(v) for v in rest],
            "head_rate_max_over_threshold": float(np.max(rest / thr)),
            "first_s_head_rate_max_over_threshold": float(np.max(first / thr)),
            "final_pose_error_max": float(np.abs(self.final_pose_m).max()),
        }


@dataclass(frozen=True)
class Tick:
    """What one washout period of the closed loop did (returned by :meth:`ClosedLoop.step`).

    Aircraft axes; ``t_s`` is the instant ``t_k`` of the cue sample. The measured fields are the
    twin's state at ``t_k``, i.e. *before* this period's command acts (the command is computed
    from the cue at ``t_k`` and applied over ``[t_k, t_k + dt)``).

    Attributes
    ----------
    k : int
        Period index since :meth:`ClosedLoop.reset` (0-based).
    t_s : float
        Cue sample time (s); on a held period (no sample) ``t_0 + k dt``.
    sim : ndarray (6,)
        Head IMU at ``t_k``: specific force (m/s^2) then body rate (rad/s).
    leg_m, pose_m, force_n : ndarray (6,)
        Measured leg lengths (m), platform pose relative to neutral (m, rad) and actuator
        forces (N) at ``t_k``.
    constraint_m : float
        Closed-chain error at ``t_k`` (m).
    command : ndarray (6,)
        The washout's pose command (m, rad); NaN when the washout produced none (exception or
        a held period).
    limited_pose : ndarray (6,)
        The pose the leg stage commanded after the safety layer's limits (m, rad).
    leg_cmd_m, leg_vel_mps : ndarray (6,)
        Leg set-points sent to the twin for ``[t_k, t_k + dt)``: lengths (m) and rates (m/s);
        the twin follows ``leg_cmd_m + leg_vel_mps tau``.
    washout_error : str or None
        ``repr`` of the exception the washout raised this period, if any.
    """

    k: int
    t_s: float
    sim: F64
    leg_m: F64
    pose_m: F64
    force_n: F64
    constraint_m: float
    command: F64
    limited_pose: F64
    leg_cmd_m: F64
    leg_vel_mps: F64
    washout_error: str | None = None


LegHook = Callable[[LegCommand], None]
"""Called with a period's leg command before the twin steps (a live loop paces and sends there)."""


class ClosedLoop:
    """The closed loop one washout period at a time: cue sample in, :class:`Tick` out.

    Owns the washout, the leg stage (safety layer + IK) and the twin. A batch run
    (:func:`run_closed_loop`) and the live loop (:func:`stewart_twin.live.realtime.run_live`,
    samples arriving from the network) drive the same object: ``reset(first)`` once, then
    ``step(sample)`` every ``dt_s`` seconds, then optionally ``park()`` at the end. ``step``
    never lets a washout exception stop the platform: the period runs with no command (the
    safety layer holds or brakes) and the error is recorded.

    Parameters
    ----------
    washout : Washout
        The motion cueing algorithm; its ``dt_s`` must equal the loop's.
    config : LoopConfig, optional
        ``washout_dt_s`` (s, the period), ``settle_s``, ``feed_measurement``, ``park_max_s``.
    twin : TwinLike, optional
        Defaults to a fresh :class:`stewart_twin.platform.twin.StewartTwin` (1 ms physics).
    leg_stage : LegStage, optional
        Defaults to the safety layer (if installed) + IK, velocities clipped to the twin's
        slew limit (m/s).

    Raises
    ------
    ValueError
        A washout period that differs from ``config.washout_dt_s`` or is not a whole number of
        twin steps.
    """

    def __init__(
        self,
        washout: Washout,
        config: LoopConfig | None = None,
        twin: TwinLike | None = None,
        leg_stage: LegStage | None = None,
    ) -> None:
        self.config = cfg = config or LoopConfig()
        self.dt_s = dt = cfg.washout_dt_s
        if abs(float(washout.dt_s) - dt) > 1e-12:
            raise ValueError(f"washout dt_s {washout.dt_s} differs from the loop's {dt}")
        self.washout = washout
        self.twin = twin if twin is not None else _make_twin()
        self.twin_dt_s = twin_dt = float(self.twin.dt_s)
        if leg_stage is None:
            vmax = float(np.min(getattr(self.twin, "slew_limit_mps", 1.0)))
            leg_stage = LegStage(dt, use_safety=cfg.use_safety, vel_limit_mps=vmax)
        self.stage = leg_stage
        self.substeps = m = int(round(dt / twin_dt))
        if m < 1 or abs(m * twin_dt - dt) > 1e-9:
            raise ValueError(
                f"washout period {dt} s is not a whole number of twin steps {twin_dt} s"
            )
        self.reading: Any = None
        self.k = 0
        self.measured_state = False
        self.washout_errors = 0
        self.first_washout_error: str | None = None
        self.extra_events: list[tuple[float, str]] = []
        self._failing = False
        self._t0_s = 0.0

    def reset(self, first: CueSample) -> Any:
        """Park the twin at neutral, let it settle ``settle_s``, reset the leg stage and the
        washout (adapted to cue sample ``first``); returns the twin reading at t = 0."""
        twin = self.twin
        reading = twin.reset()
        n_settle = int(round(self.config.settle_s / self.twin_dt_s))
        if n_settle > 0:
            twin.set_leg_commands(reading.leg_lengths_m, np.zeros(6))
            reading = twin.step(n_settle)
        self.stage.reset()
        self.washout.reset(first)
        self.reading = reading
        self.k = 0
        self.measured_state = False
        self.washout_errors = 0
        self.first_washout_error = None
        self.extra_events = []
        self._failing = False
        self._t0_s = float(first.t_s)
        return reading

    def step(self, sample: CueSample | None, on_legs: LegHook | None = None) -> Tick:
        """One period: sample the twin at ``t_k``, wash out ``sample`` (the aircraft cue at
        ``t_k``: specific force m/s^2, body rate rad/s), command the legs, run the twin to
        ``t_k + dt``.

        ``sample=None`` holds: the washout is not stepped and the leg stage gets no command, so
        the safety layer holds its target and washes it back to park (stale live input).
        ``on_legs(legs)`` runs after the leg command is computed, before the twin steps.
        """
        reading = self.reading
        k = self.k
        if self.config.feed_measurement and k > 0:
            self.measured_state = _feed_measurement(self.washout, reading) or self.measured_state
        error = None
        cmd: PoseCommand | None = None
        if sample is not None:
            try:
                cmd = self.washout.step(sample)
            except Exception as exc:  # a failing washout must not stop the platform uncontrolled
                cmd = None
                error = repr(exc)
                self.washout_errors += 1
                self.first_washout_error = self.first_washout_error or (
                    f"t = {sample.t_s:.3f} s: {error}"
                )
                if not self._failing:
                    self.extra_events.append((float(sample.t_s), "washout_exception"))
                self._failing = True
            else:
                self._failing = False
        command = cmd.pose if cmd is not None else np.full(6, np.nan)  # NaN: no command
        legs = self.stage.step(cmd)
        if on_legs is not None:
            on_legs(legs)
        # the twin extrapolates the set-point at the commanded velocity every physics step
        self.twin.set_leg_commands(legs.lengths_m, legs.vel_mps)
        self.reading = self.twin.step(self.substeps)
        self.k = k + 1
        # copies: a twin or a leg stage may hand out views of buffers it reuses
        return Tick(
            k=k,
            t_s=float(sample.t_s) if sample is not None else self._t0_s + k * self.dt_s,
            sim=np.concatenate([reading.head_f_mps2, reading.head_omega_rad_s]),
            leg_m=np.array(reading.leg_lengths_m, dtype=float),
            pose_m=np.array(reading.pose, dtype=float),
            force_n=np.array(reading.actuator_force_n, dtype=float),
            constraint_m=float(reading.constraint_violation_m),
            command=np.array(command, dtype=float),
            limited_pose=np.array(legs.pose if legs.pose is not None else command, dtype=float),
            leg_cmd_m=np.array(legs.lengths_m, dtype=float),
            leg_vel_mps=np.array(legs.vel_mps, dtype=float),
            washout_error=error,
        )

    def park(self, on_legs: LegHook | None = None) -> ParkTail | None:
        """Ramp back to park after the last sample (``None`` if the stage cannot park).

        The washout is not stepped; the twin runs until the safety layer reports
        ``is_parked`` or ``config.park_max_s`` has passed. ``on_legs(legs)`` runs each tail
        period before the twin steps (the live loop paces and sends there).
        """
        stage, twin = self.stage, self.twin
        if not stage.can_park:
            return None
        stage.begin_park()
        reading = self.reading
        n_max = int(round(self.config.park_max_s / self.dt_s))
        rows: dict[str, list[F64]] = {k: [] for k in ("cmd", "vel", "meas", "f", "pose", "w")}
        parked = stage.is_parked
        while not parked and len(rows["cmd"]) < n_max:
            rows["meas"].append(np.array(reading.leg_lengths_m, dtype=float))
            rows["f"].append(np.array(reading.actuator_force_n, dtype=float))
            rows["pose"].append(np.array(reading.pose, dtype=float))
            rows["w"].append(np.array(reading.head_omega_rad_s, dtype=float))
            legs = stage.step(None)
            rows["cmd"].append(np.array(legs.lengths_m, dtype=float))
            rows["vel"].append(np.array(legs.vel_mps, dtype=float))
            if on_legs is not None:
                on_legs(legs)
            twin.set_leg_commands(legs.lengths_m, legs.vel_mps)
            reading = twin.step(self.substeps)
            parked = stage.is_parked
        self.reading = reading

        def arr(key: str, width: int) -> F64:
            return np.array(rows[key], dtype=float).reshape(-1, width)

        return ParkTail(
            steps=len(rows["cmd"]),
            parked=bool(parked),
            leg_cmd_m=arr("cmd", 6),
            leg_vel_mps=arr("vel", 6),
            leg_m=arr("meas", 6),
            force_n=arr("f", 6),
            pose_m=arr("pose", 6),
            head_omega_rad_s=arr("w", 3),
            final_pose_m=np.array(reading.pose, dtype=float),
        )


class TickLog:
    """The per-period arrays of a run, appended one :class:`Tick` at a time.

    Rows at the washout instants; storage grows by doubling, so an open-ended live run records
    as cheaply as a batch run of known length.

    Parameters
    ----------
    capacity : int
        Rows allocated up front.
    """

    COLUMNS: tuple[str, ...] = (
        "sim",
        "leg_m",
        "pose_m",
        "force_n",
        "command",
        "limited_pose",
        "leg_cmd_m",
        "leg_vel_mps",
    )
    """The (N, 6) columns, named like the :class:`Tick` fields; ``constraint_m`` is (N,)."""

    def __init__(self, capacity: int = 1024) -> None:
        cap = max(int(capacity), 1)
        self._cols: dict[str, F64] = {name: np.empty((cap, 6)) for name in self.COLUMNS}
        self._cols["constraint_m"] = np.empty(cap)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(self, tick: Tick) -> None:
        """Record ``tick`` as the next row."""
        n, cols = self._n, self._cols
        if n == len(cols["constraint_m"]):
            for name, a in cols.items():
                cols[name] = np.concatenate([a, np.empty_like(a)])
        for name in self.COLUMNS:
            cols[name][n] = getattr(tick, name)
        cols["constraint_m"][n] = tick.constraint_m
        self._n = n + 1

    def column(self, name: str) -> F64:
        """A copy of column ``name`` (a :attr:`COLUMNS` entry or ``constraint_m``), N rows."""
        return self._cols[name][: self._n].copy()


def run_closed_loop(
    cues: AircraftCues,
    washout: Washout | str,
    *,
    config: LoopConfig | None = None,
    twin: TwinLike | None = None,
    leg_stage: LegStage | None = None,
    washout_name: str | None = None,
    progress: ProgressFn | None = None,
) -> RunResult:
    """Fly ``cues`` through ``washout`` and the MuJoCo twin and score the perceived mismatch.

    A driver over :class:`ClosedLoop` (one :meth:`ClosedLoop.step` per cue sample into a
    :class:`TickLog`, then the park tail) and :func:`assemble_result`.

    Parameters
    ----------
    cues : AircraftCues
        Aircraft cues, uniformly sampled at ``config.washout_dt_s``.
    washout : Washout or str
        A washout instance, or a name registered in :data:`WASHOUTS`.
    config : LoopConfig, optional
    twin : TwinLike, optional
        Defaults to a fresh :class:`stewart_twin.platform.twin.StewartTwin`.
    leg_stage : LegStage, optional
        Defaults to the safety layer (if installed) + IK.
    washout_name : str, optional
        Name recorded in the metrics (default: the registry name or the class name).
    progress : callable, optional
        ``progress(fraction_done)``.

    Returns
    -------
    RunResult

    Raises
    ------
    UserError
        Non-uniform, non-finite or implausible cues (before anything runs).
    ValueError
        A washout period that is not a whole number of twin steps.
    """
    cfg = config or LoopConfig()
    dt = cfg.washout_dt_s
    _check_uniform(cues, dt)
    _validate_cues(cues)
    if isinstance(washout, str):
        washout_name = washout_name or washout
        washout = make_washout(washout, cues, dt)
    name = washout_name or type(washout).__name__
    loop = ClosedLoop(washout, cfg, twin=twin, leg_stage=leg_stage)

    wall0 = time.perf_counter()
    n = len(cues)
    loop.reset(cues.sample(0))
    log = TickLog(n)
    next_report = 0.0
    f_all, w_all, t_all = cues.f_mps2, cues.omega_rad_s, cues.t_s
    for k in range(n):
        log.append(loop.step(CueSample(float(t_all[k]), f_all[k], w_all[k])))
        if progress is not None and k >= next_report * n:
            progress(k / n)
            next_report += 0.05
    park = loop.park() if cfg.park else None
    if progress is not None:
        progress(1.0)
    return assemble_result(
        loop,
        log,
        scenario=cues.name,
        washout_name=name,
        t_s=np.asarray(cues.t_s, dtype=float),
        f_mps2=cues.f_mps2,
        omega_rad_s=cues.omega_rad_s,
        park=park,
        wall0=wall0,
    )


def assemble_result(
    loop: ClosedLoop,
    log: TickLog,
    *,
    scenario: str,
    washout_name: str,
    t_s: F64,
    f_mps2: F64,
    omega_rad_s: F64,
    park: ParkTail | None,
    wall0: float,
) -> RunResult:
    """Perceive, score and assemble the :class:`RunResult` of a recorded run.

    Parameters
    ----------
    loop : ClosedLoop
        The loop that ran (stage, twin, washout, error bookkeeping).
    log : TickLog
        Its per-period rows (N >= 2).
    scenario, washout_name : str
        Names for the metrics.
    t_s : ndarray (N,)
        Sample times (s), uniform at the washout period.
    f_mps2, omega_rad_s : ndarray (N, 3)
        The aircraft cue of each period: specific force (m/s^2) and body rate (rad/s).
    park : ParkTail or None
        The tail after the last period, if any.
    wall0 : float
        ``time.perf_counter()`` at the start of the run (for ``wall_s``).
    """
    dt = loop.dt_s
    ref = perceive(f_mps2, omega_rad_s, dt).all6
    command, safe_pose = log.column("command"), log.column("limited_pose")
    sim = log.column("sim")
    leg_cmd, leg_meas, pose_meas = (
        log.column("leg_cmd_m"),
        log.column("leg_m"),
        log.column("pose_m"),
    )
    force = log.column("force_n")
    per = perceive(sim[:, :3], sim[:, 3:], dt).all6
    metrics, saturated = build_metrics(
        scenario=scenario,
        washout=washout_name,
        dt_s=dt,
        t_s=t_s,
        reference=ref,
        perceived=per,
        pose_m=pose_meas,
        leg_cmd=leg_cmd,
        leg_vel_cmd=log.column("leg_vel_mps"),
        leg_meas=leg_meas,
        force=force,
        constraint=log.column("constraint_m"),
        command=command,
        limited_pose=safe_pose,
        loop=loop,
        park=park,
        wall0=wall0,
        limits=loop.config.limits,
    )
    return RunResult(
        scenario=scenario,
        washout=washout_name,
        dt_s=dt,
        twin_dt_s=loop.twin_dt_s,
        t_s=t_s,
        aircraft=np.hstack([f_mps2, omega_rad_s]),
        reference=ref,
        command=command,
        leg_cmd_m=leg_cmd,
        leg_m=leg_meas,
        sim=sim,
        perceived=per,
        pose_m=pose_meas,
        actuator_force_n=force,
        metrics=metrics,
        safety_events=tuple(
            sorted(
                loop.stage.events
                + tuple(loop.extra_events)
                + _saturation_onsets(saturated, dt, t_s[0]),
                key=lambda e: e[0],
            )
        ),
        limited_pose=safe_pose,
    )


def build_metrics(
    *,
    scenario: str,
    washout: str,
    dt_s: float,
    t_s: F64,
    reference: F64,
    perceived: F64,
    pose_m: F64,
    leg_cmd: F64,
    leg_vel_cmd: F64,
    leg_meas: F64,
    force: F64,
    constraint: F64,
    command: F64,
    limited_pose: F64,
    loop: ClosedLoop,
    park: ParkTail | None,
    wall0: float,
    limits: WorkspaceLimits = TABLE4,
) -> tuple[dict[str, Any], NDArray[np.bool_]]:
    """The ``metrics.json`` mapping (documented keys; JSON-ready floats, ``None`` = null), all
    of it computed here, and the per-sample actuator-saturation mask (cue record + park tail).

    Arrays are the cue record's, sampled at the washout instants (``leg_cmd`` / ``leg_vel_cmd``
    the leg set-points and rates, m and m/s); ``park`` the tail after it; ``wall0`` the
    ``perf_counter`` at the start of the run (``wall_s`` ends before the metrics).

    ``legs.min_m`` / ``legs.max_m`` are the extremes of commanded and measured leg lengths
    together (the per-source extremes are in ``cmd_min_m`` ... ``measured_max_m``);
    ``violations_cmd`` counts 1 kHz set-points ``l_k + v_k tau`` and ``violations_measured``
    washout-rate samples with any leg outside the rod stroke, both over the cue record and the
    park tail; ``margin_m`` is the smallest distance of a measured leg to a rod limit
    (negative when violated). ``workspace`` is the peak use of the Table 4 box per axis by the
    *measured* pose, as a fraction of the limit on the side reached.
    """
    twin, stage, washout_obj = loop.twin, loop.stage, loop.washout
    m = loop.substeps
    # the 1 kHz set-point trace the leg stage asked for: l_k + v_k tau, tau in [0, dt)
    # (cue record and parking tail: the platform must stay inside its limits in both)
    taus = np.arange(m) * loop.twin_dt_s
    all_cmd, all_vel, all_meas, all_force = leg_cmd, leg_vel_cmd, leg_meas, force
    if park is not None and park.steps:
        all_cmd = np.vstack([leg_cmd, park.leg_cmd_m])
        all_vel = np.vstack([leg_vel_cmd, park.leg_vel_mps])
        all_meas = np.vstack([leg_meas, park.leg_m])
        all_force = np.vstack([force, park.force_n])
    leg_cmd_fast = (all_cmd[:, None, :] + taus[None, :, None] * all_vel[:, None, :]).reshape(-1, 6)
    head_a = np.asarray(getattr(twin, "head_offset_aircraft_m", HEAD_OFFSET_AIRCRAFT_M))
    ideal_command = _ideal_score(command, reference, dt_s, head_a)
    ideal_limited = _ideal_score(limited_pose, reference, dt_s, head_a)
    wall_s = time.perf_counter() - wall0
    solver = _solver_metrics(washout_obj)

    channels, score = scoring.score_perception(reference, perceived, dt_s, TABLE1)
    lo, hi = kinematics.GEOMETRY.rod_min_m, kinematics.GEOMETRY.rod_max_m
    out_cmd = (leg_cmd_fast < lo) | (leg_cmd_fast > hi)
    out_meas = (all_meas < lo) | (all_meas > hi)
    duration = float(t_s[-1] - t_s[0] + dt_s)
    ws = scoring.workspace_fraction(pose_m, limits.pos_min, limits.pos_max)
    metrics: dict[str, Any] = {
        "scenario": scenario,
        "washout": washout,
        "channels": {k: v.as_dict() for k, v in channels.items()},
        "score": score,
        "score_null": scoring.null_score(reference, TABLE1),
        "score_thresholds": scoring.threshold_score(channels, TABLE1),
        "legs": {
            "min_m": float(min(leg_cmd_fast.min(), all_meas.min())),
            "max_m": float(max(leg_cmd_fast.max(), all_meas.max())),
            "violations_cmd": int(np.count_nonzero(out_cmd.any(axis=1))),
            "violations_measured": int(np.count_nonzero(out_meas.any(axis=1))),
            "cmd_min_m": float(leg_cmd_fast.min()),
            "cmd_max_m": float(leg_cmd_fast.max()),
            "measured_min_m": float(all_meas.min()),
            "measured_max_m": float(all_meas.max()),
            "margin_m": float(min(all_meas.min() - lo, hi - all_meas.max())),
            "rod_min_m": lo,
            "rod_max_m": hi,
        },
        "workspace": {name: float(ws[i]) for i, name in enumerate(DOF_NAMES)},
        "actuator_force_max_n": float(np.max(np.abs(all_force))),
        "constraint_violation_max_m": float(np.max(constraint)),
        "solver": solver,
        "safety": dict(stage.counters),
        "duration_s": duration,
        "wall_s": float(wall_s),
        "realtime_factor": float(duration / wall_s) if wall_s > 0 else None,
    }
    metrics["safety_steps_active"] = stage.steps_active
    metrics["safety_washout_phase"] = _washout_phase(stage.washout_phase_activity, leg_cmd.shape[0])
    force_range = getattr(twin, "force_range_n", None)
    saturated = _saturated(all_force, force_range)
    metrics["safety"]["actuator_saturation"] = int(np.count_nonzero(saturated))
    metrics["actuator_force_margin_n"] = _force_margin(all_force, force_range)
    metrics["park"] = park.summary(dt_s) if park is not None else None
    budget = getattr(getattr(washout_obj, "params", None), "time_budget_s", None)
    metrics["ideal_platform"] = {
        "score_command": ideal_command,
        "score_limited": ideal_limited,
        "twin_cost": float(score - ideal_limited) if ideal_limited is not None else None,
    }
    if solver is not None:
        solver["state_source"] = "measured" if loop.measured_state else "own prediction"
        # a wall-clock budget makes a fallback (and so the run) depend on machine load
        solver["time_budget_s"] = budget
        solver["deterministic"] = budget is None
    if loop.washout_errors:
        metrics["safety"]["washout_exception"] = loop.washout_errors
        metrics["washout_first_error"] = loop.first_washout_error
    return metrics, saturated
