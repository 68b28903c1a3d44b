"""Disturbances of a flight: the turbulence models and the wake-vortex encounter.

Turbulence models (:data:`TURBULENCE_MODELS`)
---------------------------------------------
``gusts``
    The project's own smooth gust process (``flight.gust_series``): a Gauss-Markov velocity of
    a chosen RMS, no rotational components. It stays the default because the FAA four are defined
    with it (their recorded results stay bit-identical), and because it is a small smooth
    disturbance that breaks the symmetry of wings-level runs, not a turbulence level of the
    standard (the measured comparison is in ``docs/turbulence.md``).
``dryden``, ``tustin``
    JSBSim's MIL-F-8785C turbulence (``atmosphere/turb-type`` 3 and 4, JSBSim's ``ttMilspec``
    and ``ttTustin``: the same Dryden spectrum, discretised as in Yeager, NASA CR-1998-206937,
    or with the Tustin transform), with linear and rotational (p, q, r) components and the
    standard's scale lengths. Above 2000 ft AGL the intensity is the probability-of-exceedance
    curve (MIL-F-8785C Fig. 7, MIL-HDBK-1797) of :data:`SEVERITY_INDEX`: light 1e-2, moderate
    1e-3, severe 1e-5; below 1000 ft AGL it follows the wind 20 ft above ground (by default the
    standard's 15 / 30 / 45 kt); in between JSBSim interpolates. Seeded through
    ``simulation/randomseed`` after the trim, so a seed gives bit-identical flights.

Wake-vortex encounter
---------------------
:class:`WakeEncounter`: a rolling moment about the body x axis and a vertical wind, both a
``sin^2`` pulse of ``duration_s`` from ``t_s``; the moment goes through the aircraft copy's
external-reactions block (:data:`~stewart_twin.cues.aircraft.jsbsim_source.WAKE_MOMENT_PROPERTY`),
the wind through the gust inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_twin.core.frames import FT_TO_M
from stewart_twin.cues.aircraft.jsbsim_source import KT_MPS

TURBULENCE_MODELS: tuple[str, ...] = ("gusts", "dryden", "tustin")
"""``gusts``: ``flight.gust_series``; ``dryden`` / ``tustin``: JSBSim's MIL-F-8785C models."""
JSBSIM_TURB_TYPE: dict[str, int] = {"dryden": 3, "tustin": 4}
"""``atmosphere/turb-type`` of the JSBSim models (JSBSim ``ttMilspec`` and ``ttTustin``)."""
SEVERITY_INDEX: dict[str, int] = {"light": 3, "moderate": 4, "severe": 6}
"""Row of JSBSim's probability-of-exceedance table (MIL-F-8785C Fig. 7): light 1e-2, moderate
1e-3, severe 1e-5, the levels of MIL-F-8785C 3.7.2.1 and MIL-HDBK-1797."""
DEFAULT_WIND_20FT_KT: dict[str, float] = {"light": 15.0, "moderate": 30.0, "severe": 45.0}
"""Wind 20 ft above ground of each level (kt), MIL-F-8785C 3.7.2.2 (low-altitude intensity)."""
JSBSIM_SEED_RANGE: tuple[int, int] = (1, 2**31 - 2)
"""Seeds of JSBSim's generator that give distinct sequences (0 and 2**31 - 1 repeat seed 1)."""
KT_FPS: float = KT_MPS / FT_TO_M
"""Feet per second per knot."""


@dataclass(frozen=True)
class WakeEncounter:
    """A wake-vortex encounter: a rolling moment and a vertical wind, ``sin^2`` pulses.

    Attributes
    ----------
    t_s : float
        Start of the encounter (s from the start of the flight).
    duration_s : float
        Length of the pulse (s); both peak at ``t_s + duration_s / 2``.
    roll_moment_ftlb : float
        Peak rolling moment about the body x axis (ft lbf; > 0 rolls right).
    downwash_fps : float
        Peak vertical wind (ft/s; > 0 a down-wash, < 0 an up-wash).
    """

    t_s: float
    duration_s: float
    roll_moment_ftlb: float
    downwash_fps: float = 0.0

    def shape(self, t_s: np.ndarray) -> np.ndarray:
        """The pulse ``sin^2(pi (t - t_s) / duration_s)`` inside the encounter, 0 outside."""
        x = (np.asarray(t_s, dtype=np.float64) - self.t_s) / self.duration_s
        inside = (x > 0.0) & (x < 1.0)
        return np.where(inside, np.sin(np.pi * np.clip(x, 0.0, 1.0)) ** 2, 0.0)


DEFAULT_WAKE: WakeEncounter = WakeEncounter(
    t_s=10.0, duration_s=2.0, roll_moment_ftlb=1.0e6, downwash_fps=10.0
)
"""The encounter of ``upset = "wake"`` when ``[wake]`` gives no values. Unopposed, the moment
(about twice the full-aileron rolling moment of a 737 at 190 KCAS) rolls a 737 at 110 000 lb and
190 KCAS through 40-50 deg of bank in the 2 s after the onset; the down-wash lowers the angle of
attack by about 2 deg at its peak. Measured values in ``docs/turbulence.md``."""
