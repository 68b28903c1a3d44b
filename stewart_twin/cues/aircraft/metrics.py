"""FAA upset and recovery numbers of one flight (from flown cues or a cue CSV with extras)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.aircraft.pilot import (
    RECOVERED_BANK_DEG,
    RECOVERED_GAMMA_DEG,
    faa_upset_met,
)


@dataclass(frozen=True)
class FlightMetrics:
    """Key numbers of an upset flight (angles in deg, altitudes in ft, load factors in g).

    Attributes
    ----------
    upset_time_s : float
        First sample of the ``recognition`` phase: where the FAA criterion was met (s).
    upset_phi_deg, upset_theta_deg : float
        Attitude at the upset point.
    upset_criterion_met : bool
        Whether that attitude meets :func:`~stewart_twin.cues.aircraft.pilot.faa_upset_met`.
    peak_nz_g, min_nz_g : float
        Extremes of the CG normal load factor.
    peak_pilot_nz_g, min_pilot_nz_g : float
        Extremes of ``-f_z / g`` at the pilot station.
    peak_pilot_f_g : float
        Largest ``|f| / g`` at the pilot station.
    min_altitude_agl_ft, altitude_loss_ft : float
        Lowest height above ground, and the start altitude minus the lowest altitude.
    recovered_time_s : float or None
        From this time to the end the aircraft stays wings level (< 5 deg) with the flight path
        within 3 deg of level; None if it does not end recovered.
    recovery_time_s : float or None
        ``recovered_time_s - upset_time_s``.
    end_phi_deg, end_gamma_deg : float
        Bank and flight path at the last sample.
    """

    upset_time_s: float
    upset_phi_deg: float
    upset_theta_deg: float
    upset_criterion_met: bool
    peak_nz_g: float
    min_nz_g: float
    peak_pilot_nz_g: float
    min_pilot_nz_g: float
    peak_pilot_f_g: float
    min_altitude_agl_ft: float
    altitude_loss_ft: float
    recovered_time_s: float | None
    recovery_time_s: float | None
    end_phi_deg: float
    end_gamma_deg: float


def flight_metrics(cues: AircraftCues, upset: str) -> FlightMetrics:
    """Measure an upset flight.

    Parameters
    ----------
    cues : AircraftCues
        Flown cues: Euler angles, ``phase`` and the extras ``gamma_rad``, ``nz_g``,
        ``altitude_m`` and ``altitude_agl_m`` are required.
    upset : str
        The scenario's upset kind (for the FAA criterion).
    """
    if cues.phase is None or cues.euler_rad is None:
        raise ValueError(f"{cues.name}: metrics need the phase and Euler-angle channels")
    for ch in ("gamma_rad", "nz_g", "altitude_m", "altitude_agl_m"):
        if ch not in cues.extras:
            raise ValueError(f"{cues.name}: metrics need the extra channel {ch!r}")
    phase = np.array(cues.phase)
    hits = np.flatnonzero(phase == "recognition")
    if hits.size == 0:
        raise ValueError(f"{cues.name}: no 'recognition' phase, the upset was never reached")
    k = int(hits[0])
    # wrap the (unwrapped) bank back to (-pi, pi]
    phi = np.angle(np.exp(1j * cues.euler_rad[:, 0]))
    theta = cues.euler_rad[:, 1]
    gamma = cues.extras["gamma_rad"]
    ok = (np.abs(phi) < math.radians(RECOVERED_BANK_DEG)) & (
        np.abs(gamma) < math.radians(RECOVERED_GAMMA_DEG)
    )
    recovered_time = None
    if ok[-1]:
        bad = np.flatnonzero(~ok)
        first_ok = int(bad[-1]) + 1 if bad.size else 0
        first_ok = max(first_ok, k)
        recovered_time = float(cues.t_s[first_ok])
    nz_pilot = -cues.f_mps2[:, 2] / GRAVITY_MPS2
    alt = cues.extras["altitude_m"]
    return FlightMetrics(
        upset_time_s=float(cues.t_s[k]),
        upset_phi_deg=math.degrees(phi[k]),
        upset_theta_deg=math.degrees(theta[k]),
        upset_criterion_met=faa_upset_met(upset, float(phi[k]), float(theta[k])),
        peak_nz_g=float(cues.extras["nz_g"].max()),
        min_nz_g=float(cues.extras["nz_g"].min()),
        peak_pilot_nz_g=float(nz_pilot.max()),
        min_pilot_nz_g=float(nz_pilot.min()),
        peak_pilot_f_g=float(np.linalg.norm(cues.f_mps2, axis=1).max() / GRAVITY_MPS2),
        min_altitude_agl_ft=float(cues.extras["altitude_agl_m"].min() / FT_TO_M),
        altitude_loss_ft=float((alt[0] - alt.min()) / FT_TO_M),
        recovered_time_s=recovered_time,
        recovery_time_s=None if recovered_time is None else recovered_time - float(cues.t_s[k]),
        end_phi_deg=math.degrees(phi[-1]),
        end_gamma_deg=math.degrees(gamma[-1]),
    )
