"""Tuning of the classical washout on the FAA scenarios or a population (``stewart-twin tune``).

Problem
-------
Minimise the perceived mismatch ``score`` of :mod:`stewart_twin.perception.scoring` (mean over the
six channels of the RMS perceived error relative to each channel's cue), averaged over the four FAA
upset scenarios, subject to **zero rod-limit violations**: the exact inverse kinematics of every
commanded pose (100 Hz) must keep all six legs inside ``[rod_min + margin, rod_max - margin]``
(margin :data:`ROD_MARGIN_M`, the MPC's default margin, so both washouts get the same stroke).

Fast path (what the optimiser evaluates)
----------------------------------------
The MuJoCo loop costs seconds per scenario, far too slow for thousands of candidates, so each
candidate is evaluated on the *commanded* motion instead:

1. the classical washout's batch path
   (:meth:`~stewart_twin.washout.classical.ClassicalWashout.commands`: the kernels of its
   ``step``, vectorised where the attitude does not feed back);
2. exact rigid-body kinematics of the commanded pose at the pilot's head, sampled like the
   closed loop (:func:`stewart_twin.platform.head.head_motion`);
3. the linear vestibular model (:func:`stewart_twin.perception.vestibular.perceive`) and the score;
4. exact IK (:func:`stewart_twin.platform.kinematics.leg_lengths`) of every commanded pose.

It ignores the servo lag and structural dynamics of the twin and the safety layer (which, for a
candidate within the rod limits, should not intervene); the winner is verified in the MuJoCo
closed loop (``stewart-twin tune --verify``).

Optimiser
---------
:func:`pattern_search`, a deterministic compass search from the literature defaults, on
:data:`TUNED_BOUNDS` (default), or :func:`scipy.optimize.differential_evolution` (``best1bin``,
seeded, deferred updating, the defaults injected as ``x0``); candidates are evaluated in parallel
on the batch engine, and the result can only be at least as good as the defaults. Infeasible
candidates score ``PENALTY + 100 * excess_m`` (any feasible candidate beats any infeasible one). The
bounds keep every channel alive: high-pass gains at least 0.3 (translations) / 0.5 (rotations),
force scales at least 0.5, break frequencies at most 6 rad/s (translations) / 2 rad/s (rotations);
and, because bounds on single parameters cannot stop break frequency and damping together from
switching a channel off, a candidate whose direct gain at 1 rad/s falls below
:data:`GAIN_FLOOR_FRACTION` of the defaults' in any channel is infeasible. Per-channel results are
reported so any remaining trend is visible.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.batch.engine import Engine
from stewart_twin.perception.scoring import perceived_rest, score_from_rms
from stewart_twin.perception.vestibular import perceive
from stewart_twin.platform.head import head_motion
from stewart_twin.platform.kinematics import GEOMETRY, leg_lengths
from stewart_twin.washout.classical import (
    ClassicalFilters,
    ClassicalParams,
    classical_commands,
    direct_gains,
)

F64 = NDArray[np.float64]

ROD_MARGIN_M: float = 0.04
"""Stroke kept free at both rod ends by the tuned classical (m).

The safety layer (:mod:`stewart_twin.platform.safety`) keeps 0.02 m and starts braking legs that
approach that band with speed; the fast path does not model that braking, so a candidate must
stay clear of it for the fast path to predict the loop (docs/design-notes.md)."""

PENALTY: float = 1.0e3
"""Objective of an infeasible candidate (plus 100 x its rod excess in m)."""

GAIN_FLOOR_FRACTION: float = 0.5
"""Each direct channel's gain at 1 rad/s (:func:`~stewart_twin.washout.classical.direct_gains`)
must stay at least this fraction of the literature defaults' gain.

