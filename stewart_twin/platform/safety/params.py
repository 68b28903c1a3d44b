"""Settings of the safety layer (validated, frozen)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from stewart_twin.cues.validation import SCREENING_BOUNDS

__all__ = ["SafetyParams"]


@dataclass(frozen=True)
class SafetyParams:
    """Safety-layer settings (validated).

    Attributes
    ----------
    rod_margin_m : float
        Leg commands stay inside ``[rod_min + margin, rod_max - margin]`` (m), ``[0, stroke/4)``.
    leg_vel_max_mps : float
        Leg speed bound (m/s). Table 4's heave velocity (1.1 m/s) maps through the neutral
        pose-rate Jacobian to 0.99 m/s per leg and surge 1.5 m/s to 0.65 m/s, so 1.0 m/s never
        cuts a single axis at its Table 4 rate; a typical electric cylinder of this size.
    leg_acc_max_mps2 : float
        Leg acceleration bound (m/s^2). Below Table 4's heave 8 m/s^2 mapped to a leg (7.2), so
        pure-heave accelerations above about 5.5 m/s^2 are slowed; it keeps the actuators out
        of their force range (measurement in docs/safety_limits.md).
    rod_brake_acc_mps2 : float
        Leg deceleration the pose-space braking plans with before an end stop (m/s^2), at most
        ``leg_acc_max_mps2`` (the per-leg backstop brakes at up to ``leg_acc_max_mps2``, so
        there is headroom for the plan's linearisation). One leg braking at 4 m/s^2 moves the
        pose at under Table 4's 100 deg/s^2 (largest inverse-Jacobian entry to a rotation is
        about 0.41 rad/m).
    estop_acc_mps2 : float
        Emergency-stop deceleration of the fastest leg (m/s^2), at most ``leg_acc_max_mps2``.
    approach_fraction : float
        Fraction of the Table 4 acceleration the pose stage plans with when it catches up
        with a target it could not follow, in (0, 1]; the rest is headroom for the target's
        own acceleration.
    f_bound_mps2 : float
        Largest plausible specific-force component of a cue (m/s^2); default the screening
        bound of :mod:`stewart_twin.cues.validation` (10 g).
    omega_bound_rad_s : float
        Largest plausible body-rate component of a cue (rad/s); default 720 deg/s (likewise).
    engage_ramp_s : float
        Raised-cosine ramp of the washout's authority in, after reset and after a fault (s);
        0 engages at once. After reset a first command at the parked pose (within 1 mm /
        1 mrad, a washout starting at rest) engages at once too: scaling a command that then
        moves only distorts it (the raised cosine's rate times the command's rate pushed an
        MPC at its Table 4 acceleration past it).
    park_ramp_s : float
        Shortest ramp back to park (s); lengthened so that peak rates stay below
        ``park_rate_fraction`` times the Table 1 thresholds (:func:`park_ramp_s_for`).
    park_rate_fraction : float
        Fraction of the Table 1 thresholds the park ramp may reach, in (0, 1].
    fk_tol_m, fk_max_iter :
        Forward-kinematics tolerance (m) and chord-Newton iterations for the commanded pose.
    """

    rod_margin_m: float = 0.02
    leg_vel_max_mps: float = 1.0
    leg_acc_max_mps2: float = 5.0
    rod_brake_acc_mps2: float = 4.0
    estop_acc_mps2: float = 5.0
    approach_fraction: float = 0.5
    f_bound_mps2: float = SCREENING_BOUNDS.f_mps2
    omega_bound_rad_s: float = SCREENING_BOUNDS.omega_rad_s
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
