"""Scoring of a closed-loop run: perceived simulator motion against perceived aircraft motion.

Both signals are the output of the same vestibular model
(:func:`stewart_twin.perception.vestibular.perceive`)
sampled at the washout rate, in aircraft body axes, channel order :data:`CHANNELS`
(surge, sway, heave specific force in m/s^2; roll, pitch, yaw rate in rad/s).

Per channel ``i`` (``e = per - ref``)
-------------------------------------
* ``rms_error``: ``sqrt(mean(e^2))`` (m/s^2 or rad/s).
* ``nrmse``: ``rms_error / rms(ref - ref_rest)``, the error relative to the reference's own RMS
  *deviation from rest*. ``ref_rest`` is what the vestibular model perceives at rest (0 for the
  rates and surge/sway; ``0.4 * -g`` for heave, the otolith's DC gain times 1 g), so the gravity
  offset does not dilute the heave figure. ``None`` when the reference does not move
  (RMS deviation below 1e-9).
* ``corr``: Pearson correlation of ``per`` and ``ref`` (offset-invariant); ``None`` when either
  is constant.
* ``lag_ms``: the lag (ms) that maximises the normalised cross-correlation of ``per`` against
  ``ref`` within +-:data:`MAX_LAG_S`, refined to sub-sample precision with a parabola through
  the peak; positive means the simulator cue comes *after* the reference. ``None`` when either
  signal is constant or the maximum lies on the window's edge (no peak: the signals are not
  delayed copies of each other within 2 s).
* ``false_cue_s``: time (s) during which the perceived simulator cue deviation exceeds the
  Table 1 threshold of that channel with the sign opposite to the reference deviation.
* ``peak_error``: ``max |per - ref|``, the largest momentary mismatch (a jolt shows here long
  before it moves an RMS figure).
* ``false_cue_peak``: the largest ``|per - rest|`` among those wrong-sign, above-threshold
  samples (0 when there are none): how hard the worst false cue was felt.

The overall ``score``
---------------------
``score = mean_i(rms_error_i / scale_i)`` with ``scale_i = max(rms(ref_i - rest_i), threshold_i)``:
each channel's RMS perceived mismatch relative to the cue the pilot actually got in that channel
(its RMS deviation from rest), or to the Table 1 threshold
(:data:`stewart_twin.perception.vestibular.TABLE1`)
when the reference cue itself is below threshold, so imperceptible errors in a quiet channel do not
count as large. Equal weight over the six channels. Lower is better, 0 is a perfect match, a
parked platform scores at most 1 per channel; the same formula for every washout.

Why not plain ``rms_error / threshold`` (available as ``score_thresholds``): it is dominated by the
sustained g-load of recovery pulls, which no hexapod can render, so it barely separates a parked
platform from the best washout. Normalising by the cue each channel carries keeps every channel's
fidelity visible (the comparison is in the README).
:func:`null_score` gives the score of a platform that does not move, for context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.perception.vestibular import (
    DEFAULT_MODEL,
    TABLE1,
    PerceptionThresholds,
    VestibularModel,
)

F64 = NDArray[np.float64]

CHANNELS: tuple[str, ...] = DOF_NAMES
"""Scored channels: surge, sway, heave (specific force), roll, pitch, yaw (rate)."""

MAX_LAG_S: float = 2.0
"""Largest lag (s) searched by the cross-correlation lag estimate."""

_FLAT = 1e-9  # RMS deviation below this counts as "signal does not move"


@dataclass(frozen=True)
class ChannelScore:
    """Mismatch metrics of one channel (see the module docstring for definitions).

    Attributes
    ----------
    rms_error : float
        RMS of ``per - ref`` (m/s^2 or rad/s).
    nrmse : float or None
        ``rms_error`` over the RMS deviation of the reference from rest.
    corr : float or None
        Pearson correlation coefficient.
    lag_ms : float or None
        Cross-correlation lag of the simulator cue behind the reference (ms).
    false_cue_s : float
        Time with an above-threshold cue of the wrong sign (s).
    peak_error : float
        Largest ``|per - ref|`` (m/s^2 or rad/s).
    false_cue_peak : float
        Largest wrong-sign, above-threshold perceived deviation from rest (m/s^2 or rad/s).
    """

    rms_error: float
    nrmse: float | None
    corr: float | None
    lag_ms: float | None
    false_cue_s: float
    ref_rms: float = 0.0
    """RMS deviation of the reference from rest (same unit as ``rms_error``)."""
    peak_error: float = 0.0
    false_cue_peak: float = 0.0

    def as_dict(self) -> dict[str, float | None]:
        """JSON-ready mapping with the documented keys."""
        return {
            "rms_error": self.rms_error,
            "nrmse": self.nrmse,
            "corr": self.corr,
            "lag_ms": self.lag_ms,
            "false_cue_s": self.false_cue_s,
            "peak_error": self.peak_error,
            "false_cue_peak": self.false_cue_peak,
        }


def perceived_rest(model: VestibularModel | None = None) -> F64:
    """What the vestibular model perceives at rest, in channel order (6,).

    The DC response to ``f = (0, 0, -g)``, ``omega = 0``: ``(0, 0, -0.4 g, 0, 0, 0)`` for the
    literature model.
    """
    m = model or DEFAULT_MODEL
    u = np.array([0.0, 0.0, -GRAVITY_MPS2, 0.0, 0.0, 0.0])
    return m.ss.dc_gain() @ u


def rms(x: ArrayLike) -> float:
    """Root mean square of a 1-D signal."""
    a = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else 0.0


def pearson(a: ArrayLike, b: ArrayLike) -> float | None:
    """Pearson correlation of two equal-length signals; ``None`` if either is constant."""
    x = np.asarray(a, dtype=float) - np.mean(a)
    y = np.asarray(b, dtype=float) - np.mean(b)
    sx, sy = float(np.sqrt(x @ x)), float(np.sqrt(y @ y))
    scale = max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))))
    if sx <= _FLAT * scale * math.sqrt(x.size) or sy <= _FLAT * scale * math.sqrt(y.size):
        return None
    return float(np.clip((x @ y) / (sx * sy), -1.0, 1.0))


def xcorr_lag_s(
    ref: ArrayLike, sim: ArrayLike, dt_s: float, max_lag_s: float = MAX_LAG_S
) -> float | None:
    """Lag (s) of ``sim`` behind ``ref`` at the peak of their normalised cross-correlation.

    For each integer lag ``l`` in ``[-L, L]`` the Pearson correlation of ``ref[n]`` with
    ``sim[n + l]`` over the overlapping samples is computed (normalising per lag removes the
    bias of the plain sum towards lag 0); the peak is refined with a parabola through its two
    neighbours.

    Parameters
    ----------
    ref, sim : array_like (N,)
        Reference and simulator signal, same sample time.
    dt_s : float
        Sample time (s).
    max_lag_s : float
        Largest lag searched (s); capped at half the record.

    Returns
    -------
    float or None
        Lag (s), positive when ``sim`` lags ``ref``; ``None`` if either signal is constant or
        not finite, or the correlation has no peak inside the window (its maximum is on the
        boundary).
    """
    r = np.asarray(ref, dtype=float)
    s = np.asarray(sim, dtype=float)
    n = r.size
    if n < 4 or pearson(r, s) is None:
        return None
    max_lag = int(min(round(max_lag_s / dt_s), n // 2))
    lags = np.arange(-max_lag, max_lag + 1)
    c = _lag_correlations(r, s, max_lag)
    i = int(np.argmax(c))
    if i in (0, lags.size - 1) and max_lag > 0:
        return None  # no peak inside the search window: the lag is undefined
    frac = 0.0
    if 0 < i < lags.size - 1 and np.isfinite(c[i - 1]) and np.isfinite(c[i + 1]):
        den = c[i - 1] - 2.0 * c[i] + c[i + 1]
        if den < 0.0:
            frac = float(np.clip(0.5 * (c[i - 1] - c[i + 1]) / den, -0.5, 0.5))
    return float((lags[i] + frac) * dt_s)


def _lag_correlations(r: F64, s: F64, max_lag: int) -> F64:
    """Pearson correlation of ``r[n]`` with ``s[n + l]`` over their overlap, for every lag
    ``l`` in ``[-max_lag, max_lag]``; -inf where either part is flat by :func:`pearson`'s
    bound.

    From per-lag sums instead of a centred pass per lag: the overlap's sums and sums of
    squares by prefix sums, its cross sums as one product of the zero-padded windows of ``s``
    with ``r``, both signals centred on their record means first. Those sums subtract: where
    the prefix sums' worst-case rounding (``n`` eps of the record's sum of squares) could
    reach 1e-6 of an overlap's own centred sum of squares, or the overlap is near flat, the
    lag takes the centred pass instead (:func:`_overlap_correlation`).
    """
    n = r.size
    a = r - r.mean()
    b = s - s.mean()
    zero = np.zeros(1)
    ca, cb = np.concatenate([zero, np.cumsum(a)]), np.concatenate([zero, np.cumsum(b)])
    ca2, cb2 = np.concatenate([zero, np.cumsum(a * a)]), np.concatenate([zero, np.cumsum(b * b)])
    lags = np.arange(-max_lag, max_lag + 1)
    a0 = np.maximum(-lags, 0)  # the overlap is a[a0 : a0 + m] against b[b0 : b0 + m]
    b0 = np.maximum(lags, 0)
    m = n - np.abs(lags)
    pad = np.concatenate([np.zeros(max_lag), b, np.zeros(max_lag)])
    cross = np.lib.stride_tricks.sliding_window_view(pad, n) @ a  # row i: lag i - max_lag
    sa, sb = ca[a0 + m] - ca[a0], cb[b0 + m] - cb[b0]
    saa = ca2[a0 + m] - ca2[a0] - sa * sa / m
    sbb = cb2[b0 + m] - cb2[b0] - sb * sb / m
    sab = cross - sa * sb / m
    scale = max(1.0, float(np.max(np.abs(r))), float(np.max(np.abs(s))))
    flat = 10.0 * (_FLAT * scale) ** 2 * m
    tol = 1e6 * n * np.finfo(float).eps
    direct = (saa <= np.maximum(flat, tol * ca2[-1])) | (sbb <= np.maximum(flat, tol * cb2[-1]))
    c = np.full(lags.size, -np.inf)
    fast = ~direct
    c[fast] = sab[fast] / np.sqrt(saa[fast] * sbb[fast])
    for i in np.flatnonzero(direct):
        c[i] = _overlap_correlation(r, s, int(lags[i]), scale)
    return c


def _overlap_correlation(r: F64, s: F64, lag: int, scale: float) -> float:
    """Pearson correlation of ``r[n]`` with ``s[n + lag]`` over their overlap by a centred
    pass; -inf if either part is flat by :func:`pearson`'s bound (``scale`` its amplitude)."""
    n = r.size
    x, y = (r[: n - lag], s[lag:]) if lag >= 0 else (r[-lag:], s[: n + lag])
    x = x - x.mean()
    y = y - y.mean()
    sxx, syy = float(x @ x), float(y @ y)
    bound = (_FLAT * scale) ** 2 * x.size
    if sxx <= bound or syy <= bound:
        return -math.inf
    return float(x @ y) / math.sqrt(sxx * syy)