Without it the optimiser can move break frequencies and damping to their bounds and switch a
channel off while every gain stays inside its bound (docs/design-notes.md). Half the default
gain is the project's choice, not a published OMCT fidelity boundary; it keeps every channel
cueing in the band the OMCT reads."""

DEFAULT_GAINS_1RAD_S: F64 = direct_gains(ClassicalParams())
"""Direct-channel gains of the literature defaults at 1 rad/s (surge ... yaw)."""


def gain_deficit(p: ClassicalParams) -> float:
    """Sum over the six channels of the relative shortfall below the gain floor (0 = none)."""
    floor = GAIN_FLOOR_FRACTION * DEFAULT_GAINS_1RAD_S
    return float(np.sum(np.maximum(0.0, floor - direct_gains(p)) / floor))


TUNED_BOUNDS: dict[str, tuple[float, float]] = {
    # translational high-pass (eq 5)
    "hp_trans_gain_x": (0.3, 1.0),
    "hp_trans_gain_y": (0.3, 1.0),
    "hp_trans_gain_z": (0.3, 1.0),
    "hp_trans_zeta_x": (0.5, 1.5),
    "hp_trans_zeta_y": (0.5, 1.5),
    "hp_trans_zeta_z": (0.5, 1.5),
    "hp_trans_omega_x_rad_s": (0.5, 6.0),
    "hp_trans_omega_y_rad_s": (0.5, 6.0),
    "hp_trans_omega_z_rad_s": (0.5, 6.0),
    "hp_trans_omega_m_x_rad_s": (0.05, 3.0),
    "hp_trans_omega_m_y_rad_s": (0.05, 3.0),
    "hp_trans_omega_m_z_rad_s": (0.05, 3.0),
    # rotational high-pass (eq 6)
    "hp_rot_gain_roll": (0.5, 1.0),
    "hp_rot_gain_pitch": (0.5, 1.0),
    "hp_rot_gain_yaw": (0.5, 1.0),
    "hp_rot_zeta_roll": (0.5, 1.5),
    "hp_rot_zeta_pitch": (0.5, 1.5),
    "hp_rot_zeta_yaw": (0.5, 1.5),
    "hp_rot_omega_roll_rad_s": (0.1, 2.0),
    "hp_rot_omega_pitch_rad_s": (0.1, 2.0),
    "hp_rot_omega_yaw_rad_s": (0.1, 2.0),
    # tilt coordination (eqs 7-9) and the scaling/limiting in front of it
    "lp_tilt_zeta_x": (0.5, 1.5),
    "lp_tilt_zeta_y": (0.5, 1.5),
    "lp_tilt_omega_x_rad_s": (1.0, 10.0),
    "lp_tilt_omega_y_rad_s": (1.0, 10.0),
    "f_scale_x": (0.5, 1.0),
    "f_scale_y": (0.5, 1.0),
    "f_limit_x_mps2": (0.5, 3.5),
    "f_limit_y_mps2": (0.5, 3.0),
}
"""Tuned parameters and their search bounds; every other field keeps its default."""


@dataclass(frozen=True)
class ScenarioData:
    """One scenario prepared for fast evaluation.

    Attributes
    ----------
    name : str
    dt_s : float
    f_mps2, omega_rad_s : ndarray (N, 3)
        Aircraft cues at the washout rate.
    reference : ndarray (N, 6)
        Perceived aircraft motion (absolute, adapted), as in the closed loop.
    """

    name: str
    dt_s: float
    f_mps2: F64
    omega_rad_s: F64
    reference: F64

    @staticmethod
    def from_cues(cues: Any, dt_s: float = 0.01) -> ScenarioData:
        """From :class:`~stewart_twin.cues.AircraftCues` uniform at ``dt_s``."""
        f = np.array(cues.f_mps2, dtype=float)
        w = np.array(cues.omega_rad_s, dtype=float)
        return ScenarioData(cues.name, dt_s, f, w, perceive(f, w, dt_s).all6)

    @property
    def ref_rms(self) -> F64:
        """RMS deviation of the perceived reference from rest, per channel (6,)."""
        return np.sqrt(np.mean((self.reference - perceived_rest()) ** 2, axis=0))


@dataclass(frozen=True)
class Evaluation:
    """Fast-path result of one parameter set on one scenario.

    Attributes
    ----------
    score : float
        The overall score (:func:`stewart_twin.perception.scoring.score_from_rms`, as in the closed
        loop).
    channel_score : ndarray (6,)
        Per-channel terms of the score (surge ... yaw).
    leg_min_m, leg_max_m : float
        Extremes of the exact-IK leg lengths of the commands (m).
    rod_excess_m : float
        Largest excursion beyond ``[rod_min + margin, rod_max - margin]`` (m; 0 if none).
    """

    score: float
    channel_score: F64
    leg_min_m: float
    leg_max_m: float
    rod_excess_m: float


def evaluate(
    params: ClassicalParams,
    data: ScenarioData,
    rod_margin_m: float = ROD_MARGIN_M,
    filters: ClassicalFilters | None = None,
) -> Evaluation:
    """Fast-path score and rod check of ``params`` on one scenario (see module docstring)."""
    pose, vel, acc = classical_commands(
        params, data.f_mps2, data.omega_rad_s, data.dt_s, filters=filters
    )
    f, om = head_motion(pose, vel, acc, data.dt_s)
    per = perceive(f, om, data.dt_s).all6
    err = per - data.reference
    _, ch = score_from_rms(np.sqrt(np.mean(err * err, axis=0)), data.ref_rms)
    ll = leg_lengths(pose)
    lo, hi = GEOMETRY.rod_min_m + rod_margin_m, GEOMETRY.rod_max_m - rod_margin_m
    lmin, lmax = float(ll.min()), float(ll.max())
    excess = max(0.0, lo - lmin, lmax - hi)
    if not np.all(np.isfinite(ch)):
        ch = np.full(6, np.inf)
    return Evaluation(float(np.mean(ch)), ch, lmin, lmax, excess)


def params_from_vector(x: Sequence[float], base: ClassicalParams | None = None) -> ClassicalParams:
    """:class:`ClassicalParams` with the :data:`TUNED_BOUNDS` fields set from ``x``."""
    return dataclasses.replace(
        base or ClassicalParams(), **{k: float(v) for k, v in zip(TUNED_BOUNDS, x, strict=True)}
    )


def vector_from_params(p: ClassicalParams) -> F64:
    """The :data:`TUNED_BOUNDS` fields of ``p`` as a vector (clipped into the bounds)."""
    lo = np.array([b[0] for b in TUNED_BOUNDS.values()])
    hi = np.array([b[1] for b in TUNED_BOUNDS.values()])
    return np.clip(np.array([getattr(p, k) for k in TUNED_BOUNDS]), lo, hi)


def objective(x: Sequence[float], data: Sequence[ScenarioData]) -> float:
    """Mean fast-path score over the scenarios; a penalty when infeasible.

    Infeasible: a direct channel below the gain floor (:data:`GAIN_FLOOR_FRACTION`,
    ``PENALTY + 100 * deficit``) or a rod excess (``PENALTY + 100 * excess_m``).
    """
    scen = data
    try:
        p = params_from_vector(x)
    except ValueError:
        return 2.0 * PENALTY
    deficit = gain_deficit(p)
    if deficit > 0.0:
        return PENALTY + 100.0 * deficit
    filt = ClassicalFilters.build(p, scen[0].dt_s)
    evs = [evaluate(p, d, filters=filt if d.dt_s == scen[0].dt_s else None) for d in scen]
    excess = max(e.rod_excess_m for e in evs)
    if excess > 0.0:
        return PENALTY + 100.0 * excess
    s = float(np.mean([e.score for e in evs]))
    return s if math.isfinite(s) else 2.0 * PENALTY


def _objective_task(data: Sequence[ScenarioData], x: Sequence[float]) -> float:
    """:func:`objective` as an engine task (``data`` is placed on the workers once)."""
    return objective(x, data)


# --------------------------------------------------------------------------------------------
# The tuning run
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    params : ClassicalParams
        The winner.
    objective : float
        Its mean fast-path score (feasible) or penalty.
    default_objective : float
        The literature defaults' value of the same objective.
    n_evaluations : int
    wall_s : float
    settings : dict
        Seed, population, iterations, workers.
    """

    params: ClassicalParams
    objective: float
    default_objective: float
    n_evaluations: int
    wall_s: float
    settings: dict[str, Any]


