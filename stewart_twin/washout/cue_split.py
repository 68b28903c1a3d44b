"""Split of the present aircraft cue into a sustained and a transient part (causal MPC reference).

A causal MPC must guess the cue over its horizon. Holding the present cue is right for the
smooth, sustained forces of an upset, and wrong for broadband input (turbulence), whose force
reverses within a second: planned as if held, every gust is worth a tilt or a lever-arm
rotation, i.e. a rotational false cue. :class:`CueSplit` keeps, per channel,

* a low-pass ``s`` of the cue (time constant ``tau_s``),
* the running mean square ``m`` (window ``window_s``) of the cue's content above ``rough_hz``
  (a one-pole high-pass),

and, with ``r0`` the roughness given in Table 1 thresholds (``rough_thr`` times the channel's
threshold), calls ``s + g (c - s)`` the sustained part, with the blend ``g = 1 / (1 + m / r0^2)``: a
smooth cue (``m << r0^2``) is held as it is, a rough one is held only as its low-pass, the rest
being a transient that the MPC predicts to decay. ``r0 = inf`` or ``tau_s = 0`` leaves the whole
present cue sustained.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

F64 = NDArray[np.float64]


def _one_pole_gain(dt_s: float, tau_s: F64) -> F64:
    """Per-period gain of a first-order low-pass (1 where ``tau_s`` is 0: pass-through)."""
    tau = np.asarray(tau_s, dtype=float)
    return np.where(tau > 0.0, -np.expm1(-dt_s / np.maximum(tau, 1e-300)), 1.0)


class CueSplit:
    """Running sustained / transient split of a 6-channel cue deviation.

    Parameters
    ----------
    dt_s : float
        Update period (s).
    tau_s : 6 floats
        Time constants of the sustained low-pass (s); 0: the present cue is sustained.
    rough_thr : 6 floats
        ``r0``, roughness (RMS above ``rough_hz``) at which the blend is one half, in units of
        ``thresholds``; ``inf``: always hold the present cue.
    thresholds : 6 floats
        Perception thresholds (m/s^2 for specific force, rad/s for rates).
    rough_hz : float
        Corner of the roughness high-pass (Hz).
    window_s : float
        Averaging window of the roughness (s).
    """

    def __init__(
        self,
        dt_s: float,
        tau_s: F64,
        rough_thr: F64,
        thresholds: F64,
        rough_hz: float = 1.0,
        window_s: float = 2.0,
    ) -> None:
        self._g_lp = _one_pole_gain(dt_s, np.asarray(tau_s, dtype=float))
        self._g_hp = float(_one_pole_gain(dt_s, np.array(1.0 / (2.0 * np.pi * rough_hz))))
        self._g_ms = float(min(1.0, dt_s / window_s))

        self._thr = np.asarray(thresholds, dtype=float)
        r0 = np.asarray(rough_thr, dtype=float) * self._thr
        self._inv_r0sq = np.where(np.isfinite(r0), 1.0 / np.maximum(r0, 1e-300) ** 2, 0.0)
        self.active = bool(np.any((np.asarray(tau_s) > 0.0) & (self._inv_r0sq > 0.0)))
        self.reset(np.zeros(6))

    def reset(self, cue: F64) -> None:
        """A cue held since forever: everything sustained, no roughness."""
        self._lp = np.array(cue, dtype=float)
        self._hp_lp = np.array(cue, dtype=float)
        self._ms = np.zeros(6)
        self.sustained = np.array(cue, dtype=float)

    def roughness(self) -> F64:
        """RMS of the cue above ``rough_hz`` over the window, in thresholds (6,) (0 when the
        split is not active: then it does not measure)."""
        return np.sqrt(self._ms) / self._thr

    def update(self, cue: F64) -> F64:
        """Take the present cue (6,), return its sustained part (6,) (also ``self.sustained``)."""
        if not self.active:
            self.sustained = cue
            return cue
        self.sustained = _split_step(
            np.asarray(cue, dtype=float),
            self._lp,
            self._hp_lp,
            self._ms,
            self._g_lp,
            self._g_hp,
            self._g_ms,
            self._inv_r0sq,
        )
        return self.sustained


@njit(cache=True)
def _split_step(
    cue: F64,
    lp: F64,
    hp_lp: F64,
    ms: F64,
    g_lp: F64,
    g_hp: float,
    g_ms: float,
    inv_r0sq: F64,
) -> F64:
    """One update of :class:`CueSplit`'s filters in place (``lp``, ``hp_lp``, ``ms``): the
    sustained low-pass, the roughness high-pass and mean square, and the blend
    ``lp + (cue - lp) / (1 + ms / r0^2)``; returns the sustained part."""
    out = np.empty(cue.shape[0])
    for i in range(cue.shape[0]):
        lp[i] += g_lp[i] * (cue[i] - lp[i])
        hp_lp[i] += g_hp * (cue[i] - hp_lp[i])
        hp = cue[i] - hp_lp[i]
        ms[i] += g_ms * (hp * hp - ms[i])
        g = 1.0 / (1.0 + ms[i] * inv_r0sq[i])
        out[i] = lp[i] + g * (cue[i] - lp[i])
    return out
