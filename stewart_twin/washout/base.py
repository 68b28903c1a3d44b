"""The interface every washout implements, so the closed loop can swap one for another.

A washout is stepped at its own fixed rate ``dt_s`` (100 Hz by default) with one aircraft cue
sample and returns one platform pose command. All quantities use the aircraft convention of
:mod:`stewart_twin.core.frames` (x forward, y right, z down); the pose is relative to neutral.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from stewart_twin.cues.base import CueSample

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PoseCommand:
    """Platform pose command relative to neutral, with its first two time derivatives.

    Attributes
    ----------
    pose : ndarray (6,)
        ``[x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad]`` (aircraft convention, z down).
    vel : ndarray (6,)
        Time derivative of ``pose`` (m/s, rad/s); Euler-angle rates, not body rates.
    acc : ndarray (6,)
        Second time derivative of ``pose`` (m/s^2, rad/s^2).
    """

    pose: F64
    vel: F64
    acc: F64

    @staticmethod
    def neutral() -> PoseCommand:
        """The parked (neutral, at rest) command."""
        return PoseCommand(np.zeros(6), np.zeros(6), np.zeros(6))


@runtime_checkable
class Washout(Protocol):
    """Step interface shared by the classical and the MPC washout.

    ``reset(first)`` adapts the internal filters to the first sample (steady 1 g trimmed flight
    gives a neutral platform); ``step(sample)`` advances by ``dt_s`` and returns the command.
    """

    dt_s: float

    def reset(self, first: CueSample) -> None:
        """Re-initialise, adapted to the cue sample ``first``."""
        ...

    def step(self, sample: CueSample) -> PoseCommand:
        """Advance one period with ``sample`` and return the platform command."""
        ...