def load_faa_data(dt_s: float = 0.01) -> list[ScenarioData]:
    """The four FAA scenarios flown (JSBSim) and prepared for evaluation."""
    from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues

    return [
        ScenarioData.from_cues(scenario_cues(resolve_scenario(n), dt_s=dt_s), dt_s)
        for n in FAA_SCENARIOS
    ]


def load_population_data(
    spec: str | Path, engine: Engine, dt_s: float = 0.01, flights: int | None = None
) -> tuple[list[ScenarioData], list[str]]:
    """The flyable flights of a sweep spec (all, or an evenly spaced subset of ``flights``),
    prepared for evaluation, and one line per flight that could not be flown
    (:func:`stewart_twin.batch.sweep.fly_population`)."""
    from stewart_twin.batch.sweep import fly_population

    flown, failed = fly_population(spec, engine, flights)
    return [ScenarioData.from_cues(c, dt_s) for c in flown], failed


def _bounds_arrays() -> tuple[F64, F64]:
    lo = np.array([b[0] for b in TUNED_BOUNDS.values()])
    hi = np.array([b[1] for b in TUNED_BOUNDS.values()])
    return lo, hi


def pattern_search(
    evaluate_batch: Callable[[list[F64]], list[float]],
    x0: F64,
    lo: F64,
    hi: F64,
    step0: float = 0.2,
    min_step: float = 0.01,
    max_sweeps: int = 12,
    progress: Callable[[str], None] | None = None,
    min_improvement: float = 0.0,
) -> tuple[F64, float, int]:
    """Deterministic compass search with combined moves, in bound-normalised coordinates.

    Each sweep polls ``x +- step * (hi - lo)`` along every coordinate (clipped into the bounds)
    as one parallel batch, then also evaluates the *combined* move (every coordinate moved in
    its improving direction, which pays off when the coordinates are nearly separable). The
    best point that improves on the incumbent by more than ``min_improvement`` is accepted;
    otherwise the step halves. Stops after ``max_sweeps`` sweeps or when the step falls below
    ``min_step``.

    Parameters
    ----------
    evaluate_batch : callable
        Objective of a list of points (one float each, lower is better; ``inf`` = infeasible),
        so a caller can evaluate a sweep's polls in parallel.
    x0 : ndarray (n,)
        Start point (clipped into the bounds).
    lo, hi : ndarray (n,)
        Bounds; also the scale of the steps.
    step0, min_step : float
        First and smallest step, as fractions of ``hi - lo``.
    max_sweeps : int
    progress : callable, optional
        Called with one line per sweep.
    min_improvement : float
        Objective decrease a move must exceed to be accepted (>= 0).

    Returns
    -------
    (x_best, f_best, n_evaluations)
    """
    span = hi - lo
    x = np.clip(np.asarray(x0, dtype=float), lo, hi)
    f = evaluate_batch([x])[0]
    n_eval = 1
    step = step0
    for sweep in range(max_sweeps):
        if step < min_step:
            break
        polls: list[F64] = []
        for i in range(x.size):
            for sgn in (1.0, -1.0):
                y = x.copy()
                y[i] = np.clip(y[i] + sgn * step * span[i], lo[i], hi[i])
                polls.append(y)
        vals = evaluate_batch(polls)
        n_eval += len(polls)
        comb = x.copy()
        for i in range(x.size):
            fp, fm = vals[2 * i], vals[2 * i + 1]
            if min(fp, fm) < f:
                comb[i] = polls[2 * i if fp <= fm else 2 * i + 1][i]
        cand, cval = polls, vals
        if not np.array_equal(comb, x):
            fc = evaluate_batch([comb])[0]
            n_eval += 1
            cand, cval = polls + [comb], vals + [fc]
        j = int(np.argmin(cval))
        if cval[j] < f - min_improvement:
            x, f = cand[j].copy(), float(cval[j])
        else:
            step *= 0.5
        if progress is not None:
            progress(f"sweep {sweep + 1}/{max_sweeps}: best {f:.4f}, step {step:.3f}")
    return x, f, n_eval


