"""Engage, fault hold and park: the gain that ramps the washout's authority in and out.

After :meth:`ParkScheduler.reset` the gain ramps in (raised cosine over ``engage_ramp_s``).
A missing or non-finite command is a *fault*: the last valid target is held and washed back to
park with a raised-cosine ramp slow enough to stay below the Table 1 perception thresholds
(:func:`park_ramp_s_for`); valid commands then ramp back in. :meth:`ParkScheduler.begin_park`
(end of run) ramps out the same way and ignores further commands.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.perception.vestibular import TABLE1, PerceptionThresholds
from stewart_twin.platform.safety.params import SafetyParams

F64 = NDArray[np.float64]

__all__ = ["ParkScheduler", "engage_profile", "park_profile", "park_ramp_s_for", "raised_cosine"]


def raised_cosine(x: float) -> float:
    """``0.5 - 0.5 cos(pi x)`` for ``x`` clipped to [0, 1]."""
    x = min(max(x, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * x)


def engage_profile(t_s: float, ramp_s: float) -> float:
    """Authority ramping in: ``0`` at ``t <= 0``, raised cosine to ``1`` at ``t >= ramp_s``.

    Peak slope ``pi / (2 ramp_s)`` (1/s) and zero slope at both ends, so a pose scaled by it
    starts and ends with zero velocity.
    """
    if ramp_s <= 0.0:
        return 1.0 if t_s >= 0.0 else 0.0
    return raised_cosine(t_s / ramp_s)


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


AT_REST_TOL: float = 1e-3
"""A first command within this of the parked pose (m, rad; every DOF) engages at once."""


class ParkScheduler:
    """The engage / fault / park gain and the held target it scales.

    Parameters
    ----------
    params : SafetyParams
    dt_s : float
        Step (s).

    Attributes
    ----------
    phase : float
        Ramp position in [0, 1]; the gain is ``raised_cosine(phase)``.
    fault : bool
        Holding and washing back after a missing or non-finite command.
    park_requested : bool
        :meth:`begin_park` was called.
    """

    def __init__(self, params: SafetyParams, dt_s: float) -> None:
        self.params = params
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        """Parked, gain about to ramp in."""
        self.held = np.zeros(6)  # last valid, authority-scaled target (before the gain)
        self.phase = 0.0 if self.params.engage_ramp_s > 0.0 else 1.0
        self._first = True  # no command taken since reset
        self.fault = False
        self.park_requested = False
        self.ramp_down_s = self.params.park_ramp_s

    @property
    def gain(self) -> float:
        """Current gain in [0, 1]."""
        return raised_cosine(self.phase)

    def begin_park(self, pose: F64 | None) -> None:
        """Ramp out from ``pose`` (the platform's pose; ``None``: keep the held target)."""
        self.park_requested = True
        if pose is not None:
            # Ramp out from where the platform *is* (not from the last target, which it may
            # not have reached: after a fault, a limit or a brake), so the ramp's
            # sub-threshold rates are the platform's rates.
            self.held = pose.copy()
            self.phase = 1.0
        self._start_ramp_down()

    def target(self, pose: F64 | None, estopped: bool = False) -> F64:
        """Target pose of this step from the screened command ``pose`` (``None``: none valid).

        While parking or e-stopped commands are ignored, so a missing one is no fault.
        """
        dt = self.dt_s
        if pose is None and not (self.park_requested or estopped or self.fault):
            self.fault = True
            self._start_ramp_down()
        if pose is not None:
            self.fault = False
            if self._first and float(np.abs(pose - self.held).max()) <= AT_REST_TOL:
                # the washout starts at the parked pose: nothing to ramp in (scaling a command
                # that then moves would only distort it; the pose stage's limits still apply)
                self.phase = 1.0
            self._first = False
            if self.phase < 1.0:
                ramp = self.params.engage_ramp_s
                self.phase = 1.0 if ramp <= 0.0 else min(1.0, self.phase + dt / ramp)
            self.held = pose
        else:
            self.phase = max(0.0, self.phase - dt / self.ramp_down_s)
        return self.held * raised_cosine(self.phase)

    def _start_ramp_down(self) -> None:
        p = self.params
        self.ramp_down_s = park_ramp_s_for(
            self.held, fraction=p.park_rate_fraction, minimum_s=p.park_ramp_s
        )
