"""Zero-phase resampling of cue time series onto a uniform grid.

Linear interpolation between neighbouring samples is a symmetric (non-causal) kernel, so it
introduces no phase lag: a sample that already lies on the new grid is returned unchanged, and
features do not shift in time. No causal filter is ever applied.
"""

from __future__ import annotations

import math

import numpy as np

from stewart_twin.cues import AircraftCues
from stewart_twin.cues.validation import check_sample_interval


def uniform_grid(duration_s: float, dt_s: float) -> np.ndarray:
    """``k * dt_s`` for ``k = 0 .. floor(duration_s / dt_s)`` (with a 1e-9 relative guard)."""
    n = int(math.floor(duration_s / dt_s * (1.0 + 1e-12) + 1e-9)) + 1
    return np.arange(n, dtype=np.float64) * dt_s


def resample_cues(
    cues: AircraftCues, dt_s: float, *, duration_s: float | None = None
) -> AircraftCues:
    """Resample onto ``t = 0, dt_s, 2 dt_s, ...`` measured from the first sample.

    Parameters
    ----------
    cues : AircraftCues
        Any strictly increasing (possibly non-uniform) series.
    dt_s : float
        New sample interval (s), > 0.
    duration_s : float, optional
        Keep only this span from the first sample (s); default the whole series.

    Returns
    -------
    AircraftCues
        Uniform, starting at ``t_s = 0``. Continuous channels are linearly interpolated (zero
        phase); Euler angles are unwrapped first so no interpolation crosses a +-pi jump (the
        result is continuous, e.g. psi may leave [0, 2 pi)); the phase label is the one in force
        at each new time (the last original sample at or before it).
    """
    check_sample_interval(dt_s)
    t0 = float(cues.t_s[0])
    t_rel = cues.t_s - t0
    span = float(t_rel[-1])
    if duration_s is not None:
        if not duration_s > 0.0:
            raise ValueError(f"duration_s must be > 0, got {duration_s}")
        span = min(span, float(duration_s))
    t_new = uniform_grid(span, dt_s)
    if t_new.shape[0] < 2:
        raise ValueError(f"{cues.name}: span {span} s is shorter than one step of {dt_s} s")

    def interp(y: np.ndarray) -> np.ndarray:
        return np.interp(t_new, t_rel, y)

    def interp3(y: np.ndarray) -> np.ndarray:
        return np.column_stack([interp(y[:, j]) for j in range(3)])

    euler = None
    if cues.euler_rad is not None:
        euler = interp3(np.unwrap(cues.euler_rad, axis=0))
    phase = None
    if cues.phase is not None:
        idx = np.searchsorted(t_rel, t_new, side="right") - 1
        idx = np.clip(idx, 0, len(cues) - 1)
        phase = tuple(cues.phase[i] for i in idx)
    return AircraftCues(
        name=cues.name,
        t_s=t_new,
        f_mps2=interp3(cues.f_mps2),
        omega_rad_s=interp3(cues.omega_rad_s),
        euler_rad=euler,
        extras={k: interp(v) for k, v in cues.extras.items()},
        phase=phase,
    )
