"""Bode figures of OMCT results (reads :class:`stewart_twin.analysis.omct.OmctResult` or
``omct.json``).

Layout: the usual OMCT sheet of ten small Bode plots, tests 1-5 in the upper half and 6-10 in
the lower half, gain (log) above phase (deg) for each test, log frequency axis (rad/s).
Several results (e.g. classical and MPC) can be overlaid.

Fidelity boundaries read by :func:`stewart_twin.analysis.omct_io.load_boundaries` are drawn as
shaded bands with their source in the title. Plotting only: the core never imports this module.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.analysis.omct import TESTS, OmctResult
from stewart_twin.analysis.omct_io import Boundaries
from stewart_twin.core.atomic import write_atomic

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class _Series:
    label: str
    freq: F64
    gain: dict[int, F64]
    phase: dict[int, F64]


def _series(res: OmctResult | dict[str, Any]) -> _Series:
    if isinstance(res, OmctResult):
        return _Series(
            res.washout,
            np.asarray(res.config.frequencies_rad_s, dtype=float),
            {r.test.number: r.gain for r in res.tests},
            {r.test.number: r.phase_deg for r in res.tests},
        )
    return _Series(
        str(res["washout"]),
        np.asarray(res["frequencies_rad_s"], dtype=float),
        {int(t["number"]): np.asarray(t["gain"], dtype=float) for t in res["tests"]},
        {int(t["number"]): np.asarray(t["phase_deg"], dtype=float) for t in res["tests"]},
    )


def plot_omct(
    results: OmctResult | dict[str, Any] | Sequence[OmctResult | dict[str, Any]],
    path: str | os.PathLike[str],
    boundaries: Boundaries | None = None,
    title: str | None = None,
) -> Path:
    """Draw the OMCT Bode sheet of one or more results and save it (PNG, atomically).

    Parameters
    ----------
    results : OmctResult or omct.json dict, or a sequence of them
        Overlaid in order.
    path : path-like
        Output image.
    boundaries : Boundaries, optional
        Drawn as shaded bands.
    title : str, optional

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [results] if isinstance(results, OmctResult | dict) else list(results)
    series = [_series(r) for r in items]
    fig, axes = plt.subplots(4, 5, figsize=(19, 11), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fmin = min(float(s.freq.min()) for s in series)
    fmax = max(float(s.freq.max()) for s in series)
    for idx, test in enumerate(TESTS):
        row, col = 2 * (idx // 5), idx % 5
        ax_g, ax_p = axes[row, col], axes[row + 1, col]
        b = boundaries.tests.get(test.number) if boundaries is not None else None
        if b is not None:
            if b.gain_min is not None or b.gain_max is not None:
                lo = (
                    b.gain_min
                    if b.gain_min is not None
                    else np.full_like(b.frequencies_rad_s, 1e-3)
                )
                hi = (
                    b.gain_max if b.gain_max is not None else np.full_like(b.frequencies_rad_s, 1e3)
                )
                ax_g.fill_between(b.frequencies_rad_s, lo, hi, color="0.85", label="boundary")
            if b.phase_min_deg is not None or b.phase_max_deg is not None:
                f = b.frequencies_rad_s
                lo = b.phase_min_deg if b.phase_min_deg is not None else np.full_like(f, -360.0)
                hi = b.phase_max_deg if b.phase_max_deg is not None else np.full_like(f, 360.0)
                ax_p.fill_between(f, lo, hi, color="0.85")
        for k, s in enumerate(series):
            if test.number not in s.gain:
                continue
            c = colors[k % len(colors)]
            g = np.maximum(s.gain[test.number], 1e-6)
            ax_g.plot(s.freq, g, "o-", color=c, ms=3.5, lw=1.2, label=s.label)
            ax_p.plot(s.freq, s.phase[test.number], "o-", color=c, ms=3.5, lw=1.2)
        ax_g.set_xscale("log")
        ax_g.set_yscale("log")
        ax_g.set_title(f"{test.number}: {test.label}", fontsize=10)
        ax_g.set_ylabel(f"gain [{test.gain_unit}]", fontsize=9)
        ax_p.set_ylabel("phase [deg]", fontsize=9)
        if test.gain_unit == "-":
            ax_g.axhline(1.0, color="0.5", lw=0.6, ls=":")
        ax_p.axhline(0.0, color="0.5", lw=0.6, ls=":")
        ax_p.yaxis.set_major_locator(
            matplotlib.ticker.MaxNLocator(nbins=5, steps=[1, 1.5, 3, 4.5, 6, 9, 10])
        )
        lo_g, hi_g = ax_g.get_ylim()
        if hi_g / lo_g < 30.0:  # less than ~1.5 decades: plain numbers on the log axis
            fmt = matplotlib.ticker.FormatStrFormatter("%.3g")
            ax_g.yaxis.set_major_formatter(fmt)
            ax_g.yaxis.set_minor_formatter(fmt)
        else:
            ax_g.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        for ax in (ax_g, ax_p):
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
            ax.set_xlim(fmin / 1.2, fmax * 1.2)
            ax.tick_params(labelsize=8)
        if row + 1 == 3:
            ax_p.set_xlabel("frequency [rad/s]", fontsize=9)
    axes[0, 0].legend(fontsize=8, loc="best")
    src = f"boundaries: {boundaries.source}" if boundaries is not None else "no fidelity boundaries"
    names = ", ".join(s.label for s in series)
    fig.suptitle(title or f"Objective Motion Cueing Test - {names} ({src})", fontsize=12)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=110)
    finally:
        plt.close(fig)
    return write_atomic(path, buf.getvalue())