def tune(
    data: list[ScenarioData],
    seed: int = 8,
    popsize: int = 2,
    maxiter: int = 12,
    workers: int = 2,
    progress: Callable[[str], None] | None = None,
    method: str = "pattern",
    engine: Engine | None = None,
) -> TuneResult:
    """Tune :data:`TUNED_BOUNDS` on the fast path, starting from the literature defaults.

    Parameters
    ----------
    data : list of ScenarioData
    seed : int
        Seed of differential evolution (``method="de"``); the pattern search is deterministic.
        Same inputs -> same result, whatever ``workers`` or ``engine``.
    popsize : int
        DE population = ``popsize * len(TUNED_BOUNDS)``.
    maxiter : int
        Pattern-search sweeps or DE generations.
    workers : int
        Processes of the local cluster started when no ``engine`` is given (1 = serial, in this
        process).
    progress : callable, optional
        Called with one line per sweep / generation.
    method : str
        ``"pattern"`` (default: compass search from the defaults, :func:`pattern_search`) or
        ``"de"`` (:func:`scipy.optimize.differential_evolution`, defaults injected as ``x0``).
    engine : Engine, optional
        Started engine that evaluates each batch of candidates (a sweep's polls, a DE
        generation) as parallel tasks.
    """
    if method not in ("pattern", "de"):
        raise ValueError(f"tune: method must be 'pattern' or 'de', got {method!r}")
    if engine is not None:
        return _tune(data, seed, popsize, maxiter, progress, method, engine)
    with Engine(workers=0 if workers <= 1 else workers) as own:
        return _tune(data, seed, popsize, maxiter, progress, method, own)


