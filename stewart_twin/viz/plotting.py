"""Matplotlib figures of runs; only reads results (never imported by the core).

Uses :class:`matplotlib.figure.Figure` directly (no pyplot, no GUI backend, thread-safe).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.loop import RunResult

PANEL_TITLES = (
    "(a) Surge acceleration",
    "(b) Sway acceleration",
    "(c) Heave acceleration",
    "(d) Roll angular velocity",
    "(e) Pitch angular velocity",
    "(f) Yaw angular velocity",
)
UNITS = ("m/s$^2$",) * 3 + ("deg/s",) * 3


def plot_cues(result: RunResult, path: Path | str, dpi: int = 110) -> None:
    """The paper's Figure 6 layout: six panels (surge, sway, heave; roll, pitch, yaw rate).

    Each panel shows the aircraft cue, the perceived aircraft motion and the perceived simulator
    motion. Specific forces are shown as deviations from 1 g rest (heave: ``f_z + g`` for the
    aircraft, the perceived rest value removed for the perceived curves) so all three share an
    axis; rates in deg/s.
    """
    from stewart_twin.core.frames import GRAVITY_MPS2
    from stewart_twin.perception.scoring import perceived_rest

    rest_in = np.array([0.0, 0.0, -GRAVITY_MPS2, 0.0, 0.0, 0.0])
    rest_per = perceived_rest()
    scale = np.array([1.0, 1.0, 1.0] + [180.0 / np.pi] * 3)
    fig = Figure(figsize=(13, 7.5), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True)
    t = result.t_s
    for c, ax in enumerate(axes.flat):
        ax.plot(
            t,
            (result.aircraft[:, c] - rest_in[c]) * scale[c],
            color="0.55",
            lw=1.0,
            label="aircraft",
        )
        ax.plot(
            t,
            (result.reference[:, c] - rest_per[c]) * scale[c],
            color="C0",
            lw=1.4,
            label="perceived aircraft",
        )
        ax.plot(
            t,
            (result.perceived[:, c] - rest_per[c]) * scale[c],
            color="C3",
            lw=1.2,
            ls="--",
            label="perceived simulator",
        )
        ax.set_title(PANEL_TITLES[c], fontsize=10)
        ax.set_ylabel(UNITS[c])
        ax.grid(True, alpha=0.3)
        if c >= 3:
            ax.set_xlabel("time (s)")
    axes.flat[0].legend(fontsize=8, loc="best")
    m = result.metrics
    fig.suptitle(
        f"{result.scenario} - {result.washout} washout (MuJoCo twin)  score {m['score']:.3f}",
        fontsize=12,
    )
    fig.savefig(str(path), dpi=dpi, format="png")


def plot_comparison(
    rows: Sequence[Mapping[str, Any]], washouts: Sequence[str], path: Path | str, dpi: int = 110
) -> None:
    """Comparison figure for ``compare``: score per scenario and washout, and per-channel nrmse.

    Parameters
    ----------
    rows : sequence of mappings
        One per run with ``scenario``, ``washout``, ``score`` and ``channels`` (metrics.json).
    washouts : sequence of str
        Washout order (bar order).
    path : path
        PNG destination.
    """
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    by = {(r["scenario"], r["washout"]): r for r in rows}
    fig = Figure(figsize=(13, 4 + 2.2 * len(scenarios)), layout="constrained")
    gs = fig.add_gridspec(1 + len(scenarios), 1)
    ax = fig.add_subplot(gs[0])
    width = 0.8 / max(1, len(washouts))
    x = np.arange(len(scenarios))
    for j, w in enumerate(washouts):
        vals = [by[(s, w)]["score"] if (s, w) in by else np.nan for s in scenarios]
        ax.bar(x + (j - (len(washouts) - 1) / 2) * width, vals, width, label=w, color=f"C{j}")
    ax.set_xticks(x, scenarios)
    ax.set_ylabel("score (lower is better)")
    ax.set_title("Overall perceived mismatch, MuJoCo closed loop")
    ax.legend()
    ax.grid(True, axis="y", alpha=0.3)
    xc = np.arange(len(DOF_NAMES))
    for i, s in enumerate(scenarios):
        a = fig.add_subplot(gs[1 + i])
        for j, w in enumerate(washouts):
            r = by.get((s, w))
            vals = [
                np.nan
                if r is None or r["channels"][c]["nrmse"] is None
                else r["channels"][c]["nrmse"]
                for c in DOF_NAMES
            ]
            a.bar(xc + (j - (len(washouts) - 1) / 2) * width, vals, width, color=f"C{j}", label=w)
        a.set_xticks(xc, DOF_NAMES)
        a.set_ylabel("nrmse")
        a.set_title(f"{s}: per-channel nrmse", fontsize=10)
        a.grid(True, axis="y", alpha=0.3)
    fig.savefig(str(path), dpi=dpi, format="png")
