"""``stewart-twin compare [SCENARIO ...] --out DIR``: every scenario with every washout.

Default scenarios: the four FAA upsets; default washouts: :data:`stewart_twin.registry.
COMPARE_WASHOUTS` (extend with ``--washouts`` or :func:`stewart_twin.registry.register_washout`).
The runs go through the batch engine (:mod:`stewart_twin.batch.engine`; ``--workers``,
``--address`` as for ``sweep``): each scenario's cues are loaded here once (a bad file fails
before anything runs) and shared with its runs, and a run's folder is made on the worker and
shipped back, so the workers need no file system shared with this process. Each run is written
to ``DIR/<scenario>/<washout>/`` as soon as it finishes (atomically, see
:mod:`stewart_twin.viz.outputs`); at the end ``DIR/report.md``, ``DIR/summary.json`` and
``DIR/comparison.png`` (:mod:`stewart_twin.viz.report`), runs in scenario-then-washout order
whatever order they finished in. Progress goes to stderr. Washouts registered at run time
(:func:`stewart_twin.registry.register_washout`) exist only in this process: use
``--workers 0`` for them.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stewart_twin import registry
from stewart_twin.cli.dispatch import add_engine_arguments, make_engine
from stewart_twin.cli.run import PHYSICS_ERRORS, add_common, check_out_dir, check_washout, load_cues
from stewart_twin.core.errors import UserError

if TYPE_CHECKING:
    from stewart_twin.cues import AircraftCues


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
    add_engine_arguments(parser)
    add_common(parser)


def run_task(cues: AircraftCues, washout: str, rrd: bool, png: bool) -> dict[str, Any]:
    """One compare run (on a worker): the closed loop and its run folder's files.

    Returns ``{"metrics": mapping, "files": {name: bytes}}``, or ``{"unavailable": message}``
    (the washout needs a file that is missing, e.g. classical-tuned before ``stewart-twin
    tune``) or ``{"failed": message}`` (the simulation failed): known failures are values, so
    the engine re-runs a task only when its worker dies.
    """
    from stewart_twin import loop as pipeline
    from stewart_twin.viz.outputs import write_run_outputs

    try:
        result = pipeline.run_closed_loop(cues, washout)
    except FileNotFoundError as exc:
        return {"unavailable": str(exc)}
    except PHYSICS_ERRORS as exc:
        return {"failed": str(exc)}
    with tempfile.TemporaryDirectory(prefix="stewart-compare-") as tmp:
        paths = write_run_outputs(result, tmp, rrd=rrd, png=png)
        files = {p.name: p.read_bytes() for p in paths}
    return {"metrics": result.metrics, "files": files}


def main(args: argparse.Namespace) -> int:
    """Entry point of ``stewart-twin compare``."""
    from stewart_twin.core.atomic import write_atomic_set

    explicit = args.washouts is not None
    if explicit:
        washouts = [w.strip() for w in args.washouts.split(",") if w.strip()]
        if not washouts:
            raise UserError("--washouts is empty")
    else:
        washouts = registry.compare_washouts()
    for w in washouts:
        check_washout(w)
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
    done: dict[int, dict[str, Any]] = {}
    skipped: set[str] = set()
    rrd, png = not args.no_rrd, not args.no_png
    with make_engine(args) as engine:
        engine.check_workers()
        say(f"compare: engine {engine.describe()}")
        shared = [engine.scatter(c) for c in cues_list]
        futures = {
            engine.submit(run_task, shared[i], w, rrd, png): k for k, (i, w) in enumerate(jobs)
        }
        for fut, res, err in engine.as_completed(list(futures)):
            k = futures.pop(fut)
            fut.release()
            i, w = jobs[k]
            label = f"[{len(done) + 1}/{total}] {cues_list[i].name} / {w}"
            if err is not None:  # not a known failure: a bug, or a worker that died every retry
                raise err
            done[k] = res
            if "unavailable" in res:
                if explicit:
                    raise UserError(f"washout {w!r} is not available: {res['unavailable']}")
                if w not in skipped:
                    say(f"compare: skipping {w} (not available: {res['unavailable']})")
                skipped.add(w)
            elif "failed" in res:  # keep going: the other runs are still worth having
                say(f"{label}: FAILED: {res['failed']}")
            else:
                write_atomic_set(args.out / names[i] / w, res.pop("files"))
                m = res["metrics"]
                say(f"{label}: score {m['score']:.3f} ({m['wall_s']:.1f} s)")
    wall = time.perf_counter() - t0
    runs: list[tuple[dict[str, Any], Path]] = []
    failed: list[dict[str, str]] = []
    for k, (i, w) in enumerate(jobs):  # the report's order does not depend on the workers
        res = done[k]
        if "metrics" in res:
            runs.append((res["metrics"], args.out / names[i] / w))
        elif "failed" in res:
            failed.append({"scenario": cues_list[i].name, "washout": w, "error": res["failed"]})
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
