"""``stewart-twin omct``: the ICAO objective motion cueing test of one washout, whole chain."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from stewart_twin.cli.dispatch import add_engine_arguments, make_engine
from stewart_twin.core.errors import UserError

# --- CLI -----------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin omct``."""
    from stewart_twin.analysis.omct import EXCITATIONS, WASHOUT_CHOICES

    parser.add_argument("--washout", required=True, choices=WASHOUT_CHOICES)
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    add_engine_arguments(parser)
    parser.add_argument(
        "--frequencies",
        type=str,
        default=None,
        help="comma-separated subset of the test frequencies in rad/s (default: all 12)",
    )
    parser.add_argument(
        "--runs",
        type=str,
        default=None,
        help=f"comma-separated subset of the runs {','.join(EXCITATIONS)} (default: all)",
    )
    parser.add_argument(
        "--measure-periods", type=int, default=2, help="least whole periods fitted (default 2)"
    )
    parser.add_argument(
        "--boundaries",
        type=Path,
        default=None,
        help="JSON file of fidelity boundaries to draw (see stewart_twin.analysis.omct_io)",
    )
    parser.add_argument("--no-plot", action="store_true", help="write omct.json only")
    parser.add_argument(
        "--no-safety",
        action="store_true",
        help="bypass the safety layer (diagnosis only; the OMCT proper includes it)",
    )


def _parse_frequencies(text: str | None) -> tuple[float, ...]:
    from stewart_twin.analysis.omct import OMCT_FREQUENCIES_RAD_S

    if text is None:
        return OMCT_FREQUENCIES_RAD_S
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError as exc:
        raise UserError(f"--frequencies: not a comma-separated list of numbers: {text!r}") from exc
    if not vals or any(not (math.isfinite(v) and v > 0.0) for v in vals):
        raise UserError(f"--frequencies: need numbers > 0 rad/s, got {text!r}")
    return vals


def _parse_runs(text: str | None) -> tuple[str, ...]:
    from stewart_twin.analysis.omct import EXCITATIONS

    if text is None:
        return EXCITATIONS
    vals = tuple(x.strip() for x in text.split(",") if x.strip())
    bad = [v for v in vals if v not in EXCITATIONS]
    if bad or not vals:
        raise UserError(f"--runs: unknown run(s) {bad}; allowed: {','.join(EXCITATIONS)}")
    return vals


def main(args: argparse.Namespace) -> int:
    """Run the OMCT of one washout and write ``omct.json`` (and ``omct.png``) to ``--out``."""
    import numpy as np

    from stewart_twin.analysis.omct import OmctConfig, PipelineChain, run_omct
    from stewart_twin.analysis.omct_io import load_boundaries, write_omct_json

    if args.measure_periods < 1:
        raise UserError(f"--measure-periods must be >= 1, got {args.measure_periods}")
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    boundaries = None
    if args.boundaries is not None and not args.no_plot:
        boundaries = load_boundaries(args.boundaries)
    cfg = OmctConfig(
        frequencies_rad_s=_parse_frequencies(args.frequencies),
        excitations=_parse_runs(args.runs),
        measure_periods=args.measure_periods,
    )
    out.mkdir(parents=True, exist_ok=True)
    with make_engine(args) as engine:
        engine.check_workers()
        cfg = dataclasses.replace(cfg, workers=engine.n_workers)  # recorded in omct.json
        n_runs = len(cfg.excitations) * len(cfg.frequencies_rad_s)
        sim_s = len(cfg.excitations) * sum(cfg.timing(w)[2] for w in cfg.frequencies_rad_s)
        print(
            f"omct: washout {args.washout}, {n_runs} runs, {sim_s:.0f} s simulated, "
            f"engine {engine.describe()}",
            flush=True,
        )
        result = run_omct(
            PipelineChain(args.washout, use_safety=not args.no_safety),
            args.washout + (" (no safety layer)" if args.no_safety else ""),
            cfg,
            progress=lambda line: print(line, flush=True),
            engine=engine,
        )
    path = write_omct_json(result, out / "omct.json")
    print(f"omct: wrote {path} ({result.wall_time_s:.1f} s wall)")
    if not args.no_plot:
        from stewart_twin.viz.omct_plot import plot_omct

        png = plot_omct(result, out / "omct.png", boundaries=boundaries)
        print(f"omct: wrote {png}")
    for r in result.tests:
        i = int(np.argmin(np.abs(r.frequencies_rad_s - 1.0)))
        print(
            f"  test {r.test.number:2d} {r.test.label:26s} at {r.frequencies_rad_s[i]:.3g} rad/s: "
            f"gain {r.gain[i]:.3g} {r.test.gain_unit}, phase {r.phase_deg[i]:+.1f} deg",
        )
    sys.stdout.flush()
    return 0