def false_cue_mask(ref_dev: ArrayLike, per_dev: ArrayLike, threshold: float) -> NDArray[np.bool_]:
    """Samples where ``|per_dev| > threshold`` with the sign opposite to ``ref_dev``.

    Both arguments are deviations from the perceived rest value. A sample counts when
    ``per_dev * ref_dev < 0`` (a zero reference has no sign, so it never counts).
    """
    r = np.asarray(ref_dev, dtype=float)
    p = np.asarray(per_dev, dtype=float)
    return (np.abs(p) > threshold) & (p * r < 0.0)


def false_cue_time_s(
    ref_dev: ArrayLike, per_dev: ArrayLike, threshold: float, dt_s: float
) -> float:
    """Time (s) of :func:`false_cue_mask` samples."""
    return float(np.count_nonzero(false_cue_mask(ref_dev, per_dev, threshold)) * dt_s)


def false_cue_peak(ref_dev: ArrayLike, per_dev: ArrayLike, threshold: float) -> float:
    """Largest ``|per_dev|`` among :func:`false_cue_mask` samples (0 when there are none)."""
    p = np.abs(np.asarray(per_dev, dtype=float))
    mask = false_cue_mask(ref_dev, per_dev, threshold)
    return float(p[mask].max()) if mask.any() else 0.0