def _tune(
    data: list[ScenarioData],
    seed: int,
    popsize: int,
    maxiter: int,
    progress: Callable[[str], None] | None,
    method: str,
    engine: Engine,
) -> TuneResult:
    from scipy.optimize import differential_evolution

    t0 = time.perf_counter()
    lo, hi = _bounds_arrays()
    x0 = vector_from_params(ClassicalParams())
    default_obj = objective(x0, data)
    gen = [0]
    shared = engine.scatter(data, broadcast=True)

    def batch(xs: Sequence[F64]) -> list[float]:
        return [float(v) for v in engine.map(_objective_task, list(xs), shared)]

    def cb(intermediate_result: Any) -> None:
        gen[0] += 1
        if progress is not None:
            progress(
                f"generation {gen[0]}/{maxiter}: best {intermediate_result.fun:.4f} "
                f"(defaults {default_obj:.4f}), {time.perf_counter() - t0:.0f} s"
            )

    if method == "pattern":

        def prog(msg: str) -> None:
            if progress is not None:
                progress(f"{msg} (defaults {default_obj:.4f}), {time.perf_counter() - t0:.0f} s")

        xb, fb, nfev = pattern_search(batch, x0, lo, hi, max_sweeps=maxiter, progress=prog)
    else:
        res = differential_evolution(
            objective,
            list(zip(lo, hi, strict=True)),
            args=(data,),
            strategy="best1bin",
            maxiter=maxiter,
            popsize=popsize,
            tol=0.0,
            mutation=(0.5, 1.0),
            recombination=0.7,
            seed=seed,
            polish=False,
            init="latinhypercube",
            x0=x0,
            updating="deferred",
            # DE maps its wrapper of ``objective(x, data)`` over a generation; the engine runs
            # the same objective on the workers' copy of ``data``
            workers=lambda _wrapped_objective, xs: batch(list(xs)),
            callback=cb,
        )
        xb, fb, nfev = res.x, float(res.fun), int(res.nfev)
    return TuneResult(
        params=params_from_vector(xb),
        objective=float(fb),
        default_objective=float(default_obj),
        n_evaluations=int(nfev),
        wall_s=time.perf_counter() - t0,
        settings={
            "method": method,
            "seed": seed,
            "popsize": popsize,
            "maxiter": maxiter,
            "workers": engine.n_workers,
        },
    )
