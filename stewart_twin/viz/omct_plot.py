"""Bode figures of OMCT results (reads :class:`stewart_twin.analysis.omct.OmctResult` or
``omct.json``).

Layout: the usual OMCT sheet of ten small Bode plots, tests 1-5 in the upper half and 6-10 in
the lower half, gain (log) above phase (deg) for each test, log frequency axis (rad/s).
Several results (e.g. classical and MPC) can be overlaid.

Fidelity boundaries
-------------------
The published OMCT fidelity boundaries (Hosman & Advani 2016, ICAO Doc 9625 Ed. 4) could not be
retrieved from the stored sources (see :mod:`stewart_twin.analysis.omct`), so none are built in. A
boundary file can be supplied; it is drawn as a shaded band with its source in the title::

    {"source": "where the numbers come from",
     "tests": {"1": {"frequencies_rad_s": [...], "gain_min": [...], "gain_max": [...],
                     "phase_min_deg": [...], "phase_max_deg": [...]}}}

Any of the four bound lists may be omitted for a test. Plotting only: the core never imports
this module.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.analysis.omct import TESTS, OmctResult
from stewart_twin.core.errors import UserError

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class FidelityBoundary:
    """Gain and phase band of one test (each bound optional, same length as the frequencies)."""

    frequencies_rad_s: F64
    gain_min: F64 | None
    gain_max: F64 | None
    phase_min_deg: F64 | None
    phase_max_deg: F64 | None


@dataclass(frozen=True)
class Boundaries:
    """Fidelity boundaries per test number, with their documented source."""

    source: str
    tests: dict[int, FidelityBoundary]


def load_boundaries(path: str | os.PathLike[str]) -> Boundaries:
    """Read a boundary file (format in the module docstring).

    Raises
    ------
    UserError
        Missing file, bad JSON, or a malformed entry (message names the test and field).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{p}: no such boundary file") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{p}: not a readable JSON file ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("tests"), dict):
        raise UserError(f"{p}: needs an object with 'source' and 'tests'")
    source = str(data.get("source", "unspecified"))
    tests: dict[int, FidelityBoundary] = {}
    for key, entry in data["tests"].items():
        try:
            number = int(key)
        except ValueError:
            raise UserError(f"{p}: test key {key!r} is not a test number 1-10") from None
        if not 1 <= number <= 10 or not isinstance(entry, dict):
            raise UserError(f"{p}: test {key!r}: need a number 1-10 mapping to an object")
        try:
            freq = np.asarray(entry["frequencies_rad_s"], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise UserError(
                f"{p}: test {number}: 'frequencies_rad_s' missing or not numbers"
            ) from None
        if freq.ndim != 1 or freq.size < 2 or np.any(freq <= 0.0):
            raise UserError(f"{p}: test {number}: 'frequencies_rad_s' needs >= 2 values > 0")
        bounds: dict[str, F64 | None] = {}
        for name in ("gain_min", "gain_max", "phase_min_deg", "phase_max_deg"):
            if name not in entry:
                bounds[name] = None
                continue
            try:
                arr = np.asarray(entry[name], dtype=float)
            except (TypeError, ValueError):
                raise UserError(f"{p}: test {number}: {name!r} is not a list of numbers") from None
            if arr.shape != freq.shape:
                raise UserError(
                    f"{p}: test {number}: {name!r} has {arr.size} values, "
                    f"'frequencies_rad_s' has {freq.size}"
                )
            bounds[name] = arr
        tests[number] = FidelityBoundary(freq, **bounds)
    return Boundaries(source, tests)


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
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=out.name + ".", suffix=out.suffix or ".png", dir=out.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return out


def load_omct_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read an ``omct.json`` for plotting (UserError when unreadable)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{p}: not a readable omct.json ({exc})") from None
    if not isinstance(data, dict) or "tests" not in data or "frequencies_rad_s" not in data:
        raise UserError(f"{p}: not an omct.json (missing 'tests' or 'frequencies_rad_s')")
    return data
