"""``stewart-twin run SCENARIO --washout NAME --out DIR``: one scenario, one washout, the twin.

SCENARIO is a scenario TOML, a bare cue CSV (the file-source schema of
:mod:`stewart_twin.cues.csv_source`) or the name of a bundled scenario. Writes
``timeseries.csv``, ``metrics.json``, ``run.rrd`` and ``cues.png`` into DIR atomically
(:mod:`stewart_twin.viz.outputs`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from stewart_twin import registry
from stewart_twin.core.errors import ConvergenceError, SimulationError, UserError

if TYPE_CHECKING:  # the loop and the cues are imported when a run starts
    from stewart_twin import loop as pipeline
    from stewart_twin.cues import AircraftCues

PHYSICS_ERRORS = (SimulationError, ConvergenceError)
"""Failures of the simulated run itself (not of the input): one line, exit code 1, no output."""


def load_cues(spec: str, dt_s: float, duration_s: float | None = None) -> AircraftCues:
    """Cues for a scenario argument, uniform at ``dt_s``.

    Parameters
    ----------
    spec : str
        Path to a scenario TOML or a cue CSV, or a bundled scenario name
        (:func:`stewart_twin.cues.scenario.resolve_scenario`).
    dt_s : float
        Washout period (s).
    duration_s : float, optional
        Keep only the first ``duration_s`` seconds.

    Raises
    ------
    UserError
        Missing file, unknown name, or a file that does not parse.
    """
    from stewart_twin.cues.resample import resample_cues
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues

    cues = scenario_cues(resolve_scenario(spec), dt_s=dt_s)
    if duration_s is not None and duration_s < cues.duration_s:
        cues = resample_cues(cues, dt_s, duration_s=duration_s)
    return cues


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def add_common(parser: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``compare``."""
    parser.add_argument(
        "--duration-s",
        type=_positive,
        default=None,
        metavar="S",
        help="only the first S seconds of each scenario (default: all)",
    )
    parser.add_argument("--no-rrd", action="store_true", help="do not write run.rrd")
    parser.add_argument("--no-png", action="store_true", help="do not write cues.png")
    parser.add_argument("--quiet", action="store_true", help="no progress output")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin run``."""
    parser.add_argument("scenario", help="scenario TOML, cue CSV, or bundled scenario name")
    parser.add_argument(
        "--washout",
        default="mpc",
        metavar="NAME",
        help="washout algorithm: classical, mpc, mpc-preview, or a registered one such as "
        "classical-tuned (default mpc)",
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    add_common(parser)


def check_washout(name: str) -> None:
    """Raise :class:`UserError` for an unknown washout name."""
    names = registry.washout_names()
    if name not in names:
        raise UserError(f"unknown washout {name!r}; choose one of {', '.join(names)}")


def check_out_dir(out: Path) -> None:
    """Raise :class:`UserError` if ``out`` exists and is not a folder."""
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {str(out)!r} exists and is not a folder")


class Progress:
    """Progress of one run on stderr (a carriage-return line on a terminal, else quiet)."""

    def __init__(self, label: str, enabled: bool = True) -> None:
        self.label = label
        self.tty = enabled and sys.stderr.isatty()

    def __call__(self, fraction: float) -> None:
        if self.tty:
            print(f"\r  {self.label}: {100.0 * fraction:5.1f} %", end="", file=sys.stderr)
            if fraction >= 1.0:
                print(file=sys.stderr)


def run_one(
    cues: AircraftCues,
    washout: str,
    out: Path,
    *,
    rrd: bool = True,
    png: bool = True,
    progress: pipeline.ProgressFn | None = None,
) -> pipeline.RunResult:
    """Run and write one result folder; returns the result."""
    from stewart_twin import loop as pipeline
    from stewart_twin.viz.outputs import write_run_outputs

    result = pipeline.run_closed_loop(cues, washout, progress=progress)
    write_run_outputs(result, out, rrd=rrd, png=png)
    return result


def main(args: argparse.Namespace) -> int:
    """Entry point of ``stewart-twin run``."""
    check_washout(args.washout)
    check_out_dir(args.out)
    cues = load_cues(args.scenario, registry.DEFAULT_WASHOUT_DT_S, args.duration_s)
    label = f"{cues.name} / {args.washout}"
    try:
        result = run_one(
            cues,
            args.washout,
            args.out,
            rrd=not args.no_rrd,
            png=not args.no_png,
            progress=Progress(label, enabled=not args.quiet),
        )
    except PHYSICS_ERRORS as exc:
        print(f"stewart-twin run: {label}: simulation failed: {exc}", file=sys.stderr)
        return 1
    m = result.metrics
    legs = m["legs"]
    if not args.quiet:
        print(
            f"{label}: score {m['score']:.3f}, legs {legs['min_m']:.3f}..{legs['max_m']:.3f} m "
            f"(violations cmd {legs['violations_cmd']}, measured {legs['violations_measured']}), "
            f"{m['wall_s']:.1f} s wall ({m['realtime_factor']:.1f}x real time) -> {args.out}"
        )
    return 0
