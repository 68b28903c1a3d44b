"""The aircraft cue time series that feeds every washout (from JSBSim or from a CSV file)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from stewart_twin.cues.validation import check_structure

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class CueSample:
    """One aircraft cue sample at the pilot station.

    Attributes
    ----------
    t_s : float
        Time (s).
    f_mps2 : ndarray (3,)
        Specific force, body axes (m/s^2); ``(0, 0, -g)`` in level 1 g flight.
    omega_rad_s : ndarray (3,)
        Body rates p, q, r (rad/s).
    """

    t_s: float
    f_mps2: F64
    omega_rad_s: F64


@dataclass(frozen=True)
class AircraftCues:
    """Pilot-station cues of one flight, uniformly or non-uniformly sampled.

    Attributes
    ----------
    name : str
        Scenario or file name.
    t_s : ndarray (N,)
        Strictly increasing time (s).
    f_mps2 : ndarray (N, 3)
        Specific force at the pilot station, body axes x fwd, y right, z down (m/s^2);
        level flight reads about ``(0, 0, -9.81)``.
    omega_rad_s : ndarray (N, 3)
        Body rates p, q, r (rad/s).
    euler_rad : ndarray (N, 3) or None
        Aircraft Z-Y-X Euler angles phi, theta, psi (rad), if known.
    extras : dict of str -> ndarray (N,)
        Further per-sample channels (e.g. ``alpha_rad``, ``airspeed_kts``, ``altitude_m``).
    phase : tuple of str or None
        Recovery-pilot phase per sample, if flown by the scripted pilot.
    """

    name: str
    t_s: F64
    f_mps2: F64
    omega_rad_s: F64
    euler_rad: F64 | None = None
    extras: dict[str, F64] = field(default_factory=dict)
    phase: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        check_structure(self.name, self.t_s, self.f_mps2, self.omega_rad_s, self.euler_rad)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Covered time span (s)."""
        return float(self.t_s[-1] - self.t_s[0])

    def sample(self, k: int) -> CueSample:
        """Sample ``k`` as a washout input."""
        return CueSample(float(self.t_s[k]), self.f_mps2[k], self.omega_rad_s[k])
