"""The output contract of a run, written atomically.

Files of a run folder ``DIR`` (all read from a :class:`~stewart_twin.loop.RunResult`):

* ``timeseries.csv``: columns :data:`TIMESERIES_COLUMNS` (SI units, aircraft body axes, angles in
  rad), one row per washout sample.
* ``metrics.json``: :func:`metrics_json`, the keys of :data:`METRICS_KEYS` (plus extras).
* ``run.rrd``: rerun recording (:mod:`stewart_twin.viz.rrd`).
* ``cues.png``: Figure 6 layout (:mod:`stewart_twin.viz.plotting`).

Atomicity (:func:`stewart_twin.core.atomic.write_atomic_set`): the files are staged next to their
destination and moved into place only when *all* of them are complete, so an exception or a
KeyboardInterrupt leaves the previous complete outputs (or none).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from stewart_twin.core.atomic import Writer, write_atomic_set
from stewart_twin.loop import RunResult

_F = ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s")
_POSE = ("x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")

TIMESERIES_COLUMNS: tuple[str, ...] = (
    ("t_s",)
    + tuple(f"ac_{c}" for c in _F)
    + tuple(f"ref_{c}" for c in _F)
    + tuple(f"cmd_{c}" for c in _POSE)
    + tuple(f"leg{i}_cmd_m" for i in range(1, 7))
    + tuple(f"leg{i}_m" for i in range(1, 7))
    + tuple(f"sim_{c}" for c in _F)
    + tuple(f"per_{c}" for c in _F)
)
"""The documented ``timeseries.csv`` columns, in file order."""

METRICS_KEYS: tuple[str, ...] = (
    "scenario",
    "washout",
    "channels",
    "score",
    "legs",
    "workspace",
    "actuator_force_max_n",
    "solver",
    "safety",
    "wall_s",
    "realtime_factor",
)
"""Top-level keys that ``metrics.json`` always has."""

CHANNEL_KEYS: tuple[str, ...] = (
    "rms_error",
    "nrmse",
    "corr",
    "lag_ms",
    "false_cue_s",
    "peak_error",
    "false_cue_peak",
)
LEGS_KEYS: tuple[str, ...] = ("min_m", "max_m", "violations_cmd", "violations_measured")
SOLVER_KEYS: tuple[str, ...] = ("median_ms", "p99_ms", "max_ms", "fallbacks")

RUN_FILES: tuple[str, ...] = ("timeseries.csv", "metrics.json", "run.rrd", "cues.png")


def timeseries_array(result: RunResult) -> np.ndarray:
    """The ``timeseries.csv`` table as an (N, 49) array in :data:`TIMESERIES_COLUMNS` order."""
    return np.column_stack(
        [
            result.t_s,
            result.aircraft,
            result.reference,
            result.command,
            result.leg_cmd_m,
            result.leg_m,
            result.sim,
            result.perceived,
        ]
    )


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.integer | np.bool_):
        return x.item()
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def dumps_json(obj: Any) -> str:
    """Strict JSON (NaN/inf become null), 2-space indent, trailing newline."""
    return json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"


def timeseries_csv(result: RunResult) -> str:
    """The ``timeseries.csv`` text (``repr`` round-trip precision, so it is bit-exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(TIMESERIES_COLUMNS)
    # Python floats' repr (tolist converts), which csv never needs to quote
    rows = timeseries_array(result).tolist()
    buf.write("".join(",".join(map(repr, row)) + "\n" for row in rows))
    return buf.getvalue()


def metrics_json(result: RunResult) -> str:
    """The ``metrics.json`` text."""
    return dumps_json(result.metrics)


def write_run_outputs(
    result: RunResult, out_dir: Path | str, rrd: bool = True, png: bool = True
) -> list[Path]:
    """Write ``timeseries.csv``, ``metrics.json`` and (optionally) ``run.rrd`` and ``cues.png``.

    Everything is staged first and moved into ``out_dir`` only when complete (see module
    docstring). Returns the written paths.
    """
    writers: dict[str, Writer | str] = {
        "timeseries.csv": timeseries_csv(result),
        "metrics.json": metrics_json(result),
    }
    if rrd:
        from stewart_twin.viz.rrd import write_rrd

        writers["run.rrd"] = lambda p: write_rrd(result, p)
    if png:
        from stewart_twin.viz.plotting import plot_cues

        writers["cues.png"] = lambda p: plot_cues(result, p)
    return write_atomic_set(out_dir, writers)


def read_timeseries(path: Path | str) -> tuple[list[str], np.ndarray]:
    """Read a ``timeseries.csv`` back: (header, (N, n_columns) array)."""
    with open(path, encoding="utf-8", newline="") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return header, data