def score_channel(
    ref: ArrayLike, per: ArrayLike, rest: float, threshold: float, dt_s: float
) -> ChannelScore:
    """All metrics of one channel; ``ref``/``per`` absolute, ``rest`` their rest value."""
    r = np.asarray(ref, dtype=float)
    p = np.asarray(per, dtype=float)
    if r.shape != p.shape or r.ndim != 1:
        raise ValueError(f"ref and per must be equal 1-D arrays, got {r.shape}, {p.shape}")
    e_rms = rms(p - r)
    ref_rms = rms(r - rest)
    nrmse = e_rms / ref_rms if ref_rms > _FLAT else None
    lag = xcorr_lag_s(r, p, dt_s)
    return ChannelScore(
        rms_error=e_rms,
        nrmse=nrmse,
        corr=pearson(r, p),
        lag_ms=None if lag is None else 1e3 * lag,
        false_cue_s=false_cue_time_s(r - rest, p - rest, threshold, dt_s),
        ref_rms=ref_rms,
        peak_error=float(np.max(np.abs(p - r))) if r.size else 0.0,
        false_cue_peak=false_cue_peak(r - rest, p - rest, threshold),
    )


def score_scales(ref_rms: ArrayLike, thresholds: PerceptionThresholds = TABLE1) -> F64:
    """Per-channel normalisers ``max(ref_rms_i, threshold_i)`` of the overall score (6,)."""
    return np.maximum(np.asarray(ref_rms, dtype=float), thresholds.all6)


