"""Cue validation: the one set of checks and screening bounds every cue source and consumer uses.

Three levels, from cheap to strict:

* structure (:func:`check_structure`): 1-D time with at least two samples, ``(N, 3)`` channels,
  strictly increasing time; every :class:`~stewart_twin.cues.base.AircraftCues` satisfies it;
* first problem (:func:`first_problem`): the earliest sample with a non-finite or non-increasing
  time, a non-finite value or (with ``bounds``) a value beyond the screening bounds; the CSV
  reader and :func:`validate_cues` phrase it for their callers;
* screening: :func:`validate_cues` (a whole series before a run) and :func:`sample_ok` (one sample
  at run time, the safety layer's step mode), both against :data:`SCREENING_BOUNDS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.constants import GRAVITY_MPS2
from stewart_twin.core.errors import UserError

if TYPE_CHECKING:
    from stewart_twin.cues.base import AircraftCues, CueSample

F64 = NDArray[np.float64]

__all__ = [
    "SCREENING_BOUNDS",
    "CueBounds",
    "CueProblem",
    "check_sample_interval",
    "check_structure",
    "first_problem",
    "sample_ok",
    "validate_cues",
]


@dataclass(frozen=True)
class CueBounds:
    """Largest plausible cue components (screening, not physics).

    Attributes
    ----------
    f_mps2 : float
        Specific-force component bound (m/s^2).
    omega_rad_s : float
        Body-rate component bound (rad/s).
    """

    f_mps2: float = 10.0 * GRAVITY_MPS2
    omega_rad_s: float = math.radians(720.0)


SCREENING_BOUNDS = CueBounds()
"""10 g and 720 deg/s: beyond any aircraft, so only broken data fails them."""


@dataclass(frozen=True)
class CueProblem:
    """The first bad sample of a series.

    Attributes
    ----------
    index : int
        Sample index.
    quantity : str
        ``t_s``, ``f_mps2``, ``omega_rad_s``, ``euler_rad`` or the name of an extra channel.
    axis : int
        Component 0-2 (0 for ``t_s``).
    value : float
        The offending value.
    allowed : str
        What would have been allowed, in words.
    """

    index: int
    quantity: str
    axis: int
    value: float
    allowed: str


def check_structure(
    name: str, t_s: F64, f_mps2: F64, omega_rad_s: F64, euler_rad: F64 | None = None
) -> None:
    """Shapes and strictly increasing time of a cue series.

    Raises
    ------
    ValueError
        Naming the series and the failed property.
    """
    n = t_s.shape[0]
    if t_s.ndim != 1 or n < 2:
        raise ValueError(f"{name}: t_s must be 1-D with at least 2 samples")
    channels = {"f_mps2": f_mps2, "omega_rad_s": omega_rad_s}
    if euler_rad is not None:
        channels["euler_rad"] = euler_rad
    for attr, v in channels.items():
        if v.shape != (n, 3):
            raise ValueError(f"{name}: {attr} must have shape ({n}, 3)")
    if not np.all(np.diff(t_s) > 0.0):
        raise ValueError(f"{name}: t_s must be strictly increasing")


_AFTER_PREVIOUS = "finite and > the previous sample's time"


def first_problem(
    t_s: ArrayLike,
    f_mps2: ArrayLike,
    omega_rad_s: ArrayLike,
    euler_rad: ArrayLike | None = None,
    bounds: CueBounds | None = SCREENING_BOUNDS,
    extras: Mapping[str, ArrayLike] | None = None,
) -> CueProblem | None:
    """The earliest bad sample, or ``None``.

    Bad: a non-finite time or one not after the previous sample's, a non-finite value (also
    in the ``extras`` channels, each reported as quantity = its name, axis 0), and (unless
    ``bounds`` is ``None``) a specific-force or body-rate component beyond ``bounds``. At
    equal index the time comes first, then the channels in argument order.
    """
    t = np.asarray(t_s, dtype=float)
    f_lim = bounds.f_mps2 if bounds is not None else math.inf
    w_lim = bounds.omega_rad_s if bounds is not None else math.inf
    channels: list[tuple[str, F64, float, str]] = [
        ("f_mps2", np.asarray(f_mps2, dtype=float), f_lim, "m/s^2"),
        ("omega_rad_s", np.asarray(omega_rad_s, dtype=float), w_lim, "rad/s"),
    ]
    if euler_rad is not None:
        channels.append(("euler_rad", np.asarray(euler_rad, dtype=float), math.inf, "rad"))
    for name, v in (extras or {}).items():
        channels.append((name, np.asarray(v, dtype=float).reshape(-1, 1), math.inf, ""))
    n = t.shape[0]
    bad_t = ~np.isfinite(t)
    bad_t[1:] |= ~(np.diff(t) > 0.0)
    first = int(np.argmax(bad_t)) if bad_t.any() else n
    out = None
    if first < n:
        out = CueProblem(first, "t_s", 0, float(t[first]), _AFTER_PREVIOUS)
    for quantity, v, bound, unit in channels:
        rng = f"finite, |value| <= {bound:.6g} {unit}" if math.isfinite(bound) else "finite"
        for axis in range(v.shape[1]):
            bad = ~np.isfinite(v[:, axis]) | (np.abs(v[:, axis]) > bound)
            if bad.any():
                k = int(np.argmax(bad))
                if k < first:
                    first = k
                    out = CueProblem(k, quantity, axis, float(v[k, axis]), rng)
    return out


_AXES = {"f_mps2": "xyz", "omega_rad_s": "pqr", "euler_rad": ("phi", "theta", "psi")}


def _channel_name(problem: CueProblem) -> str:
    if problem.quantity == "t_s":
        return "t_s"
    axis = _AXES[problem.quantity][problem.axis]
    if problem.quantity == "euler_rad":
        return f"{axis}_rad"
    head, _, unit = problem.quantity.partition("_")
    return f"{head}_{axis}_{unit}"


def validate_cues(cues: AircraftCues, bounds: CueBounds = SCREENING_BOUNDS) -> None:
    """Screening of a whole cue series before anything runs.

    Raises
    ------
    UserError
        For the first bad sample (:func:`first_problem`); the message names the series, the
        sample index and time, the channel, the value and the allowed range.
    """
    problem = first_problem(cues.t_s, cues.f_mps2, cues.omega_rad_s, cues.euler_rad, bounds)
    if problem is None:
        return
    t = np.asarray(cues.t_s, dtype=float)
    k = problem.index
    t_txt = f"{t[k]:.6g} s" if math.isfinite(t[k]) else "invalid time"
    prev = f" (previous {t[k - 1]:.6g} s)" if problem.quantity == "t_s" and k > 0 else ""
    raise UserError(
        f"{cues.name}: bad cue sample {k} at t = {t_txt}: {_channel_name(problem)} = "
        f"{problem.value!r}{prev}; allowed: {problem.allowed}"
    )


def sample_ok(
    sample: CueSample, last_t_s: float | None, bounds: CueBounds = SCREENING_BOUNDS
) -> bool:
    """Run-time screening of one sample: finite time after ``last_t_s``, values within ``bounds``.

    Never raises: anything that is not a well-formed sample is ``False``.
    """
    try:
        t = float(sample.t_s)
        f = np.asarray(sample.f_mps2, dtype=float)
        w = np.asarray(sample.omega_rad_s, dtype=float)
        return (
            math.isfinite(t)
            and f.shape == (3,)
            and w.shape == (3,)
            and bool(np.all(np.abs(f) <= bounds.f_mps2))
            and bool(np.all(np.abs(w) <= bounds.omega_rad_s))
            and (last_t_s is None or t > last_t_s)
        )
    except (TypeError, ValueError, AttributeError):
        return False


def check_sample_interval(dt_s: float) -> float:
    """``dt_s`` as a float if it is a positive finite sample interval (s), else ValueError."""
    dt = float(dt_s)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"dt_s must be a positive finite number, got {dt_s}")
    return dt
