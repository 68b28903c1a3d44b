"""Physical and geometric constants shared by the whole chain (SI units)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["GRAVITY_MPS2", "HEAD_OFFSET_AIRCRAFT_M"]

GRAVITY_MPS2: float = 9.80665
"""Standard gravity (m/s^2)."""

HEAD_OFFSET_AIRCRAFT_M: NDArray[np.float64] = np.array([0.0, 0.0, -1.0])
"""Pilot's head (the twin's ``head_imu`` site) in the platform frame, aircraft axes (m): 1.0 m
above the centre of the platform joint plane (z down). World axes: ``frames.vec_aircraft_to_world``.
"""
HEAD_OFFSET_AIRCRAFT_M.setflags(write=False)
