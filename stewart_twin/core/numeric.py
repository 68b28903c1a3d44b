"""Small compiled checks shared by the per-tick code (the twin, the safety layer, the MPC)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["all_finite"]


@njit(cache=True)
def all_finite(x: NDArray[np.float64]) -> bool:
    """Whether every entry of the 1-D array ``x`` is finite (no NaN, no infinity)."""
    for v in x:
        if not math.isfinite(v):
            return False
    return True
