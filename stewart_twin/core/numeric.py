"""Small compiled checks shared by the per-tick code (the twin, the safety layer, the MPC)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["all_finite", "clip_value"]


@njit(cache=True)
def all_finite(x: NDArray[np.float64]) -> bool:
    """Whether every entry of the 1-D array ``x`` is finite (no NaN, no infinity)."""
    for v in x:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def clip_value(v: float, lo: float, hi: float) -> float:
    """``np.minimum(np.maximum(v, lo), hi)`` of one value, bit for bit: NaN stays NaN and a tie
    gives the bound (numpy's choice, which decides the sign of a zero)."""
    if not v > lo and v == v:
        v = lo
    if not v < hi and v == v:
        v = hi
    return v
