"""Fly one upset scenario in JSBSim with the recovery pilot and record the pilot-station cues.

:func:`fly` is the one entry point: it trims, enters the upset (fly-in or direct), lets the
scripted pilot recover, adds seeded turbulence and an optional wake-vortex encounter, and
returns the cues at the flight model rate
(:data:`~stewart_twin.cues.aircraft.jsbsim_source.FLIGHT_RATE_HZ`), ``t_s`` starting at 0.
The turbulence models and the wake encounter are described in
:mod:`stewart_twin.cues.aircraft.disturbances`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from stewart_twin.core.errors import SimulationError
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.aircraft.disturbances import (
    DEFAULT_WIND_20FT_KT,
    JSBSIM_SEED_RANGE,
    JSBSIM_TURB_TYPE,
    KT_FPS,
    SEVERITY_INDEX,
    TURBULENCE_MODELS,
    WakeEncounter,
)
from stewart_twin.cues.aircraft.jsbsim_source import FLIGHT_RATE_HZ, FlightModel, TrimResult
from stewart_twin.cues.aircraft.pilot import PilotConfig, RecoveryPilot

EXTRA_CHANNELS: tuple[str, ...] = (
    "alpha_rad",
    "beta_rad",
    "gamma_rad",
    "airspeed_kts",
    "altitude_m",
    "altitude_agl_m",
    "nz_g",
)
"""Extra channels of flown cues, in CSV column order (``phase`` follows them)."""


@dataclass(frozen=True)
class FlightSetup:
    """Everything :func:`fly` needs (built from a scenario by :mod:`stewart_twin.cues.scenario`).

    Attributes
    ----------
    name : str
        Label of the cues.
    aircraft : str
        ``"737"`` or ``"A320"``.
    weight_lb, altitude_ft, speed_kcas, heading_deg : float
        Trimmed start: gross weight (lb), altitude (ft), calibrated airspeed (kt), heading (deg).
    duration_s : float
        Flight time recorded (s).
    pilot : PilotConfig
        Entry and recovery behaviour.
    direct_theta_deg, direct_phi_deg : float
        Attitude of a direct entry (deg).
    turbulence_seed : int
        Seed of the gust generator.
    turbulence_sigma_fps : float
        RMS of the horizontal gust components (ft/s); vertical is 0.7 of it; 0 switches off.
    turbulence_tau_s : float
        Correlation time of the first-order (Dryden-like) gust filter (s).
    turbulence_model : str
        One of :data:`TURBULENCE_MODELS`; ``gusts`` uses the two fields above, the JSBSim
        models ``turbulence_severity`` and ``turbulence_wind_20ft_kt``; both use the seed.
    turbulence_severity : str or None
        ``light``, ``moderate`` or ``severe`` (:data:`SEVERITY_INDEX`); JSBSim models only.
    turbulence_wind_20ft_kt : float or None
        Wind 20 ft above ground (kt); default :data:`DEFAULT_WIND_20FT_KT` of the severity.
    wake : WakeEncounter or None
        The wake-vortex encounter, if any.
    """

    name: str
    aircraft: str
    weight_lb: float
    altitude_ft: float
    speed_kcas: float
    heading_deg: float
    duration_s: float
    pilot: PilotConfig
    direct_theta_deg: float = 0.0
    direct_phi_deg: float = 0.0
    turbulence_seed: int = 0
    turbulence_sigma_fps: float = 3.0
    turbulence_tau_s: float = 1.5
    turbulence_model: str = "gusts"
    turbulence_severity: str | None = None
    turbulence_wind_20ft_kt: float | None = None
    wake: WakeEncounter | None = None

    def __post_init__(self) -> None:
        model = self.turbulence_model
        if model not in TURBULENCE_MODELS:
            raise ValueError(f"turbulence_model must be one of {TURBULENCE_MODELS}, got {model!r}")
        if model != "gusts":
            if self.turbulence_severity not in SEVERITY_INDEX:
                raise ValueError(
                    f"turbulence_severity must be one of {tuple(SEVERITY_INDEX)} for the "
                    f"{model} model, got {self.turbulence_severity!r}"
                )
            lo, hi = JSBSIM_SEED_RANGE
            if not lo <= self.turbulence_seed <= hi:
                raise ValueError(
                    f"turbulence_seed must be in [{lo}, {hi}] for the {model} model, "
                    f"got {self.turbulence_seed}"
                )


@dataclass(frozen=True)
class FlightResult:
    """A flown scenario at the flight-model rate.

    Attributes
    ----------
    cues : AircraftCues
        Pilot-station cues, extras :data:`EXTRA_CHANNELS`, phase per sample; ``t_s`` from 0.
    trim : TrimResult
        The trimmed start.
    upset_time_s : float or None
        When the FAA criterion was met, or the wake encounter began (s; 0 for a direct entry;
        None for level flight).
    recovery_start_s : float or None
        First recovery input, after the recognition delay (s; None for level flight).
    settled_time_s : float or None
        When the pilot first reached the recovered tolerance (s).
    """

    cues: AircraftCues
    trim: TrimResult
    upset_time_s: float | None
    recovery_start_s: float | None
    settled_time_s: float | None


GUST_SMOOTHING_S: float = 0.25
"""Time constant of the second low-pass stage of the gusts (s): no white-noise jitter."""
GUST_FADE_IN_S: float = 2.0
"""The gusts fade in over this time (cosine ramp), so the first sample is the clean trim (s)."""


def gust_series(n_steps: int, dt_s: float, seed: int, sigma_fps: float, tau_s: float) -> np.ndarray:
    """Seeded smooth light turbulence, shape ``(n_steps, 3)`` (along, across, down; ft/s).

    A first-order Gauss-Markov process (correlation time ``tau_s``, RMS ``sigma_fps``
    horizontally and 0.7 of it vertically, started from its stationary distribution) is passed
    through a second first-order low-pass (:data:`GUST_SMOOTHING_S`), so the gust is
    differentiable, and faded in over :data:`GUST_FADE_IN_S` with a cosine ramp, so the flight
    starts exactly at the trim. Deterministic for a given seed.
    """
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((n_steps, 3))
    sig = sigma_fps * np.array([1.0, 1.0, 0.7])
    a = math.exp(-dt_s / tau_s)
    b = math.sqrt(1.0 - a * a)
    a2 = math.exp(-dt_s / GUST_SMOOTHING_S)
    # x[k] = a x[k-1] + b sig w[k], x[0] = sig w[0];  y[k] = a2 y[k-1] + (1 - a2) x[k], y[0] = x[0]
    drive = b * sig * w
    drive[0] = sig * w[0]
    x = lfilter([1.0], [1.0, -a], drive, axis=0)
    out = lfilter([1.0 - a2], [1.0, -a2], x, axis=0, zi=(a2 * x[0])[None, :])[0]
    t = np.arange(n_steps) * dt_s
    ramp = np.where(t < GUST_FADE_IN_S, 0.5 - 0.5 * np.cos(np.pi * t / GUST_FADE_IN_S), 1.0)
    return out * ramp[:, None]


def fly(setup: FlightSetup) -> FlightResult:
    """Fly ``setup`` and return the cues at :data:`FLIGHT_RATE_HZ`.

    Raises
    ------
    ConvergenceError
        If the trim fails.
    SimulationError
        If the entry never meets the FAA criterion, or the aircraft hits the ground.
    """
    dt = 1.0 / FLIGHT_RATE_HZ
    model = FlightModel(setup.aircraft, dt)
    trim = model.trim(
        altitude_ft=setup.altitude_ft,
        speed_kcas=setup.speed_kcas,
        heading_deg=setup.heading_deg,
        weight_lb=setup.weight_lb,
    )
    if setup.pilot.entry_mode == "direct":
        model.reinitialise_attitude(
            theta_rad=math.radians(setup.direct_theta_deg),
            phi_rad=math.radians(setup.direct_phi_deg),
            alpha_rad=trim.alpha_rad,
        )
    pilot = RecoveryPilot(setup.pilot, trim, dt)
    n = int(round(setup.duration_s * FLIGHT_RATE_HZ)) + 1
    if setup.turbulence_model == "gusts":
        gusts = gust_series(
            n, dt, setup.turbulence_seed, setup.turbulence_sigma_fps, setup.turbulence_tau_s
        )
    else:
        gusts = np.zeros((n, 3))
        sev = setup.turbulence_severity
        wind_kt = setup.turbulence_wind_20ft_kt
        model.start_turbulence(
            JSBSIM_TURB_TYPE[setup.turbulence_model],
            SEVERITY_INDEX[sev],
            (DEFAULT_WIND_20FT_KT[sev] if wind_kt is None else wind_kt) * KT_FPS,
            setup.turbulence_seed,
        )
    t = np.arange(n, dtype=np.float64) * dt
    wake = setup.wake
    if wake is not None:
        pulse = wake.shape(t)
        wake_moment, wake_wash = wake.roll_moment_ftlb * pulse, wake.downwash_fps * pulse
    f = np.empty((n, 3))
    omega = np.empty((n, 3))
    euler = np.empty((n, 3))
    extras = np.empty((n, len(EXTRA_CHANNELS)))
    phases: list[str] = []
    s = model.state()
    for k in range(n):
        f[k] = s.f_pilot_mps2
        omega[k] = s.omega_rad_s
        euler[k] = s.euler_rad
        extras[k] = (
            s.alpha_rad,
            s.beta_rad,
            s.gamma_rad,
            s.airspeed_kts,
            s.altitude_m,
            s.altitude_agl_m,
            s.nz_g,
        )
        if s.altitude_agl_m <= 0.0:
            raise SimulationError(f"{setup.name}: the aircraft hit the ground at t = {t[k]:.2f} s")
        controls = pilot.command(s)
        phases.append(pilot.phase)
        if k == n - 1:
            break
        psi = s.euler_rad[2]
        g_along, g_across, g_down = gusts[k]
        if wake is not None:
            g_down += wake_wash[k]
            model.set_roll_moment_ftlb(wake_moment[k])
        model.set_gust_ned_fps(
            g_along * math.cos(psi) - g_across * math.sin(psi),
            g_along * math.sin(psi) + g_across * math.cos(psi),
            g_down,
        )
        model.set_controls(controls)
        s = model.step()
    euler = np.unwrap(euler, axis=0)
    cues = AircraftCues(
        name=setup.name,
        t_s=t,
        f_mps2=f,
        omega_rad_s=omega,
        euler_rad=euler,
        extras={name: np.ascontiguousarray(extras[:, j]) for j, name in enumerate(EXTRA_CHANNELS)},
        phase=tuple(phases),
    )
    if setup.pilot.upset != "level" and (
        pilot.upset_time_s is None or pilot.recovery_start_s is None
    ):
        raise SimulationError(
            f"{setup.name}: duration {setup.duration_s:g} s ended before the recovery began "
            f"(phase {pilot.phase!r})"
        )
    return FlightResult(
        cues=cues,
        trim=trim,
        upset_time_s=pilot.upset_time_s,
        recovery_start_s=pilot.recovery_start_s,
        settled_time_s=pilot.settled_time_s,
    )
