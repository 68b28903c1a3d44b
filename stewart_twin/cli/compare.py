"""``stewart-twin compare [SCENARIO ...] --out DIR``: every scenario with every washout.

Default scenarios: the four FAA upsets; default washouts: :data:`stewart_twin.registry.
COMPARE_WASHOUTS` (extend with ``--washouts`` or :func:`stewart_twin.registry.register_washout`).
Each run is written to ``DIR/<scenario>/<washout>/`` as soon as it finishes (atomically, see
:mod:`stewart_twin.viz.outputs`); at the end ``DIR/report.md``, ``DIR/summary.json`` and
``DIR/comparison.png`` (:mod:`stewart_twin.viz.report`). Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from stewart_twin import registry
from stewart_twin.cli.run import (
    PHYSICS_ERRORS,
    Progress,
    add_common,
    check_out_dir,
    check_washout,
    load_cues,
    run_one,
)
from stewart_twin.core.errors import UserError


def default_scenarios() -> list[str]:
    """The four FAA upset scenarios (bundled names, see :mod:`stewart_twin.cues.scenario`)."""
    from stewart_twin.cues.scenario import FAA_SCENARIOS

    return list(FAA_SCENARIOS)


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "scenario"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin compare``."""
    parser.add_argument(
        "scenarios",
        nargs="*",
        help="scenario TOMLs, cue CSVs or bundled names (default: the four FAA scenarios)",
    )
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument(
        "--washouts",
        default=None,
        metavar="A,B",
        help="comma-separated washouts (default: classical, mpc and any registered for "
        "compare, e.g. classical-tuned once tuned)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="run N scenario/washout pairs in parallel processes (default 1)",
    )
    add_common(parser)


def _job(
    spec: str, washout: str, out: str, duration_s: float | None, rrd: bool, png: bool
) -> dict[str, Any]:
    """One run in a worker process; returns its metrics."""
    cues = load_cues(spec, registry.DEFAULT_WASHOUT_DT_S, duration_s)
    return run_one(cues, washout, Path(out), rrd=rrd, png=png).metrics


def main(args: argparse.Namespace) -> int:
    """Entry point of ``stewart-twin compare``."""
    explicit = args.washouts is not None
    if explicit:
        washouts = [w.strip() for w in args.washouts.split(",") if w.strip()]
        if not washouts:
            raise UserError("--washouts is empty")
    else:
        washouts = registry.compare_washouts()
    for w in washouts:
        check_washout(w)
    if args.jobs < 1:
        raise UserError(f"--jobs must be >= 1, got {args.jobs}")
    check_out_dir(args.out)
    specs = list(args.scenarios) or default_scenarios()
    dt = registry.DEFAULT_WASHOUT_DT_S
    # Load every scenario first: a bad file fails before anything runs or is written.
    cues_list = [load_cues(s, dt, args.duration_s) for s in specs]
    names = [_slug(c.name) for c in cues_list]
    if len(set(names)) != len(names):
        raise UserError(f"scenario names must be distinct, got {names}")
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, file=sys.stderr))
    jobs = [(i, w) for i in range(len(specs)) for w in washouts]
    total = len(jobs)
    say(f"compare: {len(specs)} scenario(s) x {len(washouts)} washout(s) -> {args.out}")
    t0 = time.perf_counter()
    runs: list[tuple[dict[str, Any], Path]] = []
    skipped: set[str] = set()
    failed: list[dict[str, str]] = []
    rrd, png = not args.no_rrd, not args.no_png
    if args.jobs == 1:
        for n, (i, w) in enumerate(jobs, start=1):
            folder = args.out / names[i] / w
            label = f"[{n}/{total}] {cues_list[i].name} / {w}"
            if w in skipped:
                continue
            say(f"{label} ...")
            try:
                res = run_one(
                    cues_list[i],
                    w,
                    folder,
                    rrd=rrd,
                    png=png,
                    progress=Progress(label, enabled=not args.quiet),
                )
            except FileNotFoundError as exc:  # e.g. classical-tuned before `stewart-twin tune`
                if explicit:
                    raise UserError(f"washout {w!r} is not available: {exc}") from None
                say(f"compare: skipping {w} (not available: {exc})")
                skipped.add(w)
                continue
            except PHYSICS_ERRORS as exc:  # keep going: the other runs are still worth having
                say(f"{label}: FAILED: {exc}")
                failed.append({"scenario": cues_list[i].name, "washout": w, "error": str(exc)})
                continue
            m = res.metrics
            say(f"{label}: score {m['score']:.3f} ({m['wall_s']:.1f} s)")
            runs.append((m, folder))
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = []
            for i, w in jobs:
                folder = args.out / names[i] / w
                fut = pool.submit(_job, specs[i], w, str(folder), args.duration_s, rrd, png)
                futures.append((fut, folder, f"{cues_list[i].name} / {w}"))
            for n, (fut, folder, label) in enumerate(futures, start=1):
                w = label.rsplit(" / ", 1)[1]
                try:
                    m = fut.result()
                except FileNotFoundError as exc:
                    if explicit:
                        raise UserError(f"washout {w!r} is not available: {exc}") from None
                    if w not in skipped:
                        say(f"compare: skipping {w} (not available: {exc})")
                    skipped.add(w)
                    continue
                except PHYSICS_ERRORS as exc:
                    say(f"[{n}/{total}] {label}: FAILED: {exc}")
                    scen_name = label.rsplit(" / ", 1)[0]
                    failed.append({"scenario": scen_name, "washout": w, "error": str(exc)})
                    continue
                say(f"[{n}/{total}] {label}: score {m['score']:.3f} ({m['wall_s']:.1f} s)")
                runs.append((m, folder))
    wall = time.perf_counter() - t0
    washouts = [w for w in washouts if w not in skipped]
    if not runs and not failed:
        raise UserError("no washout could be run")
    from stewart_twin.viz.report import write_report

    write_report(args.out, runs, washouts, wall, failed=failed)
    say(f"compare: done in {wall:.1f} s; report {args.out / 'report.md'}")
    if not args.quiet and runs:
        print(_score_table(runs, washouts))
    if failed:
        say(f"compare: {len(failed)} run(s) failed (listed in the report)")
        return 1
    return 0


def _score_table(runs: list[tuple[dict[str, Any], Path]], washouts: list[str]) -> str:
    scen = list(dict.fromkeys(m["scenario"] for m, _ in runs))
    by = {(m["scenario"], m["washout"]): m for m, _ in runs}
    width = max(len(s) for s in scen) if scen else 8
    lines = ["score".ljust(width) + "".join(f" {w:>12}" for w in washouts)]
    for s in scen:
        cells = "".join(
            f" {by[(s, w)]['score']:12.3f}" if (s, w) in by else f" {'-':>12}" for w in washouts
        )
        lines.append(s.ljust(width) + cells)
    return "\n".join(lines)
