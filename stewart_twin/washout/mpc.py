"""Model predictive washout (seed paper Section 3.3, eqs 22-23, Table 4 and eq 15 constraints).

At every control period (100 Hz by default) the controller solves one dense QP:

* **Model** (eq 22, :mod:`~stewart_twin.washout.platform_model`): the platform's six DOF as
  double integrators (inputs: accelerations) in series with the project's vestibular model,
  tilt coordination through ``B_bar``; ZOH on a non-uniform grid whose first interval is the
  control period (so the realised state *is* the first predicted state and its constraints are
  exact) followed by a coarser step (``prediction_dt_s``) to reach a long horizon cheaply.
  The inputs are blocked into ``n_moves`` moves (the first move = the applied input).
* **Cost** (eq 23 + washout, :func:`~stewart_twin.washout.qp.condensed_cost`): perceived error
  against the pilot's perceived aircraft motion, input effort, displacement and velocity
  penalties (return to neutral, stroke in reserve), optional terminal weights.
* **Constraints** at the constraint points: Table 4 pose and rate boxes, Table 4 accelerations
  as simple bounds, and the six rod lengths in ``[rod_min + margin, rod_max - margin]``
  linearised (eq 14) about the previous plan's predicted trajectory, refreshed every step;
  over the plan's first half second also the leg speeds, the leg accelerations and the leg
  forces of a rigid payload (:mod:`~stewart_twin.platform.dynamics`).
* **Reference**: the aircraft cues are filtered by the same vestibular model (a running,
  causal filter adapted at reset). ``causal`` mode assumes the *present aircraft cue* (specific
  force deviation from 1 g and body rate) is held over the horizon, optionally decaying to 1 g
  with time constant ``causal_decay_s``; the future perceived reference then follows from the
  vestibular dynamics (it adapts as a pilot would). ``preview`` mode uses the recorded future
  cues given at construction (an upper bound on what a predictor could offer).
* **Solver**: DAQP's native workspace (set up once, warm-started by its retained active set);
  any backend of :mod:`~stewart_twin.washout.qp` can be injected.
* **Failure handling**: a hard QP that is infeasible or that the solver gives up on (DAQP's
  active set cycling on degenerate rows) is re-planned as the soft QP (``soft_price``,
  :mod:`~stewart_twin.washout.soft_qp`); a failed soft solve, an exception, or a solve
  overrunning ``time_budget_s`` falls back to the previous plan shifted in time (if that keeps
  the next state in limits, for at most ``max_shift_steps``), else to a braking input toward
  neutral.
  Counted in :attr:`MPCWashout.stats`; :meth:`MPCWashout.step` never raises.

The platform state is the controller's own prediction (open loop on the linear model). A
safety layer downstream may modify commands; :meth:`MPCWashout.observe` re-synchronises the
pose and rate from measurements.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import literal_unroll, njit
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import TABLE4, WorkspaceLimits
from stewart_twin.core.numeric import all_finite, clip_value
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.base import CueSample
from stewart_twin.perception.vestibular import (
    DEFAULT_MODEL,
    TABLE1,
    PerceptionThresholds,
    VestibularModel,
)
from stewart_twin.platform.dynamics import PAYLOAD, PayloadParams, force_map
from stewart_twin.platform.kinematics import (
    GEOMETRY,
    StewartGeometry,
    leg_lengths,
    lengths_and_jacobian,
    pose_leg_lengths,
    poses_lengths_and_jacobian,
)
from stewart_twin.washout.base import PoseCommand
from stewart_twin.washout.cue_split import CueSplit
from stewart_twin.washout.platform_model import (
    N_STATES,
    POS,
    VEL,
    CondensedPrediction,
    PredictionGrid,
    condense,
    discretize_grid,
    platform_vestibular_model,
)
from stewart_twin.washout.qp import (
    BoxRows,
    CondensedCost,
    CostWeights,
    QPBackend,
    RodRows,
    affine_points,
    bound_violation,
    box_rows,
    condensed_cost,
    constraint_points,
    envelope_fill,
    input_bounds,
    jerk_cost,
    make_backend,
    rod_envelope,
    row_violation,
)
from stewart_twin.washout.soft_qp import solve_soft

F64 = NDArray[np.float64]

ONE_G_MPS2 = np.array([0.0, 0.0, -GRAVITY_MPS2])
"""Specific force at rest, aircraft axes (m/s^2)."""

FALLBACK_KINDS = ("failed", "infeasible", "overrun", "error", "bad_input", "shifted", "brake")


def _vec6(name: str, v: object, lo: float = 0.0) -> tuple[float, ...]:
    a = np.asarray(v, dtype=float)
    if a.shape != (6,) or not np.all(np.isfinite(a)) or np.any(a < lo):
        raise ValueError(f"MPCParams.{name} must be 6 finite numbers >= {lo}, got {v!r}")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class MPCParams:
    """Tuning of the MPC washout. Channel / DOF order: surge, sway, heave, roll, pitch, yaw.

    All weights are dimensionless multipliers of normalised quantities, so that "1" means the
    same cost everywhere: one Table 1 threshold of perceived error for one second (``q``), a
    full Table 4 acceleration for one second (``r``), a full Table 4 excursion (``w_pos``,
    normalised by the larger of ``|pos_min|``, ``pos_max``) or rate (``w_vel``) for one second.

    Attributes
    ----------
    horizon_s : float
        Prediction horizon (s), >= 0.5; default 2 s (a tilt-coordinated onset and its
        washout need well over a second of look-ahead).
    prediction_dt_s : float
        Step of the coarse prediction grid after the first interval (s), in
        [control period, 0.25]. 0.05 s resolves the otolith's 0.016 s pole through exact ZOH.
    n_moves : int
        Number of input moves over the horizon (move blocking; first move = applied input).
        The QP has ``6 n_moves`` variables. Default 15 (90 variables): enough late blocks to
        express tilt-compensated rotations (docs/design-notes.md).
    move_growth : float
        Growth exponent of the move block lengths (1 = uniform blocks).
    n_fine : int
        Number of leading prediction intervals of one control period, each with its own move,
        each constrained. The first is the realised state (its limits are exact); the second
        is where the next problem starts, and constraining it keeps that problem feasible (a
        plan could otherwise reach a limit at speed between coarse points). Default 2.
    constraint_stride : int
        Box and rod rows at every ``constraint_stride``-th grid point (plus the fine ones and
        the last). Default 3 (every 0.15 s on the coarse grid): fewer rows than 2 at the same
        scores (docs/design-notes.md).
    q : 6 floats
        Perceived-error weights, errors counted in Table 1 thresholds. Default
        (3, 24, 0.01, 1, 0.5, 4). The score is the mean over channels of
        ``RMS(error_i) / scale_i`` with ``scale_i = max(RMS of the cue_i, threshold_i)``, while the
        QP minimises ``sum q_i error_i^2``; the weight that makes the QP's marginal trade-offs
        those of the score is ``q_i ~ threshold_i^2 / (scale_i RMS(error_i))``. A causal
        controller does not know the run's RMS, so the weights assume typical FAA-upset levels:
        surge cues of 2-5 thresholds, sway quiet (any false sway cue counts: large weight),
        heave sustained 2 g pulls no washout renders (tiny weight, so it does not claim the
        shared rod stroke), roll and pitch rates mostly unrenderable, yaw quiet. The values
        come from coordinate searches (``tools/tune_mpc_weights.py``) about that reasoning:
        on the four FAA scenarios, stopped where the MPC stays clean on the tests' violent
        multi-axis cue, then on the train population with the FAA four kept within 0.01
        (roll 0.5 -> 1; docs/design-notes.md).
    r : 6 floats
        Acceleration effort. Small (0.01): effort is not a cue; it regularises the QP and
        discourages bang-bang inputs the linear model would forgive but the actuators would not.
    w_pos : 6 floats
        Washout on pose. Translations 0.5, yaw 1.0: bring the platform home and keep stroke in
        reserve for the next onset (yaw has no tilt use, so it is washed out hardest).
        Roll/pitch 0.01 only: sustained tilt is how sustained specific force is rendered
        (tilt coordination); a big weight would forbid it.
    w_vel : 6 floats
        Washout on pose rate: damps the return so it stays sub-threshold (0.2).
    terminal_pos, terminal_vel : 6 floats
        Terminal weights at the horizon end (cost units, not per second). Default 0.
    w_jerk : 6 floats
        Weight on input changes (a jerk integral, :func:`~stewart_twin.washout.qp.jerk_cost`),
        normalised per (Table 4 acceleration per second)^2 for one second, including the change
        from the input applied in the previous period. Default 0.01: keeps the causal MPC from
        chattering (high-frequency inputs that the exact kinematics turn into false cues).
        Yaw 0.5: with the platform pitched by theta, a yaw acceleration moves the head (lever
        arm ``sin theta`` m) sideways and a yaw rate reads as roll rate
        (``p = phi_dot - sin theta psi_dot``), couplings the linear model does not have; a
        smoother yaw keeps that sway false cue small (docs/design-notes.md).
    rods : bool
        Include the linearised rod-length rows (eq 15). Default True (they bind for this
        geometry: about +-0.55 m surge).
    box_margin : float
        Every Table 4 pose and rate row of the plan (box and stopping envelope) is tightened by
        this much (m, rad, m/s, rad/s), [0, 1e-3]. Default 1e-6: a plan resting on a face
        otherwise lands up to the solver's tolerance outside it (2e-10 rad of yaw seen), and
        the safety layer counts and clips every command outside the box.
    rod_margin_m : float
        Stroke kept free at both ends of the rods (m), [0, 0.1], at every constrained point
        after the first. Default 0.04 m: the safety layer downstream
        (:class:`stewart_twin.platform.safety.SafetyParams`: rod margin 0.02 m, and its pose-space
        braking plans to half that margin again, i.e. it starts braking legs 0.03 m from the
        end stops) must never see an MPC command in its band; 0.01 m of linearisation and
        inter-sample slack on top.
    rod_margin_first_m : float
        Margin of the first (realised) point's rod rows (m), [0, 0.1]; the smaller of it and
        ``rod_margin_m`` is used. Default
        0.031 m: just outside the safety layer's planning band (0.03 m), smaller than
        ``rod_margin_m`` so a state that already entered the outer band keeps a feasible QP.
    rod_brake_acc_mps2 : float or None
        Stopping envelope on the rod rows: each row bounds ``l + c ldot`` instead of ``l``,
        with ``c = dt + T / 2`` and ``T`` the proportional-braking time of the slowest DOF
        (Table 4 accelerations) or leg (at this deceleration) at the previous plan's rates:
        exactly the room the safety layer wants before an end stop. Default 4.0 m/s^2 (the
        safety layer's ``rod_brake_acc_mps2``); None: position rows only.
    leg_vel_max_mps : float or None
        Leg-speed rows ``|J(pbar) v| <= leg_vel_max`` at the rod points. Default 0.95 m/s (the
        safety layer's 1.0 m/s, of which it plans with 0.995, less linearisation slack).
    leg_acc_max_mps2 : float or None
        Leg-acceleration rows ``|J(pose at the move's start) u + J_dot v| <= leg_acc_max`` on
        every move, ``J_dot v`` from the Jacobians along the linearisation trajectory (up to
        ~v^2 / l, 0.5 m/s^2 at the speeds seen: without it the safety layer's leg-acceleration
        limit acted on bank upsets). Default 4.5 m/s^2 (the safety layer's 5.0, planned with
        0.995, less linearisation slack).
    leg_force_max_n : float or None
        Leg-force rows ``|J^-T (M u + G)| <= leg_force_max_n`` on the same moves as the
        leg-acceleration rows (:func:`~stewart_twin.platform.dynamics.leg_force_map`: the rigid
        payload's mass matrix and weight at the pose that starts the move). Near the workspace
        corners the legs' leverage falls and holding the cab alone takes 10-12 kN per leg, so a
        leg-acceleration bound no longer keeps the actuators inside their +-30 kN. The servo's
        overshoot and the legs' own mass add to the planned force, hence the margin: default
        22 kN of the actuators' 30 kN. The rows are built in kN. ``None`` drops them.
    leg_rows_horizon_s : float
        The leg speed / acceleration / force rows cover the rod points and moves of the first
        ``leg_rows_horizon_s`` of the plan (s). Default 0.5 s: only the first period of a plan
        is executed (re-planned every period) and the stopping envelope already slows legs
        before the end stops, so rows further out would only cost solve time.
    yaw_frame : bool
        Plan the translational accelerations in the platform's present yaw frame (default
        True). The head feels the fixed-frame acceleration rotated by the yaw angle
        (``f = Rz(-psi) a``); the linear model's otolith input takes ``a`` as is, so with the
        platform yawed (up to the 26 deg limit) a surge acceleration leaks ``-sin(psi) a_x``
        into sway that the model does not see. With this option the QP's surge / sway inputs
        are head-frame accelerations ``U'`` at the present yaw (held over the horizon), its
        constraint rows act on ``U = T(psi) U'``, the Table 4 acceleration bounds on ``U'`` are
        shrunk by ``1 / (|cos psi| + |sin psi|)`` so that ``U`` keeps them, and the cost is
        unchanged because its translational washout weights are equal in surge and sway
        (rotation invariant; unequal weights would make it approximate). Costs re-transforming
        every constraint row each step.
    reference : str
        ``"causal"`` (default) or ``"preview"`` (needs ``preview`` cues at construction).
    causal_decay_s : 6 floats (or one)
        Causal mode: time constants (s) with which the present cue deviation (specific force
        surge / sway / heave, rates roll / pitch / yaw) is assumed to decay toward 1 g level
        flight over the horizon; ``inf`` holds it. Default: surge and heave force held
        (sustained forces are common and tilt coordination needs to expect them), sway force
        decaying in 2 s (in coordinated flight a lateral force is the sideslip transient of a
        roll-in or roll-out; held, a half-second spike made the plan roll at full Table 4
        acceleration, with a surge jolt: on 22 train flights the worst bank-upset surge peak
        error fell from 1.78 to 1.18 m/s^2 and the mean score from 0.512 to 0.510), rates
        decaying in 0.5 s (a held rate would predict an ever-growing attitude whose tilt the
        platform would have to cancel, making every rotational cue look expensive).
    causal_sustained_s, causal_rough_thr : 6 floats (or one)
        Causal mode: the present cue deviation is split
        (:class:`~stewart_twin.washout.cue_split.CueSplit`) into a *sustained* part,
        predicted as above (held or decaying with ``causal_decay_s``), and a *transient*
        rest that decays with ``causal_transient_s``. A smooth cue is all sustained; a
        rough one (RMS above ``causal_rough_hz`` over the last 2 s of ``causal_rough_thr``
        Table 1 thresholds makes it half) is sustained only as its low-pass of time constant
        ``causal_sustained_s`` (s). Broadband input (turbulence) then does not make the
        plan tilt or rotate the platform for a force that reverses within a second.
        ``causal_sustained_s`` 0 or ``causal_rough_thr`` inf: all of the cue is sustained.
        Default off (``causal_rough_thr`` inf). For broadband input set
        ``causal_rough_thr=1.5``: with the default ``causal_sustained_s`` that splits surge
        and sway (3 s), not heave (its pull onsets read as rough) nor the rates; it is not
        the default because violent steps then read as transients (docs/design-notes.md).
    causal_transient_s : 6 floats (or one)
        Decay time constant (s) of the transient part, > 0. Default 0.3 s.
    solver : str
        ``"daqp"`` (native workspace, warm) or ``"daqp-cold"``
        (:func:`~stewart_twin.washout.qp.make_backend`); other solvers are passed as a backend.
    time_budget_s : float or None
        A solve longer than this (wall clock) counts as an overrun and is discarded (fallback).
        Default ``None`` (off) so simulated runs are bit-identical whatever the machine load;
        a real-time deployment sets it (e.g. 0.005 s for a 10 ms period), accepting that an
        overrun, being a wall-clock event, makes that run load-dependent.
    max_shift_steps : int
        Longest run of consecutive fallbacks that may reuse the shifted previous plan before
        braking.
    brake_omega_rad_s : float
        Natural frequency of the critically damped brake toward neutral (rad/s).
    soft_price : float or None
        Linear price per unit of constraint violation (per m, m/s, m/s^2 or kN of a row) of
        the soft QP solved when the hard QP is infeasible or its solve fails
        (:mod:`~stewart_twin.washout.soft_qp`); an exact penalty above the rows' multipliers,
        so the soft plan meets every row it can. ``None``: no soft QP, such a step falls back
        to the shifted plan or the brake.
    soft_rod_factor : float
        Rod-length rows are priced this many times higher, >= 1. Default 1: the rod rows carry
        ``rod_margin_m`` (0.04 m) inside the end stops, so their slack is margin, not stroke.
        At 10 a test-population bank upset bought 2.7 mm of rod slack with a surge
        acceleration of +7 then -5.6 m/s^2 (a 6 m/s^2 perceived surge jolt); at 1 it takes the
        same slack with the command changing by at most 1.6 m/s^2 per step.
    rough_enter_thr, rough_leave_thr : float
        Gain schedule for rough air. The score divides each channel's RMS error by that
        channel's cue scale, so the weights that serve an upset (sway quiet: any sway error
        counts; roll and pitch rates large, or unrenderable) are wrong in broadband turbulence,
        where surge and sway cues are many thresholds and rate cues are below threshold: there
        every tilt used for a gust is a rotational false cue worth more than the sway it
        renders. When the translational roughness (RMS above ``causal_rough_hz`` over the last
        2 s, the larger of surge and sway, in Table 1 thresholds) exceeds ``rough_enter_thr``,
        the plan comes from the rough-air weight set, until it falls below
        ``rough_leave_thr``. Default 3.0 / 2.0 (measured roughness: FAA upsets and their
        populations at most 1.2, Dryden light 0.6-1.6, moderate 1.0-2.6, severe 2.3-6.8,
        docs/design-notes.md); ``rough_enter_thr`` inf: one weight set.
    rough_hold_s : float
        Least time (s) between two switches of the weight set. Default 2 s.
    rough_q_factor : 6 floats
        The rough-air set's ``q`` is ``q * rough_q_factor``. Default (1, 0.25, 1, 200, 200, 1):
        sway, many thresholds of cue, weighs a quarter; roll and pitch rates, below threshold,
        weigh as the score counts them (chosen on development turbulence seeds, not the
        judged ones: docs/design-notes.md).
    rough_split_thr : float
        ``causal_rough_thr`` of the rough-air set (its cue split is on). Default 1.5.
    rough_decay_s : 6 floats
        ``causal_decay_s`` of the rough-air set. Default: heave decaying in 0.3 s (a gust's
        heave reverses; held, it is rendered as a false heave cue), the rest as
        ``causal_decay_s``'s default.
    """

    horizon_s: float = 2.0
    prediction_dt_s: float = 0.05
    n_moves: int = 15
    move_growth: float = 1.6
    n_fine: int = 2
    constraint_stride: int = 3
    q: tuple[float, ...] = (3.0, 24.0, 0.01, 1.0, 0.5, 4.0)
    r: tuple[float, ...] = (0.01, 0.01, 0.01, 0.01, 0.01, 0.01)
    w_pos: tuple[float, ...] = (0.5, 0.5, 0.5, 0.01, 0.01, 1.0)
    w_vel: tuple[float, ...] = (0.2, 0.2, 0.2, 0.2, 0.2, 0.2)
    terminal_pos: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    terminal_vel: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    w_jerk: tuple[float, ...] = (0.01, 0.01, 0.01, 0.01, 0.01, 0.5)
    rods: bool = True
    box_margin: float = 1e-6
    rod_margin_m: float = 0.04
    rod_margin_first_m: float = 0.031
    rod_brake_acc_mps2: float | None = 4.0
    leg_vel_max_mps: float | None = 0.95
    leg_acc_max_mps2: float | None = 4.5
    leg_force_max_n: float | None = 22000.0
    leg_rows_horizon_s: float = 0.5
    yaw_frame: bool = True
    reference: str = "causal"
    causal_decay_s: tuple[float, ...] = (math.inf, 2.0, math.inf, 0.5, 0.5, 0.5)
    causal_sustained_s: tuple[float, ...] = (3.0, 3.0, 0.0, 0.0, 0.0, 0.0)
    causal_transient_s: tuple[float, ...] = (0.3, 0.3, 0.3, 0.3, 0.3, 0.3)
    causal_rough_thr: tuple[float, ...] = (math.inf,) * 6
    causal_rough_hz: float = 1.0
    solver: str = "daqp"
    time_budget_s: float | None = None
    max_shift_steps: int = 10
    brake_omega_rad_s: float = 1.5
    soft_price: float | None = 1e5
    soft_rod_factor: float = 1.0
    rough_enter_thr: float = 3.0
    rough_leave_thr: float = 2.0
    rough_hold_s: float = 2.0
    rough_q_factor: tuple[float, ...] = (1.0, 0.25, 1.0, 200.0, 200.0, 1.0)
    rough_split_thr: float = 1.5
    rough_decay_s: tuple[float, ...] = (math.inf, math.inf, 0.3, 0.5, 0.5, 0.5)

    def __post_init__(self) -> None:
        def chk(name: str, ok: bool, rng: str) -> None:
            if not ok:
                raise ValueError(f"MPCParams.{name} must be {rng}, got {getattr(self, name)!r}")

        chk(
            "horizon_s",
            np.isfinite(self.horizon_s) and 0.5 <= self.horizon_s <= 20.0,
            "in [0.5, 20]",
        )
        chk(
            "prediction_dt_s",
            np.isfinite(self.prediction_dt_s) and 0.0 < self.prediction_dt_s <= 0.25,
            "in (0, 0.25]",
        )
        chk(
            "n_moves", isinstance(self.n_moves, int) and 2 <= self.n_moves <= 200, "int in [2, 200]"
        )
        chk(
            "move_growth",
            np.isfinite(self.move_growth) and 0.5 <= self.move_growth <= 4,
            "in [0.5, 4]",
        )
        chk(
            "n_fine",
            isinstance(self.n_fine, int) and 1 <= self.n_fine < self.n_moves,
            "in [1, n_moves)",
        )
        chk(
            "constraint_stride",
            isinstance(self.constraint_stride, int) and self.constraint_stride >= 1,
            "an int >= 1",
        )
        for name in ("q", "r", "w_pos", "w_vel", "terminal_pos", "terminal_vel", "w_jerk"):
            object.__setattr__(self, name, _vec6(name, getattr(self, name)))
        chk("r", min(self.r) > 0.0, "> 0 (keeps the QP strictly convex)")
        chk("box_margin", 0.0 <= self.box_margin <= 1e-3, "in [0, 1e-3]")
        chk("rod_margin_m", 0.0 <= self.rod_margin_m <= 0.1, "in [0, 0.1]")
        chk(
            "rod_margin_first_m",
            0.0 <= self.rod_margin_first_m <= 0.1,
            "in [0, 0.1]",
        )
        chk(
            "leg_rows_horizon_s",
            np.isfinite(self.leg_rows_horizon_s) and self.leg_rows_horizon_s >= 0.0,
            ">= 0",
        )
        for name in ("rod_brake_acc_mps2", "leg_vel_max_mps", "leg_acc_max_mps2"):
            v = getattr(self, name)
            chk(name, v is None or (np.isfinite(v) and 0.0 < v <= 100.0), "None or in (0, 100]")
        v = self.leg_force_max_n
        chk(
            "leg_force_max_n",
            v is None or (np.isfinite(v) and 0.0 < v <= 1e6),
            "None or in (0, 1e6]",
        )
        chk("reference", self.reference in ("causal", "preview"), "'causal' or 'preview'")
        dec = np.broadcast_to(np.asarray(self.causal_decay_s, dtype=float), (6,))
        chk("causal_decay_s", bool(np.all(dec > 0.0)), "6 numbers (or one) > 0, inf = hold")
        object.__setattr__(self, "causal_decay_s", tuple(float(x) for x in dec))
        sus = np.broadcast_to(np.asarray(self.causal_sustained_s, dtype=float), (6,))
        chk(
            "causal_sustained_s",
            bool(np.all(np.isfinite(sus)) and np.all((sus >= 0.0) & (sus <= 60.0))),
            "6 numbers (or one) in [0, 60], 0 = the present cue is sustained",
        )
        object.__setattr__(self, "causal_sustained_s", tuple(float(x) for x in sus))
        tra = np.broadcast_to(np.asarray(self.causal_transient_s, dtype=float), (6,))
        chk(
            "causal_transient_s",
            bool(np.all(np.isfinite(tra)) and np.all(tra > 0.0)),
            "6 finite numbers (or one) > 0",
        )
        object.__setattr__(self, "causal_transient_s", tuple(float(x) for x in tra))
        rgh = np.broadcast_to(np.asarray(self.causal_rough_thr, dtype=float), (6,))
        chk("causal_rough_thr", bool(np.all(rgh > 0.0)), "6 numbers (or one) > 0, inf = off")
        object.__setattr__(self, "causal_rough_thr", tuple(float(x) for x in rgh))
        chk("causal_rough_hz", 0.05 <= self.causal_rough_hz <= 20.0, "in [0.05, 20] Hz")
        chk("solver", isinstance(self.solver, str) and bool(self.solver), "a solver name")
        chk(
            "time_budget_s",
            self.time_budget_s is None or (0.0 < self.time_budget_s <= 1.0),
            "None or in (0, 1]",
        )
        chk(
            "max_shift_steps",
            isinstance(self.max_shift_steps, int) and self.max_shift_steps >= 0,
            ">= 0",
        )
        chk("brake_omega_rad_s", 0.05 <= self.brake_omega_rad_s <= 20.0, "in [0.05, 20]")
        chk(
            "soft_price",
            self.soft_price is None or (math.isfinite(self.soft_price) and self.soft_price > 0.0),
            "None or finite > 0",
        )
        chk(
            "soft_rod_factor",
            math.isfinite(self.soft_rod_factor) and self.soft_rod_factor >= 1.0,
            "finite >= 1",
        )
        self._check_rough_air(chk)

    def _check_rough_air(self, chk: Callable[[str, bool, str], None]) -> None:
        """Validate (and normalise to 6-tuples) the rough-air gain-schedule fields."""
        chk("rough_enter_thr", self.rough_enter_thr > 0.0, "> 0 (inf = one weight set)")
        chk(
            "rough_leave_thr",
            math.isfinite(self.rough_leave_thr)
            and 0.0 < self.rough_leave_thr <= self.rough_enter_thr,
            "finite, in (0, rough_enter_thr]",
        )
        chk("rough_hold_s", math.isfinite(self.rough_hold_s) and self.rough_hold_s >= 0, ">= 0")
        fac = np.broadcast_to(np.asarray(self.rough_q_factor, dtype=float), (6,))
        chk(
            "rough_q_factor",
            bool(np.all(np.isfinite(fac) & (fac > 0.0))),
            "6 finite numbers (or one) > 0",
        )
        object.__setattr__(self, "rough_q_factor", tuple(float(x) for x in fac))
        chk(
            "rough_split_thr",
            math.isfinite(self.rough_split_thr) and self.rough_split_thr > 0.0,
            "finite > 0",
        )
        dec = np.broadcast_to(np.asarray(self.rough_decay_s, dtype=float), (6,))
        chk("rough_decay_s", bool(np.all(dec > 0.0)), "6 numbers (or one) > 0, inf = hold")
        object.__setattr__(self, "rough_decay_s", tuple(float(x) for x in dec))

    def rough_air(self) -> MPCParams:
        """The rough-air weight set: these parameters with the ``rough_*`` overrides applied
        and no schedule of its own."""
        return dataclasses.replace(
            self,
            q=tuple(a * b for a, b in zip(self.q, self.rough_q_factor, strict=True)),
            causal_rough_thr=(self.rough_split_thr,) * 6,
            causal_decay_s=self.rough_decay_s,
            rough_enter_thr=math.inf,
        )

    def cost_weights(
        self, limits: WorkspaceLimits = TABLE4, thresholds: PerceptionThresholds = TABLE1
    ) -> CostWeights:
        """The normalised weights turned into final diagonal weights (see class docstring)."""
        reach = np.maximum(np.abs(limits.pos_min), limits.pos_max)
        return CostWeights(
            q=np.asarray(self.q) / thresholds.all6**2,
            r=np.asarray(self.r) / limits.acc_max**2,
            w_pos=np.asarray(self.w_pos) / reach**2,
            w_vel=np.asarray(self.w_vel) / limits.vel_max**2,
            t_pos=np.asarray(self.terminal_pos) / reach**2,
            t_vel=np.asarray(self.terminal_vel) / limits.vel_max**2,
        )

    def jerk_weights(self, limits: WorkspaceLimits = TABLE4) -> F64:
        """``w_jerk`` in final units: per (Table 4 acceleration per second)^2 for one second."""
        return np.asarray(self.w_jerk) / limits.acc_max**2


@dataclass
class MPCStats:
    """Run statistics of an :class:`MPCWashout` since its last reset.

    Attributes
    ----------
    step_times_s : list of float
        Wall time of each whole ``step`` (update + solve + extract) (s).
    solve_times_s : list of float
        Wall time of each backend call (s).
    iterations : list of int
        Solver iterations per step (-1 when no solve or not reported).
    fallbacks : dict of str -> int
        Counts by kind: causes ``failed``, ``infeasible``, ``overrun``, ``error``, ``bad_input``;
        actions ``shifted``, ``brake``.
    max_qp_violation : float
        Largest row / bound violation of an accepted QP solution (solver accuracy).
    max_box_violation : float
        Largest violation of Table 4 (pose, rate, acceleration) by a realised state, in the
        limit's own unit.
    max_rod_violation_m : float
        Largest exact-IK rod-length violation of a realised pose (m) (0 = within
        ``[rod_min, rod_max]``).
    recoveries : int
        Solves in recovery mode (only without a soft QP, ``soft_price=None``): the present
        state broke the leg-speed bound or the rod stopping envelope, so that QP kept only
        its position rows. With the soft QP such a state is re-planned with slack instead
        (dropping the rows let the state run further out: docs/design-notes.md).
    soft_solves : int
        Steps whose hard QP was infeasible (or failed) and whose plan came from the soft QP
        (:mod:`~stewart_twin.washout.soft_qp`) instead of a fallback.
    max_slack : float
        Largest slack a soft plan used on any row (the row's unit: m, m/s, m/s^2, kN).
    slack_sum : float
        Sum of all slack used by soft plans.
    rough_steps : int
        Steps planned with the rough-air weight set (``MPCParams.rough_enter_thr``).
    rough_switches : int
        Switches between the weight sets.
    """

    step_times_s: list[float] = field(default_factory=list)
    solve_times_s: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    fallbacks: dict[str, int] = field(default_factory=lambda: dict.fromkeys(FALLBACK_KINDS, 0))
    max_qp_violation: float = 0.0
    max_box_violation: float = 0.0
    max_rod_violation_m: float = 0.0
    recoveries: int = 0
    soft_solves: int = 0
    max_slack: float = 0.0
    slack_sum: float = 0.0
    rough_steps: int = 0
    rough_switches: int = 0

    @property
    def max_constraint_violation(self) -> float:
        """Largest realised violation over box (own units) and rods (m)."""
        return max(self.max_box_violation, self.max_rod_violation_m)


class _YawMix:
    """``parts[0] + cos(psi) parts[1] + sin(psi) parts[2]`` kept in ``out``.

    The yaw change of variables of a fixed matrix, from its three pre-multiplied parts. Only
    the rows that the yaw angle reaches (those on the x / y moves) are recomputed per call; the
    others equal ``parts[0]`` and are written once, here.
    """

    def __init__(self, parts: tuple[F64, F64, F64], out: F64) -> None:
        n = out.shape[-1]
        p0, p1, p2 = (np.reshape(m, (-1, n)) for m in parts)
        out2 = out.reshape(-1, n)
        if not np.shares_memory(out2, out):
            raise ValueError("_YawMix: out must be contiguous")
        rows = np.flatnonzero(np.any(p1 != 0.0, axis=1) | np.any(p2 != 0.0, axis=1))
        r0, r1, r2 = (np.ascontiguousarray(m[rows]) for m in (p0, p1, p2))
        np.copyto(out2, p0)
        self.out = out
        self.kernel_args = (r0, r1, r2, rows, out2)
        """What :func:`_yaw_mix` takes: the reached rows of the parts, their indices, ``out``."""

    def __call__(self, cy: float, sy: float) -> F64:
        """``out`` at the yaw angle of cosine ``cy`` and sine ``sy``."""
        _yaw_mix(self.kernel_args, cy, sy)
        return self.out


@njit(cache=True)
def _yaw_mix(mix: tuple[F64, F64, F64, NDArray[np.int64], F64], cy: float, sy: float) -> F64:
    """:class:`_YawMix` at cosine ``cy`` and sine ``sy``: ``out[rows[i]] = (r1[i] cy + r0[i])
    + sy r2[i]`` entry by entry; returns ``out`` as (rows, n)."""
    r0, r1, r2, rows, out = mix
    for i in range(rows.size):
        o = out[rows[i]]
        for j in range(r0.shape[1]):
            o[j] = r1[i, j] * cy + r0[i, j] + sy * r2[i, j]
    return out


@njit(cache=True)
def _put_diag_blocks(a: F64, row0: int, blocks: F64) -> None:
    """``a[row0 + 6 j + i, 6 j + k] = blocks[j, i, k]``: block j on move j's columns."""
    for j in range(blocks.shape[0]):
        for i in range(6):
            for k in range(6):
                a[row0 + 6 * j + i, 6 * j + k] = blocks[j, i, k]


@njit(cache=True)
def _brake_seconds(
    jac: F64, vbar: F64, acc_max: F64, leg_vel_max: float, rod_brake_acc: float, dt_s: float
) -> F64:
    """Seconds of travel (K,) a leg needs to stop at each rod point, as the safety layer plans
    it: one period plus half the proportional-braking time of the slowest DOF / leg, ``dt +
    t_stop / 2`` with ``t_stop = max(max_j |v_j| / a_max_j, max_i min(|J v|_i, v_leg_max) /
    a_brake)``. Not on the first (realised) point (0 there): its state is mostly decided
    already, and after a fallback it may sit in the envelope; there the position rows (with
    ``rod_margin_first_m``) keep the QP feasible and the later points brake."""
    k_n = jac.shape[0]
    out = np.empty(k_n)
    for k in range(k_n):
        t_dof = 0.0
        for j in range(6):
            t_dof = max(t_dof, abs(vbar[k, j]) / acc_max[j])
        jv_max = 0.0
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += jac[k, i, j] * vbar[k, j]
            jv_max = max(jv_max, min(abs(s), leg_vel_max))
        out[k] = dt_s + 0.5 * max(t_dof, jv_max / rod_brake_acc)
    out[0] = 0.0
    return out


@njit(cache=True)
def _leg_acc_drift(
    jac: F64,
    vbar: F64,
    pts: NDArray[np.int64],
    prv: NDArray[np.int64],
    nxt: NDArray[np.int64],
    inv_dt: F64,
) -> F64:
    """``J_dot v`` (m/s^2) at the leg-acceleration rows' points, flattened ``(6 n_la,)``: the
    legs' acceleration at a constant pose rate, ``(J[nxt] - J[prv]) / dt @ vbar[pts]``, by a
    central (last point: backward) difference of the Jacobians along the linearisation
    trajectory (0 about a held pose)."""
    out = np.empty(6 * pts.size)
    for m in range(pts.size):
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += (jac[nxt[m], i, j] - jac[prv[m], i, j]) * inv_dt[m] * vbar[pts[m], j]
            out[6 * m + i] = s
    return out


@njit(cache=True)
def _rod_linearisation(
    x0: F64,
    plan: F64,
    held: bool,
    maps: tuple[F64, F64, F64, F64],
    clip: tuple[F64, F64, F64, F64],
    ik_args: tuple[F64, F64, float],
) -> tuple[F64, F64, F64, F64]:
    """The linearisation of :meth:`MPCWashout._rod_rows` and the IK there: poses and rates (K, 6) at
    the rod points (``x0``'s held, or the plan's clipped to Table 4), their leg lengths (K, 6)
    and Jacobians (K, 6, 6). ``maps``: :attr:`RodRows.kernel_maps`; ``clip``: pose and rate
    bounds (6,) each."""
    p2, px2, v2, vx2 = maps
    k_n = p2.shape[0] // 6
    if held:
        pbar = np.empty((k_n, 6))
        vbar = np.empty((k_n, 6))
        for k in range(k_n):
            pbar[k] = x0[0:6]
            vbar[k] = x0[6:12]
    else:
        pbar = affine_points(p2, plan, px2, x0, clip[0], clip[1])
        vbar = affine_points(v2, plan, vx2, x0, clip[2], clip[3])
    lbar, jac = poses_lengths_and_jacobian(pbar, *ik_args)
    return pbar, vbar, lbar, jac


class _LegRowArgs(NamedTuple):
    """:func:`_leg_rows`' constant arguments (made by :meth:`MPCWashout._leg_row_arguments`)."""

    rods: tuple  # RodRows.kernel_args
    lo_adj: F64  # (6K,) first-point stroke adjustment of the rod rows' bounds (m)
    hi_adj: F64
    brake_on: bool  # the stopping envelope (else its seconds of travel are 0)
    acc_max: F64  # (6,) Table 4 accelerations
    leg_vel_cap: float  # leg speed the envelope's stopping time assumes at most (m/s)
    rod_brake_acc: float  # leg deceleration of the envelope (m/s^2)
    dt_s: float
    m_lv: int  # leg-speed rows
    vmax: float  # leg-speed bound (m/s)
    la_pt: NDArray[np.int64]  # (n_la,) rod point of each leg-acceleration / force block
    prv: NDArray[np.int64]  # (n_la,) its neighbours along the trajectory, for J_dot
    nxt: NDArray[np.int64]
    inv_dt: F64  # (n_la,) 1 / their time apart (1/s)
    la_row: int  # first leg-acceleration row after the rods' first row (-1: none)
    amax: float  # leg-acceleration bound (m/s^2)
    lf_row: int  # first leg-force row after the rods' first row (-1: none)
    fmax: float  # leg-force bound (kN)
    payload: tuple  # PayloadParams.kernel_args


@njit(cache=True)
def _leg_rows(
    x0: F64,
    pbar: F64,
    vbar: F64,
    lbar: F64,
    jac: F64,
    args: _LegRowArgs,
    a_rows: F64,
    bl: F64,
    bu: F64,
) -> tuple[F64, F64, F64]:
    """:meth:`MPCWashout._rod_rows` after the linearisation, compiled: the rod (stopping
    envelope), leg-speed, leg-acceleration and leg-force rows written into ``a_rows`` (those
    rows of ``_a_full``) and their bounds into ``bl``, ``bu``.

    Returns the brake seconds (K,) (zeros without the envelope), the Jacobians at the
    leg-acceleration points (n_la, 6, 6) and the leg-force map in kN (n_la, 6, 6; (0, 6, 6)
    without leg-force rows).
    """
    k_n = jac.shape[0]
    m_rod = 6 * k_n
    if args.brake_on:
        brake = _brake_seconds(
            jac, vbar, args.acc_max, args.leg_vel_cap, args.rod_brake_acc, args.dt_s
        )
    else:
        brake = np.zeros(k_n)
    lo_rod, hi_rod, a_vel, off_vel = rod_envelope(
        jac, lbar, pbar, brake, args.rods, x0, a_rows[:m_rod]
    )
    for r in range(m_rod):
        bl[r] = lo_rod[r] + args.lo_adj[r]
        bu[r] = hi_rod[r] + args.hi_adj[r]
    vmax = args.vmax
    for r in range(args.m_lv):
        a_rows[m_rod + r] = a_vel[r]
        bl[m_rod + r] = -vmax - off_vel[r]
        bu[m_rod + r] = vmax - off_vel[r]
    la_pt = args.la_pt
    n_la = la_pt.size
    jac_la = np.empty((n_la, 6, 6))
    for j in range(n_la):
        jac_la[j] = jac[la_pt[j]]
    la_row, amax = args.la_row, args.amax
    if la_row >= 0:
        _put_diag_blocks(a_rows, la_row, jac_la)
        drift = _leg_acc_drift(jac, vbar, la_pt, args.prv, args.nxt, args.inv_dt)
        for r in range(drift.size):
            bl[la_row + r] = -amax - drift[r]
            bu[la_row + r] = amax - drift[r]
    lf_map = np.empty((0, 6, 6))
    lf_row, fmax = args.lf_row, args.fmax
    if lf_row >= 0:
        q = np.empty((n_la, 6))
        for j in range(n_la):
            q[j] = pbar[la_pt[j]]
        mass, com_h, inertia, g = args.payload
        f_map, f_static = force_map(q, jac_la, mass, com_h, inertia, g)
        lf_map = f_map * 1e-3
        _put_diag_blocks(a_rows, lf_row, lf_map)
        f0 = f_static.ravel() * 1e-3
        for r in range(f0.size):
            bl[lf_row + r] = -fmax - f0[r]
            bu[lf_row + r] = fmax - f0[r]
    return brake, jac_la, lf_map


@njit(cache=True)
def _yawed_brake_rows(mix_p: tuple, mix_v: tuple, c: F64, cy: float, sy: float, out: F64) -> None:
    """The stopping-envelope rows on DAQP's variables, ``G_p' + c G_v'`` (``G'``: the
    :class:`_YawMix` of the pose and rate maps at yaw ``(cy, sy)``), into ``out`` (6, n)."""
    gp = _yaw_mix(mix_p, cy, sy)
    gv = _yaw_mix(mix_v, cy, sy)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[i, j] = c[i] * gv[i, j] + gp[i, j]


@njit(cache=True)
def _yawed_leg_rows(
    mix_p: tuple,
    mix_v: tuple,
    cy: float,
    sy: float,
    leg_lin: tuple[F64, F64, F64, F64],
    tr: F64,
    layout: tuple[int, int, int],
    out: F64,
) -> None:
    """:func:`_leg_rows`' matrix on DAQP's variables, into ``out`` (those rows of the
    transformed matrix): the rod points' maps at yaw ``(cy, sy)`` (:class:`_YawMix`), the
    moves' ``T R^-1`` as ``tr`` (n_u, n_u). ``leg_lin``: Jacobians, brake seconds, the
    leg-acceleration points' Jacobians and the leg-force map, as :func:`_leg_rows` made them;
    ``layout``: leg-speed rows, first leg-acceleration and leg-force rows (-1: none)."""
    jac, brake, jac_la, lf_map = leg_lin
    m_lv, la_row, lf_row = layout
    k_n = jac.shape[0]
    m_rod = 6 * k_n
    n = out.shape[1]
    p_t = _yaw_mix(mix_p, cy, sy).reshape(k_n, 6, n)
    v_t = _yaw_mix(mix_v, cy, sy).reshape(k_n, 6, n)
    a_vel = np.empty((m_rod, n))
    envelope_fill(jac, brake, p_t, v_t, out[:m_rod], a_vel)
    for r in range(m_lv):
        out[m_rod + r] = a_vel[r]
    for j in range(jac_la.shape[0]):  # move j's legs: its 6 x 6 block times its rows of tr
        if la_row >= 0:
            out[la_row + 6 * j : la_row + 6 * j + 6] = np.dot(jac_la[j], tr[6 * j : 6 * j + 6])
        if lf_row >= 0:
            out[lf_row + 6 * j : lf_row + 6 * j + 6] = np.dot(lf_map[j], tr[6 * j : 6 * j + 6])


@njit(cache=True)
def _box_and_brake_rows(
    x0: F64, box: tuple[F64, F64, F64], brk: tuple, a_brk: F64, bl: F64, bu: F64
) -> F64:
    """The Table 4 box rows' bounds for state ``x0`` (their matrix is fixed), then the
    stopping-envelope rows ``G_p + c G_v`` into ``a_brk`` and their bounds, linearised about the
    present rate: ``c = |v0| / (2 a_max)`` (s), returned. Bounds into ``bl``, ``bu`` (box rows
    first)."""
    ax, lo, hi = box
    gp, gv, fp, fv, acc_max, brk_lo, brk_hi = brk
    off = np.dot(ax, x0)
    m_box = off.size
    for r in range(m_box):
        bl[r] = lo[r] - off[r]
        bu[r] = hi[r] - off[r]
    c = np.empty(6)
    for i in range(6):
        c[i] = abs(x0[6 + i]) / (2.0 * acc_max[i])
        for j in range(a_brk.shape[1]):
            a_brk[i, j] = gp[i, j] + c[i] * gv[i, j]
    off_p = np.dot(fp, x0)
    off_v = np.dot(fv, x0)
    for i in range(6):
        o = off_p[i] + c[i] * off_v[i]
        bl[m_box + i] = brk_lo[i] - o
        bu[m_box + i] = brk_hi[i] - o
    return c


@njit(cache=True)
def _advance(a0: F64, b0: F64, x: F64, u: F64, lb: F64, ub: F64, yaw: bool) -> tuple[F64, F64]:
    """The model's state one period on under input ``u`` clipped to ``[lb, ub]`` (6,):
    ``(x_next, u_clipped)``. With ``yaw``, the platform translates by ``u`` in the fixed frame
    and the head feels it in the platform's yawed frame (angle ``x[5]``)."""
    uc = np.empty(6)
    for i in range(6):
        uc[i] = clip_value(u[i], lb[i], ub[i])
    if not yaw:
        xn = np.dot(a0, x)
        xn += np.dot(b0, uc)
        return xn, uc
    u_head = _rot_xy(uc, -x[5])
    xn = np.dot(a0, x)
    xn += np.dot(b0, u_head)
    xn[:12] += np.dot(b0[:12], uc - u_head)
    return xn, uc


@njit(cache=True)
def _moves_in_fixed_frame(moves: F64, cy: float, sy: float) -> F64:
    """Copy of the stacked moves (6 per move) with every move's x / y rotated by the yaw of
    cosine ``cy`` and sine ``sy``: yaw-frame moves as fixed-frame ones."""
    out = moves.copy()
    for i in range(0, moves.size, 6):
        px, py = moves[i], moves[i + 1]
        out[i] = cy * px - sy * py
        out[i + 1] = sy * px + cy * py
    return out


@njit(cache=True)
def _realised_violations(
    x: F64, u: F64, bounds: tuple, ik_args: tuple[F64, F64, float]
) -> tuple[float, float, float, float, F64]:
    """Violations of the realised pose, rate and input (own units) of Table 4, of the leg
    lengths (m) of the rod range, and those leg lengths (6,) (m)."""
    pos_lo, pos_hi, vel_lo, vel_hi, acc_lo, acc_hi, rod_lo, rod_hi = bounds
    pose = x[0:6]
    ll = pose_leg_lengths(pose, *ik_args)
    return (
        bound_violation(pose, pos_lo, pos_hi),
        bound_violation(x[6:12], vel_lo, vel_hi),
        bound_violation(u, acc_lo, acc_hi),
        bound_violation(ll, rod_lo, rod_hi),
        ll,
    )


@njit(cache=True)
def _in_yaw_frame(x0: F64, u_prev: F64, yaw: bool) -> tuple[F64, F64]:
    """The state (24,) and the previous input (6,) with their x / y pose, rate and input
    components in the platform's present yaw frame (angle ``x0[5]``); as they are without
    ``yaw``."""
    if not yaw:
        return x0, u_prev
    xc = x0.copy()
    xc[0:2] = _rot_xy(x0[0:2], -x0[5])
    xc[6:8] = _rot_xy(x0[6:8], -x0[5])
    return xc, _rot_xy(u_prev, -x0[5])


@njit(cache=True)
def _gradient(fx: F64, xc: F64, terms: tuple, u_prev: F64, jerk_g0: F64) -> F64:
    """The QP's gradient ``f`` (n_u,): ``fx xc`` plus the reference's terms ``m v`` for the
    ``(m, v)`` pairs of ``terms`` in order, less the jerk cost's ``g0 u_prev`` on the first
    move (``jerk_g0`` empty: no jerk cost)."""
    f = np.dot(fx, xc)
    for term in literal_unroll(terms):
        f += np.dot(term[0], term[1])
    for i in range(jerk_g0.size):
        f[i] -= jerk_g0[i] * u_prev[i]
    return f


def _yaw_parts(m: F64, tr: tuple[F64, F64, F64]) -> tuple[F64, F64, F64]:
    """``m @ tr[i]`` for the three parts of ``T(psi) R^-1`` (see :class:`_YawMix`)."""
    return tuple(np.ascontiguousarray(m @ t) for t in tr)  # type: ignore[return-value]


@njit(cache=True)
def _rot_xy(v: F64, angle: float) -> F64:
    """Copy of ``v`` with its first two components rotated by ``angle`` about z (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    out = v.copy()
    out[0] = c * v[0] - s * v[1]
    out[1] = s * v[0] + c * v[1]
    return out


@njit(cache=True)
def _scaled_xy_bounds(lb: F64, ub: F64, k: float) -> tuple[F64, F64]:
    """Copies of the input bounds with their x and y entries (every 6th from 0 and 1) times
    ``k``."""
    lo, hi = lb.copy(), ub.copy()
    for i in range(0, lo.shape[0], 6):
        for j in (i, i + 1):
            lo[j] *= k
            hi[j] *= k
    return lo, hi


def cue_deviation(f_mps2: ArrayLike, omega_rad_s: ArrayLike) -> F64:
    """Vestibular input deviation from rest: ``[f - (0, 0, -g), omega]`` (..., 6)."""
    f = np.asarray(f_mps2, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    return np.concatenate([f - ONE_G_MPS2, w], axis=-1)


def perceived_reference(
    cues: AircraftCues, dt_s: float, model: VestibularModel | None = None
) -> tuple[F64, F64]:
    """Perceived aircraft motion deviation (adapted at the first sample) on a uniform grid.

    The cues are linearly resampled to ``t0 + i dt_s``. Returns ``(t_s (M,), r (M, 6))``, with
    ``r`` the perceived specific-force deviation from 1 g and perceived rate: the MPC's
    reference. The running filter of :class:`MPCWashout` produces the same sequence.
    """
    t = np.arange(cues.t_s[0], cues.t_s[-1] + 0.5 * dt_s, dt_s)
    u = np.column_stack(
        [np.interp(t, cues.t_s, c) for c in cue_deviation(cues.f_mps2, cues.omega_rad_s).T]
    )
    sysd = (model or DEFAULT_MODEL).ss.discretize(dt_s)
    return t, sysd.simulate(u, sysd.steady_state(u[0]))


@dataclass(frozen=True)
class MPCProblem:
    """The reusable pieces of the MPC problem (model, grid, cost, constraints).

    Built by :func:`build_mpc_problem`; shared by the real-time controller, the benchmark and
    an offline bound.
    """

    params: MPCParams
    dt_s: float
    limits: WorkspaceLimits
    geometry: StewartGeometry
    pred: CondensedPrediction
    cost: CondensedCost
    box: BoxRows
    rods: RodRows | None
    lb: F64
    ub: F64
    ref_x: F64
    """(6N, 12): horizon reference from the reference filter state (causal mode)."""
    ref_u: F64
    """(6N, 6): horizon reference from the sustained cue deviation (causal mode)."""
    ref_u_transient: F64
    """(6N, 6): horizon reference from the transient cue deviation (causal mode)."""
    jerk_h: F64 | None = None
    """(n_u, n_u): input-change penalty added to ``cost.h`` (None: ``w_jerk`` all zero)."""
    jerk_g0: F64 | None = None
    """(6,): gradient coupling of the first move to the previous input (``f -= g0 u_prev``)."""


def build_mpc_problem(
    params: MPCParams,
    dt_s: float,
    limits: WorkspaceLimits = TABLE4,
    geometry: StewartGeometry = GEOMETRY,
    vestibular: VestibularModel | None = None,
    thresholds: PerceptionThresholds = TABLE1,
) -> MPCProblem:
    """Assemble model, condensed prediction, cost, constraint rows and reference maps."""
    if not (np.isfinite(dt_s) and 0.0 < dt_s <= params.prediction_dt_s):
        raise ValueError(
            f"dt_s must be in (0, prediction_dt_s={params.prediction_dt_s}], got {dt_s}"
        )
    ves = vestibular or DEFAULT_MODEL
    sys = platform_vestibular_model(ves)
    grid = PredictionGrid.make(
        dt_s,
        params.prediction_dt_s,
        params.horizon_s,
        params.n_moves,
        params.move_growth,
        params.n_fine,
    )
    pred = condense(sys, grid)
    cost = condensed_cost(pred, params.cost_weights(limits, thresholds))
    pts = constraint_points(grid.n_points, params.constraint_stride, params.n_fine)
    box = box_rows(pred, pts, limits, params.box_margin)
    rods = RodRows(pred, pts, geometry, params.rod_margin_m) if params.rods else None
    lb, ub = input_bounds(grid.n_moves, limits)
    ref_x, ref_u = _reference_maps(ves, grid, params.causal_decay_s)
    _, ref_u_transient = _reference_maps(ves, grid, params.causal_transient_s)
    jerk_h = jerk_g0 = None
    if any(w > 0.0 for w in params.w_jerk):
        jerk_h, jerk_g0 = jerk_cost(pred, params.jerk_weights(limits), dt_s)
    return MPCProblem(
        params,
        dt_s,
        limits,
        geometry,
        pred,
        cost,
        box,
        rods,
        lb,
        ub,
        ref_x,
        ref_u,
        ref_u_transient,
        jerk_h,
        jerk_g0,
    )


def _reference_maps(
    ves: VestibularModel, grid: PredictionGrid, decay_s: tuple[float, ...]
) -> tuple[F64, F64]:
    """Perceived reference at the grid points from the filter state and a decaying cue.

    Returns ``(ref_x (6N, 12), ref_u (6N, 6))``: the reference is ``ref_x x_r + ref_u c`` for
    a vestibular filter state ``x_r`` and a cue deviation ``c`` that decays as
    ``exp(-t / decay_s)`` (``inf``: held) from the present on.
    """
    steps = discretize_grid(ves.ss, grid.intervals_s)
    n = grid.n_points
    ref_x = np.empty((6 * n, 12))
    ref_u = np.empty((6 * n, 6))
    px, pu = np.eye(12), np.zeros((12, 6))
    t_start = np.concatenate([[0.0], grid.times_s[:-1]])
    for k, st in enumerate(steps):
        decay = np.exp(-t_start[k] / np.asarray(decay_s))
        px = st.a @ px
        pu = st.a @ pu + st.b * decay
        ref_x[6 * k : 6 * k + 6] = ves.ss.c @ px
        ref_u[6 * k : 6 * k + 6] = ves.ss.c @ pu
    return ref_x, ref_u


class MPCWashout:
    """Real-time MPC washout implementing :class:`stewart_twin.washout.base.Washout`.

    Parameters
    ----------
    params : MPCParams, optional
    dt_s : float
        Control period (s); also the first prediction interval.
    limits : WorkspaceLimits
        Table 4 limits (aircraft convention).
    geometry : StewartGeometry, optional
        Platform geometry for the rod rows and the exact-IK check (default ``GEOMETRY``).
    preview : AircraftCues, optional
        Recorded cues of the run (required for ``reference="preview"``).
    vestibular : VestibularModel, optional
        Perception model (default the literature model).
    backend : QPBackend, optional
        Solver object overriding ``params.solver`` (fault injection, comparisons) for the
        upset weight set; the rough-air set (``params.rough_enter_thr``) has its own
        ``params.solver`` backend (a backend keeps one Hessian's factorisation).
    payload : PayloadParams, optional
        Payload mass properties for the leg-force rows (default ``PAYLOAD``).
    """

    def __init__(
        self,
        params: MPCParams | None = None,
        dt_s: float = 0.01,
        limits: WorkspaceLimits = TABLE4,
        geometry: StewartGeometry | None = None,
        preview: AircraftCues | None = None,
        vestibular: VestibularModel | None = None,
        backend: QPBackend | None = None,
        payload: PayloadParams | None = None,
    ) -> None:
        self.params = params or MPCParams()
        self.payload = payload or PAYLOAD
        f_max = self.params.leg_force_max_n
        if f_max is not None and f_max > self.payload.leg_force_max_n:
            raise ValueError(
                f"MPCParams.leg_force_max_n: {f_max} N above the actuators' "
                f"{self.payload.leg_force_max_n} N (PayloadParams.leg_force_max_n)"
            )
        self.dt_s = float(dt_s)
        self.limits = limits
        self._neg_vel_max = -np.asarray(limits.vel_max, dtype=float)
        self.geometry = geometry or GEOMETRY
        self.vestibular = vestibular or DEFAULT_MODEL
        self.problem = build_mpc_problem(
            self.params, self.dt_s, limits, self.geometry, self.vestibular
        )
        p = self.problem
        self.backend = backend or make_backend(self.params.solver)
        if self.params.reference == "preview":
            if preview is None:
                raise ValueError("MPCWashout: reference='preview' needs the preview cues")
            self._preview_t, self._preview_r = perceived_reference(
                preview, self.dt_s, self.vestibular
            )
        # Hot-loop constants.
        self._ves_d = self.vestibular.ss.discretize(self.dt_s)
        self._a0 = np.ascontiguousarray(p.pred.steps[0].a)
        self._b0 = np.ascontiguousarray(p.pred.steps[0].b)
        # the gradient's maps: fx x0, plus fr r (preview) or, with the causal reference,
        # fxr x_ref + fur sustained + fut transient
        fr = p.cost.fr
        self._gradient_maps = tuple(
            np.ascontiguousarray(m)
            for m in (p.cost.fx, fr, *(fr @ r for r in (p.ref_x, p.ref_u, p.ref_u_transient)))
        )
        self._jerk_g0 = np.zeros(0) if p.jerk_g0 is None else np.asarray(p.jerk_g0, dtype=float)
        self._split = CueSplit(
            self.dt_s,
            np.asarray(self.params.causal_sustained_s),
            np.asarray(self.params.causal_rough_thr),
            TABLE1.all6,
            rough_hz=self.params.causal_rough_hz,
        )
        m_box = p.box.a.shape[0]
        m_rod = p.rods.n_rows if p.rods is not None else 0
        prm = self.params
        use_legs = p.rods is not None
        # Leg speed / acceleration rows over the first ``leg_rows_horizon_s`` of the plan
        # (the part that gets executed before it is superseded; rows further out cost solve
        # time and only constrain a guess).
        if use_legs:
            t_pts = p.pred.grid.times_s[p.rods.points]
            self._lv_n = int(np.count_nonzero(t_pts <= prm.leg_rows_horizon_s + 1e-9))
            starts = np.searchsorted(p.pred.grid.move_of_interval, np.arange(p.pred.grid.n_moves))
            t_start = np.concatenate([[0.0], p.pred.grid.times_s])[starts]
            n_la = int(np.count_nonzero(t_start <= prm.leg_rows_horizon_s + 1e-9))
        m_lv = 6 * self._lv_n if (use_legs and prm.leg_vel_max_mps is not None) else 0
        m_la = 6 * n_la if (use_legs and prm.leg_acc_max_mps2 is not None) else 0
        m_lf = 6 * n_la if (use_legs and prm.leg_force_max_n is not None) else 0
        # Stopping-envelope rows at the last fine point (where the next problem starts):
        # pos_min <= p + v |v0| / (2 a_max) <= pos_max, the stopping-distance condition
        # p + v|v| / (2 a_max) in range, linearised about the present rate v0. Without
        # them a plan could reach a limit at speed between coarse points and leave the next
        # QP infeasible.
        kb = p.params.n_fine - 1
        self._brk = (p.pred.gam[kb][POS], p.pred.gam[kb][VEL], p.pred.phi[kb][POS],
                     p.pred.phi[kb][VEL], kb)  # fmt: skip
        # their bounds: the Table 4 box less the plan's box margin
        self._brk_lo = limits.pos_min + prm.box_margin
        self._brk_hi = limits.pos_max - prm.box_margin
        acc_max = np.asarray(limits.acc_max, dtype=float)
        self._box_brk_args = (
            (p.box.ax, p.box.lo, p.box.hi),
            (*self._brk[:4], acc_max, self._brk_lo, self._brk_hi),
        )
        self._u_range = (np.ascontiguousarray(p.lb[:6]), np.ascontiguousarray(p.ub[:6]))
        self._realised_bounds = (
            np.asarray(limits.pos_min, dtype=float),
            np.asarray(limits.pos_max, dtype=float),
            self._neg_vel_max,
            np.asarray(limits.vel_max, dtype=float),
            -acc_max,
            acc_max,
            np.full(6, self.geometry.rod_min_m),
            np.full(6, self.geometry.rod_max_m),
        )
        m_brk = 6
        self._a_full = np.zeros((m_box + m_brk + m_rod + m_lv + m_la + m_lf, p.pred.n_u))
        self._m_rod, self._m_lv, self._m_la, self._m_lf = m_rod, m_lv, m_la, m_lf
        if m_la or m_lf:
            # Leg-acceleration rows: move j's legs accelerate by J(pose at its start) u_j; the
            # Jacobian is taken at the rod point that starts the move (for the first move, the
            # first rod point, one period ahead: saves an IK Jacobian per step). The leg-force
            # rows use the same points: f_j = J^-T (M u_j + G) there.
            pts = p.rods.points
            self._la_pt = np.array(
                [0 if i == 0 else int(np.flatnonzero(pts <= i - 1)[-1]) for i in starts[:n_la]]
            )
            # Their J_dot v term (the legs' acceleration at constant pose rate) from the
            # Jacobians at the neighbouring rod points of the linearisation trajectory.
            t_rod = p.pred.grid.times_s[pts]
            nxt = np.minimum(self._la_pt + 1, pts.size - 1)
            prv = np.maximum(self._la_pt - 1, 0)
            self._la_fd = (prv, nxt, 1.0 / (t_rod[nxt] - t_rod[prv]))
        # The leg rows after the rods, counted from the first rod row: leg-speed rows, and the
        # first leg-acceleration and leg-force rows (-1: none; move j's 6 x 6 block sits at
        # rows 6 j, columns 6 j of its group).
        self._leg_layout = (
            m_lv,
            m_rod + m_lv if m_la else -1,
            m_rod + m_lv + m_la if m_lf else -1,
        )
        self._a_full[:m_box] = p.box.a
        self._m_brk = m_brk
        self._m_box = m_box
        # Soft-QP slack groups: Table 4 box, stopping envelope, rods, leg speed, leg
        # acceleration, leg force.
        sizes = (m_box, m_brk, m_rod, m_lv, m_la, m_lf)
        self._soft_groups = np.repeat(np.arange(len(sizes)), sizes)
        price = prm.soft_price or 0.0
        self._soft_prices = np.array(
            [price, price, price * prm.soft_rod_factor, price, price, price]
        )
        h = p.cost.h if p.jerk_h is None else p.cost.h + p.jerk_h
        self._h = np.ascontiguousarray(0.5 * (h + h.T))
        # Rod rows of the first (realised) point use the exact stroke, no margin: that point's
        # linearisation error is second order in 10 ms of motion, and a margin there would make
        # the QP infeasible whenever the state has already entered the margin band.
        if p.rods is not None:
            self._rod_lo_adj = np.zeros(m_rod)
            self._rod_hi_adj = np.zeros(m_rod)
            first = min(self.params.rod_margin_first_m, p.rods.margin_m)
            self._rod_lo_adj[:6] = first - p.rods.margin_m
            self._rod_hi_adj[:6] = p.rods.margin_m - first
            self._lin_clip = (
                np.asarray(limits.pos_min, dtype=float),
                np.asarray(limits.pos_max, dtype=float),
                self._neg_vel_max,
                np.asarray(limits.vel_max, dtype=float),
            )
            self._leg_row_args = {r: self._leg_row_arguments(r) for r in (False, True)}
        self._times = p.pred.grid.times_s
        # Yaw frame with DAQP's LDP form: pre-transformed rows. The box rows of U' are
        # A (E_rest + cos E_xy + sin K) R^-1: three fixed matrices (no per-step product).
        self._rinv = None
        if self.params.yaw_frame and hasattr(self.backend, "row_transform"):
            self._rinv = self.backend.row_transform(self._h)
        if self._rinv is not None:
            ab = p.box.a
            xy = np.zeros(ab.shape[1], dtype=bool)
            xy[0::6] = xy[1::6] = True
            a_rest = np.where(xy, 0.0, ab)
            a_xy = np.where(xy, ab, 0.0)
            a_k = np.zeros_like(ab)
            a_k[:, 0::6] = ab[:, 1::6]
            a_k[:, 1::6] = -ab[:, 0::6]
            box_t = tuple(np.ascontiguousarray(m @ self._rinv) for m in (a_rest, a_xy, a_k))
            # T R^-1 = R_rest + cos R_xy + sin R_k for the changing rows (A T R^-1 = A (T R^-1))
            ri = self._rinv
            r_rest = np.where(xy[:, None], 0.0, ri)
            r_xy = np.where(xy[:, None], ri, 0.0)
            r_k = np.zeros_like(ri)
            r_k[0::6] = -ri[1::6]
            r_k[1::6] = ri[0::6]
            tr = (r_rest, r_xy, r_k)
            self._tr_mix = _YawMix(tr, np.empty_like(ri))
            buf = getattr(self.backend, "row_buffer", None)
            self._a_t = buf(self._a_full.shape[0]) if buf is not None else None
            if self._a_t is None:
                self._a_t = np.zeros_like(self._a_full)
            self._box_mix = _YawMix(box_t, self._a_t[:m_box])
            self._yaw_cs: tuple[float, float] | None = None  # (cos, sin) of _a_t's box rows
            # the changing rows' constant factors, pre-multiplied the same way
            self._brk_mix = tuple(
                _YawMix(_yaw_parts(g, tr), np.empty_like(g)) for g in self._brk[:2]
            )
            if p.rods is not None:
                self._rod_mix = tuple(
                    _YawMix(_yaw_parts(g, tr), np.empty_like(g)) for g in (p.rods.p, p.rods.v)
                )
        self._a_rot = np.zeros_like(self._a_full)
        # Rough-air weight set: a second controller on the same model and state, whose
        # (always active) cue split also measures the roughness that selects it.
        self._rough_lane: MPCWashout | None = None
        if math.isfinite(prm.rough_enter_thr):
            self._rough_lane = MPCWashout(
                prm.rough_air(),
                self.dt_s,
                limits,
                self.geometry,
                preview,
                self.vestibular,
                payload=self.payload,
            )
        self.reset(CueSample(0.0, ONE_G_MPS2.copy(), np.zeros(3)))

    # -- interface --------------------------------------------------------------------------
    def reset(self, first: CueSample) -> None:
        """Platform at rest at neutral; reference filter adapted to ``first``."""
        u = cue_deviation(first.f_mps2, first.omega_rad_s)
        if not np.all(np.isfinite(u)):
            u = np.zeros(6)
        self._cue = u
        self._split.reset(u)
        self._xr = self._ves_d.steady_state(u)
        self._x = np.zeros(N_STATES)
        self._u_prev = np.zeros(6)
        self._ll0 = leg_lengths(np.zeros(6), self.geometry)
        self._plan = np.zeros(self.problem.pred.n_u)
        self._plan_age = 0
        self._x_at_plan = np.zeros(N_STATES)
        self._have_plan = False
        self._t_s = float(first.t_s)
        self.backend.reset()
        self.stats = MPCStats()
        # Warm-up: set the solver up now (Cholesky, workspace, first active set) so the first
        # real-time step does not pay for it. Its plan is kept; its statistics are not.
        try:
            self._solve()
        except Exception:  # noqa: BLE001 - a failed warm-up just leaves no plan
            self._have_plan = False
        self.stats = MPCStats()
        self._rough_on = False
        self._since_switch = 0  # periods
        self._hold = round(self.params.rough_hold_s / self.dt_s)
        if self._rough_lane is not None:
            self._rough_lane.reset(first)
            self._rough_lane.stats = self.stats

    def observe(self, pose: ArrayLike, vel: ArrayLike) -> None:
        """Re-synchronise the platform pose and rate (6 each) with a measurement."""
        p, v = np.asarray(pose, dtype=float), np.asarray(vel, dtype=float)
        if p.shape == (6,) and v.shape == (6,) and all_finite(p) and all_finite(v):
            self._x[POS] = p
            self._x[VEL] = v

    def step(self, sample: CueSample) -> PoseCommand:
        """Advance one period with the aircraft cue ``sample``; never raises."""
        t0 = time.perf_counter()
        st = self.stats
        # Reference filter: advance the held previous cue to the present, then take the new one.
        self._xr = self._ves_d.a @ self._xr + self._ves_d.b @ self._cue
        u_new = cue_deviation(sample.f_mps2, sample.omega_rad_s)
        if u_new.shape == (6,) and all_finite(u_new):
            self._cue = u_new
            self._split.update(u_new)
            if self._rough_lane is not None:
                self._rough_lane._split.update(u_new)
        else:
            st.fallbacks["bad_input"] += 1
        self._t_s = float(sample.t_s)
        if self._rough_lane is not None:
            self._schedule()
        u = None
        try:
            u = self._lane_solve() if self._rough_on else self._solve()
        except Exception:  # noqa: BLE001 - step() must never raise
            st.fallbacks["error"] += 1
            st.iterations.append(-1)
        if u is None:
            u = self._fallback()
        self._x, u = _advance(self._a0, self._b0, self._x, u, *self._u_range, self.params.yaw_frame)
        self._u_prev = u
        self._check_realised(u)
        st.step_times_s.append(time.perf_counter() - t0)
        return PoseCommand(self._x[POS].copy(), self._x[VEL].copy(), u.copy())

    # -- internals --------------------------------------------------------------------------
    _LANE_STATE = ("_x", "_u_prev", "_cue", "_xr", "_t_s", "_plan", "_plan_age", "_x_at_plan",
                   "_have_plan", "_ll0")  # fmt: skip
    """What the rough-air controller takes from this one to plan a step."""
    _PLAN_STATE = ("_plan", "_plan_age", "_x_at_plan", "_have_plan")
    """What it hands back."""

    def _schedule(self) -> None:
        """Choose the weight set for this step from the translational roughness (hysteresis
        ``rough_enter_thr`` / ``rough_leave_thr``, at least ``rough_hold_s`` between switches)."""
        prm = self.params
        self._since_switch += 1
        if self._since_switch >= self._hold:
            r = self._rough_lane._split.roughness()
            rough = max(r[0], r[1])
            if rough > prm.rough_enter_thr if not self._rough_on else rough < prm.rough_leave_thr:
                self._rough_on = not self._rough_on
                self._since_switch = 0
                self.stats.rough_switches += 1
        self.stats.rough_steps += self._rough_on

    def _lane_solve(self) -> F64 | None:
        """One plan of the rough-air controller from this controller's state."""
        lane = self._rough_lane
        for name in self._LANE_STATE:
            setattr(lane, name, getattr(self, name))
        try:
            return lane._solve()
        finally:
            for name in self._PLAN_STATE:
                setattr(self, name, getattr(lane, name))

    def _reference_horizon(self) -> F64:
        """Perceived reference at grid points 1..N (preview mode), shape (6N,)."""
        t = self._t_s + self._times
        idx = np.rint((t - self._preview_t[0]) / self.dt_s).astype(np.int64)
        idx = np.clip(idx, 0, self._preview_t.size - 1)
        return self._preview_r[idx].ravel()

    def _solve(self) -> F64 | None:
        p = self.problem
        st = self.stats
        x0 = self._x
        yaw = self.params.yaw_frame
        if yaw:
            # Decision variables: translational accelerations in the platform's present yaw
            # frame (what the head feels); the cost's model states are expressed in it.
            cy, sy = math.cos(x0[5]), math.sin(x0[5])
        xc, u_prev = _in_yaw_frame(x0, self._u_prev, yaw)
        fx, fr, fxr, fur, fut = self._gradient_maps
        if self.params.reference == "preview":
            terms: tuple = ((fr, self._reference_horizon()),)
        else:
            sus = self._split.sustained
            terms = ((fxr, self._xr), (fur, sus))
            if self._split.active:  # else the transient part is zero
                terms = (*terms, (fut, self._cue - sus))
        f = _gradient(fx, xc, terms, u_prev, self._jerk_g0)
        bl, bu = self._constraint_rows(x0)
        a_changed = True
        lb, ub, n_static = p.lb, p.ub, self._m_box
        a_qp = self._a_full
        pre_t = yaw and self._rinv is not None
        if yaw and not pre_t:
            a_qp = self._rotated_rows(cy, sy)
        if yaw:
            # |u'| bounds that keep the rotated fixed-frame components within Table 4.
            lb, ub = _scaled_xy_bounds(p.lb, p.ub, 1.0 / (abs(cy) + abs(sy)))
            n_static = 0
        a_t = self._transformed_rows(cy, sy) if pre_t else None
        res = self.backend.solve(self._h, f, a_qp, bl, bu, lb, ub, a_changed, n_static, a_dyn_t=a_t)
        st.solve_times_s.append(res.solve_time_s)
        st.iterations.append(res.iterations)
        x_qp = None if res.x is None else np.asarray(res.x, dtype=np.float64)
        solve_s = res.solve_time_s
        soft_step = False
        if res.status != "optimal" and self.params.soft_price is not None:
            # No plan meets every row (or the active set cycled on a degenerate set of rows):
            # plan the least-violating recovery instead of coasting.
            a_soft = self._rotated_rows(cy, sy) if yaw else self._a_full
            soft = solve_soft(
                self._h, f, a_soft, bl, bu, lb, ub, self._soft_groups, self._soft_prices
            )
            st.solve_times_s[-1] += soft.solve_time_s
            solve_s += soft.solve_time_s
            if soft.x is not None:
                st.soft_solves += 1
                st.max_slack = max(st.max_slack, soft.max_slack)
                st.slack_sum += float(soft.slack.sum())
                x_qp = soft.x
                soft_step = True
        elif res.status != "optimal":
            x_qp = None
        if x_qp is None or not all_finite(x_qp):
            st.fallbacks["infeasible" if res.status == "infeasible" else "failed"] += 1
            return None
        budget = self.params.time_budget_s
        if budget is not None and solve_s > budget:
            st.fallbacks["overrun"] += 1
            return None
        plan = x_qp
        if yaw:  # the plan is kept as fixed-frame inputs
            plan = _moves_in_fixed_frame(x_qp, cy, sy)
        if not soft_step:  # a relaxed plan breaks its rows by design (counted as slack)
            viol = max(row_violation(self._a_full, plan, bl, bu), bound_violation(x_qp, lb, ub))
            st.max_qp_violation = max(st.max_qp_violation, viol)
        self._plan = plan
        self._x_at_plan = x0.copy()
        self._plan_age = 0
        self._have_plan = True
        return plan[:6].copy()

    def _constraint_rows(self, x0: F64) -> tuple[F64, F64]:
        """Fill the changing rows of ``_a_full`` for state ``x0``; bounds ``bl``, ``bu``."""
        p = self.problem
        # The stopping envelope is linearised about the present rate (it changes by at most
        # a_max * 2 dt before that point).
        mb, m2 = self._m_box, self._m_box + self._m_brk
        n_rows = self._a_full.shape[0]
        bl, bu = np.empty(n_rows), np.empty(n_rows)
        box, brk = self._box_brk_args
        self._brk_c = _box_and_brake_rows(x0, box, brk, self._a_full[mb:m2], bl, bu)
        if p.rods is not None:
            self._rod_rows(x0, m2, bl[m2:], bu[m2:])
        return bl, bu

    def _recovering(self, x0: F64, jac0: F64) -> bool:
        """Whether the present state breaks the leg-speed bound or the rod stopping envelope.

        Without a soft QP, such a state (after fallbacks or an absurd accepted plan) would
        make those rows infeasible for many steps; then the step keeps only the position rows
        (Table 4 + rods). With the soft QP the rows stay and slack re-plans (dropping them let
        the state run further out: docs/design-notes.md), so this is not evaluated.
        """
        prm = self.params
        jv0 = np.abs(jac0 @ x0[VEL])
        if prm.leg_vel_max_mps is not None and float(jv0.max()) > prm.leg_vel_max_mps:
            return True
        if prm.rod_brake_acc_mps2 is None:
            return False
        c0 = self.dt_s + 0.5 * max(
            float((np.abs(x0[VEL]) / self.limits.acc_max).max()),
            float(jv0.max()) / prm.rod_brake_acc_mps2,
        )
        g0 = self._ll0 + c0 * (jac0 @ x0[VEL])
        m1 = min(prm.rod_margin_first_m, self.problem.rods.margin_m)
        geo = self.geometry
        return bool(np.any(g0 < geo.rod_min_m + m1) or np.any(g0 > geo.rod_max_m - m1))

    def _rod_rows(self, x0: F64, m2: int, bl: F64, bu: F64) -> None:
        """Rod, leg-speed, leg-acceleration and leg-force rows of ``_a_full`` from row ``m2`` on,
        their bounds into ``bl`` / ``bu`` (those rows' slices). The rods are linearised about
        the previous plan's trajectory, clipped to Table 4 (an absurd accepted plan, a solver
        returning garbage, must not linearise them about an impossible pose or rate), if it is
        current; else (after fallbacks: a stale plan predicts nonsense) about the present pose
        held."""
        held = self._plan_age > 0 or not self._have_plan
        pbar, vbar, lbar, jac = _rod_linearisation(
            x0, self._plan, held, self.problem.rods.kernel_maps, self._lin_clip,
            self.geometry.ik_args,
        )  # fmt: skip
        recover = self.params.soft_price is None and self._recovering(x0, jac[0])
        self.stats.recoveries += int(recover)
        brake, jac_la, lf_map = _leg_rows(
            x0, pbar, vbar, lbar, jac, self._leg_row_args[recover], self._a_full[m2:], bl, bu
        )
        self._rod_lin = (jac, brake, jac_la)
        self._lf_map = lf_map

    def _leg_row_arguments(self, recover: bool) -> _LegRowArgs:
        """:func:`_leg_rows`' constant arguments; ``recover`` drops the stopping envelope and
        lifts the leg-speed, acceleration and force bounds (see :meth:`_recovering`)."""
        prm, rods = self.params, self.problem.rods
        m_lv, la_row, lf_row = self._leg_layout
        if self._m_la or self._m_lf:
            prv, nxt, inv_dt = self._la_fd
            pts = (self._la_pt.astype(np.int64), prv.astype(np.int64), nxt.astype(np.int64),
                   np.asarray(inv_dt, dtype=float))  # fmt: skip
        else:
            pts = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        lifted = 1e9
        return _LegRowArgs(
            rods=rods.kernel_args,
            lo_adj=self._rod_lo_adj,
            hi_adj=self._rod_hi_adj,
            brake_on=prm.rod_brake_acc_mps2 is not None and not recover,
            acc_max=np.asarray(self.limits.acc_max, dtype=float),
            leg_vel_cap=math.inf if prm.leg_vel_max_mps is None else float(prm.leg_vel_max_mps),
            rod_brake_acc=float(prm.rod_brake_acc_mps2 or 1.0),
            dt_s=float(self.dt_s),
            m_lv=m_lv,
            vmax=lifted if recover else float(prm.leg_vel_max_mps or 0.0),
            la_pt=pts[0],
            prv=pts[1],
            nxt=pts[2],
            inv_dt=pts[3],
            la_row=la_row,
            amax=lifted if recover else float(prm.leg_acc_max_mps2 or 0.0),
            lf_row=lf_row,
            fmax=lifted if recover else float(prm.leg_force_max_n or 0.0) * 1e-3,
            payload=self.payload.kernel_args,
        )

    def _transformed_rows(self, cy: float, sy: float) -> F64:
        """All rows on the DAQP variables, ``_a_full T(psi) R^-1``, from pre-multiplied parts.

        Every changing row is a small Jacobian (or the stopping-envelope factor) times a
        constant map of the moves, so ``T R^-1`` is folded into those maps (three fixed parts
        each, combined with ``cos psi`` and ``sin psi``) instead of a (rows, n_u) x (n_u, n_u)
        product per step.
        """
        a_t = self._a_t
        mb, m2 = self._m_box, self._m_box + self._m_brk
        same_yaw = self._yaw_cs == (cy, sy)  # the box rows and T R^-1 are current
        self._yaw_cs = (cy, sy)
        if not same_yaw:
            self._box_mix(cy, sy)
        mix_p, mix_v = (m.kernel_args for m in self._brk_mix)
        _yawed_brake_rows(mix_p, mix_v, self._brk_c, cy, sy, a_t[mb:m2])
        if self.problem.rods is None:
            return a_t
        moves_rows = self._m_la or self._m_lf  # rows that take T R^-1 itself
        tr = self._tr_mix(cy, sy) if moves_rows and not same_yaw else self._tr_mix.out
        mix_p, mix_v = (m.kernel_args for m in self._rod_mix)
        leg_lin = (*self._rod_lin, self._lf_map)
        _yawed_leg_rows(mix_p, mix_v, cy, sy, leg_lin, tr, self._leg_layout, a_t[m2:])
        return a_t

    def _rotated_rows(self, cy: float, sy: float) -> F64:
        """Constraint rows on the yaw-frame inputs: ``U = T U'`` mixes each move's x / y columns
        (``_a_full`` keeps the fixed-frame rows for the violation check)."""
        a_rot = self._a_rot
        np.copyto(a_rot, self._a_full)
        ax, ay = self._a_full[:, 0::6], self._a_full[:, 1::6]
        a_rot[:, 0::6] = cy * ax + sy * ay
        a_rot[:, 1::6] = cy * ay - sy * ax
        return a_rot

    def _stoppable(self, pose: F64, vel: F64) -> bool:
        """Can every DOF still stop inside its Table 4 range at full deceleration?"""
        lim = self.limits
        d = vel * np.abs(vel) / (2.0 * lim.acc_max)
        return bool(np.all(pose + d <= lim.pos_max) and np.all(pose + d >= lim.pos_min))

    def _next_state_ok(self, u: F64) -> bool:
        lim = self.limits
        xn = self._a0 @ self._x + self._b0 @ u
        pose, vel = xn[POS], xn[VEL]
        if np.any(pose < lim.pos_min) or np.any(pose > lim.pos_max):
            return False
        if np.any(np.abs(vel) > lim.vel_max) or not self._stoppable(pose, vel):
            return False
        if self.params.rods:
            ll = leg_lengths(pose, self.geometry)
            g = self.geometry
            if np.any(ll < g.rod_min_m) or np.any(ll > g.rod_max_m):
                return False
        return True

    def _fallback(self) -> F64:
        st = self.stats
        grid = self.problem.pred.grid
        self._plan_age += 1
        if self._have_plan and self._plan_age <= self.params.max_shift_steps:
            j = grid.move_at(self._plan_age * self.dt_s)
            if j is not None:
                u = self._plan[6 * j : 6 * j + 6]
                if self._next_state_ok(u):
                    st.fallbacks["shifted"] += 1
                    return u.copy()
        st.fallbacks["brake"] += 1
        return self._brake()

    def _brake(self) -> F64:
        """Pull toward neutral (critically damped), within acceleration and rate limits; a DOF
        whose stopping distance reaches its Table 4 limit decelerates at full authority."""
        w = self.params.brake_omega_rad_s
        pos, vel = self._x[POS], self._x[VEL]
        lim = self.limits
        dt = self.dt_s
        u = -(2.0 * w * vel + w * w * pos)
        # Full braking where the stopping distance (plus one period of travel) eats the room.
        d = vel * np.abs(vel) / (2.0 * lim.acc_max) + vel * dt
        room = np.where(vel > 0.0, lim.pos_max - pos, pos - lim.pos_min)
        hard = np.abs(d) >= 0.8 * room
        u = np.where(hard, -np.sign(vel) * lim.acc_max, u)
        u = self._brake_legs(pos, vel, np.clip(u, -lim.acc_max, lim.acc_max))
        u = np.clip(u, -lim.acc_max, lim.acc_max)
        # Never push the rate past its limit within the period.
        return np.clip(u, (-lim.vel_max - vel) / dt, (lim.vel_max - vel) / dt)

    def _brake_legs(self, pos: F64, vel: F64, u: F64) -> F64:
        """The brake's input with every leg whose stopping distance (at ``rod_brake_acc_mps2``,
        default 4 m/s^2, plus one period) reaches its rod end decelerated at that rate: the
        pose-space pull toward neutral can cross the stroke ends, which are not a box in pose."""
        lbar, jac = lengths_and_jacobian(pos[None, :], self.geometry)
        ll, j = lbar[0], jac[0]
        ldot = j @ vel
        a_brk = self.params.rod_brake_acc_mps2 or MPCParams.rod_brake_acc_mps2
        g = self.geometry
        stop = ldot * np.abs(ldot) / (2.0 * a_brk) + ldot * self.dt_s
        room = np.where(ldot > 0.0, g.rod_max_m - ll, ll - g.rod_min_m)
        danger = np.abs(stop) >= 0.8 * room
        if not danger.any():
            return u
        a_leg = j @ u
        a_leg[danger] = -np.sign(ldot[danger]) * a_brk
        try:
            return np.linalg.solve(j, a_leg)
        except np.linalg.LinAlgError:
            return u

    def _check_realised(self, u: F64) -> None:
        st = self.stats
        v_pos, v_vel, v_acc, rod, ll = _realised_violations(
            self._x, u, self._realised_bounds, self.geometry.ik_args
        )
        st.max_box_violation = max(st.max_box_violation, max(v_pos, v_vel, v_acc))
        self._ll0 = ll
        st.max_rod_violation_m = max(st.max_rod_violation_m, rod)

    # -- introspection -------------------------------------------------------------------------
    @property
    def state(self) -> F64:
        """Copy of the internal model state ``[pos, vel, otolith, canal]`` (24,)."""
        return self._x.copy()

    def predicted_states(self) -> F64:
        """States (N, 24) at the grid points predicted by the last accepted plan from the state
        the plan was computed at (valid right after a successful step)."""
        return self.problem.pred.predict(self._x_at_plan, self._plan)