def score_from_rms(
    rms_error: ArrayLike, ref_rms: ArrayLike, thresholds: PerceptionThresholds = TABLE1
) -> tuple[float, F64]:
    """The overall score from per-channel RMS errors and reference RMS deviations.

    The one implementation of the formula (tuning and the optimal bound call it too).

    Returns
    -------
    (float, ndarray (6,))
        ``score`` and the per-channel terms ``rms_error_i / scale_i``.
    """
    terms = np.asarray(rms_error, dtype=float) / score_scales(ref_rms, thresholds)
    return float(np.mean(terms)), terms


def overall_score(
    channels: dict[str, ChannelScore], thresholds: PerceptionThresholds = TABLE1
) -> float:
    """The single figure of merit ``mean_i(rms_error_i / max(ref_rms_i, threshold_i))``."""
    err = [channels[name].rms_error for name in CHANNELS]
    ref = [channels[name].ref_rms for name in CHANNELS]
    return score_from_rms(err, ref, thresholds)[0]


def threshold_score(
    channels: dict[str, ChannelScore], thresholds: PerceptionThresholds = TABLE1
) -> float:
    """``mean_i(rms_error_i / threshold_i)``, reported as ``score_thresholds``."""
    thr = thresholds.all6
    return float(np.mean([channels[name].rms_error / thr[i] for i, name in enumerate(CHANNELS)]))


