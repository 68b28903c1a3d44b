"""``stewart-twin sweep SPEC.toml --out DIR``: a population of flights through several washouts.

The spec (:mod:`stewart_twin.batch.spec`) is validated and expanded before anything starts or
is written. Runs go through the Dask engine (:mod:`stewart_twin.batch.engine`): an embedded local
cluster of ``--workers`` processes by default, or the scheduler at ``--address`` (or
``$STEWART_TWIN_SCHEDULER``). Writes ``DIR/results.csv`` (streamed), ``DIR/summary.json``,
``DIR/report.md`` and figures (columns: :mod:`stewart_twin.batch.sweep`). Bundled specs
(``train``, ``test``) can be given by name.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stewart_twin.cli.dispatch import add_engine_arguments, make_engine
from stewart_twin.core.errors import UserError


def resolve_spec(arg: str) -> Path:
    """A spec file path, or the bundled spec of that name (``sweeps/<name>.toml``)."""
    from stewart_twin.core.resources import SWEEPS_DIR

    p = Path(arg)
    bundled = SWEEPS_DIR / f"{arg}.toml"
    if not p.is_file() and bundled.is_file():
        return bundled
    return p


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin sweep``."""
    parser.add_argument(
        "spec", help="sweep spec TOML, or a bundled one by name (train, test, turbulence)"
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    add_engine_arguments(parser)
    parser.add_argument(
        "--resume", action="store_true", help="keep the finished rows in DIR, run the rest"
    )
    parser.add_argument(
        "--save-runs",
        choices=("none", "worst", "all"),
        default="none",
        help="write run folders (timeseries, metrics, rrd, png) for no, the worst, or all runs",
    )
    parser.add_argument(
        "--worst",
        type=int,
        default=5,
        metavar="N",
        help="runs per washout variant that count as worst",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary lines")


def main(args: argparse.Namespace) -> int:
    """Entry point of ``stewart-twin sweep``."""
    from stewart_twin.batch.spec import load_spec
    from stewart_twin.batch.sweep import RESULTS_CSV, run_sweep, summarise, write_summary

    if args.worst < 1:
        raise UserError(f"--worst must be >= 1, got {args.worst}")
    plan = load_spec(resolve_spec(args.spec))
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {str(out)!r} exists and is not a folder")
    if (out / RESULTS_CSV).exists() and not args.resume:
        raise UserError(
            f"{out / RESULTS_CSV} exists: pass --resume to continue it, or another --out"
        )
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    say(
        f"sweep {plan.name}: {len(plan.flights)} flight(s) x {len(plan.variants)} washout "
        f"variant(s) = {len(plan.runs)} run(s) -> {out}"
    )
    from stewart_twin.viz.sweep import run_files, write_report

    with make_engine(args) as engine:
        engine.check_workers()
        info = engine.describe()
        say(f"sweep: engine {info}")
        result = run_sweep(
            plan,
            out,
            engine,
            resume=args.resume,
            save_runs=args.save_runs,
            worst_n=args.worst,
            saver=run_files,
            progress=not args.quiet,
        )
    summary = summarise(plan, result, n_worst=args.worst, engine_info=info)
    write_summary(out, summary)
    write_report(out, plan, result, summary)
    say(
        f"sweep: {summary['ok']} ok, {summary['failed']} failed ({result.ran} run now, "
        f"{result.skipped} resumed) in {result.wall_s:.1f} s; report {out / 'report.md'}"
    )
    if not args.quiet:
        for lab, v in summary["variants"].items():
            s = v["score"]
            if s["n"]:
                print(
                    f"{lab:>20}: score median {s['median']:.3f}  p10 {s['p10']:.3f}  "
                    f"p90 {s['p90']:.3f}  (n {s['n']}, failed {v['failed']})"
                )
    return 1 if summary["failed"] else 0