def _pair(ref: ArrayLike, per: ArrayLike) -> tuple[F64, F64]:
    """``ref`` and ``per`` as float arrays, checked to be both (N, 6)."""
    r = np.asarray(ref, dtype=float)
    p = np.asarray(per, dtype=float)
    if r.ndim != 2 or r.shape[1] != 6 or p.shape != r.shape:
        raise ValueError(f"ref and per must both be (N, 6), got {r.shape}, {p.shape}")
    return r, p


def score_perception(
    ref: ArrayLike,
    per: ArrayLike,
    dt_s: float,
    thresholds: PerceptionThresholds = TABLE1,
    model: VestibularModel | None = None,
) -> tuple[dict[str, ChannelScore], float]:
    """Score perceived simulator motion against perceived aircraft motion.

    Parameters
    ----------
    ref, per : array_like (N, 6)
        Perceived aircraft and perceived simulator motion, channel order :data:`CHANNELS`.
    dt_s : float
        Sample time (s).
    thresholds : PerceptionThresholds
        Table 1 thresholds (false cues, score weighting).
    model : VestibularModel, optional
        The model both were perceived with (defines the rest value).

    Returns
    -------
    (dict of str -> ChannelScore, float)
        Per-channel metrics and the overall ``score``.
    """
    r, p = _pair(ref, per)
    rest = perceived_rest(model)
    thr = thresholds.all6
    channels = {
        name: score_channel(r[:, i], p[:, i], float(rest[i]), float(thr[i]), dt_s)
        for i, name in enumerate(CHANNELS)
    }
    return channels, overall_score(channels, thresholds)


def perception_score(
    ref: ArrayLike,
    per: ArrayLike,
    thresholds: PerceptionThresholds = TABLE1,
    model: VestibularModel | None = None,
) -> float:
    """The overall ``score`` of :func:`score_perception` alone (same value), without the
    per-channel lag search and false-cue figures it does not depend on.

    ``ref``, ``per``: perceived aircraft and simulator motion (N, 6), channel order
    :data:`CHANNELS` (m/s^2, rad/s).
    """
    r, p = _pair(ref, per)
    rest = perceived_rest(model)
    err = [rms(p[:, i] - r[:, i]) for i in range(6)]
    ref_rms = [rms(r[:, i] - float(rest[i])) for i in range(6)]
    return score_from_rms(err, ref_rms, thresholds)[0]


def null_score(
    ref: ArrayLike,
    thresholds: PerceptionThresholds = TABLE1,
    model: VestibularModel | None = None,
) -> float:
    """The score of a platform that does not move (perceived simulator = rest), for context.

    A washout scoring above this did worse than parking the platform.
    """
    r = np.asarray(ref, dtype=float)
    rest = perceived_rest(model)
    ref_rms = np.sqrt(np.mean((r - rest) ** 2, axis=0))
    return score_from_rms(ref_rms, ref_rms, thresholds)[0]


def workspace_fraction(pose: ArrayLike, limits_min: ArrayLike, limits_max: ArrayLike) -> F64:
    """Peak use of the displacement box per axis, as a fraction of the binding limit (6,).

    A positive excursion is divided by ``limits_max``, a negative one by ``|limits_min|``; the
    result is the largest over time (1.0 = at the limit).
    """
    x = np.asarray(pose, dtype=float)
    lo = np.abs(np.asarray(limits_min, dtype=float))
    hi = np.asarray(limits_max, dtype=float)
    frac = np.where(x >= 0.0, x / hi, -x / lo)
    return frac.max(axis=0) if frac.shape[0] else np.zeros(x.shape[-1])


def percentiles_ms(times_s: ArrayLike) -> dict[str, float] | None:
    """Median, p99 and max (ms) of a list of durations (s); ``None`` if empty."""
    t = np.asarray(times_s, dtype=float)
    if t.size == 0:
        return None
    return {
        "median_ms": float(1e3 * np.median(t)),
        "p99_ms": float(1e3 * np.percentile(t, 99)),
        "max_ms": float(1e3 * np.max(t)),
    }
