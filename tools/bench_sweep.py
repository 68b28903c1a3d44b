"""Benchmark of the sweep engine: 1 vs N workers, engine overhead, driver capacity.

    python tools/bench_sweep.py [--runs 40] [--workers 2] [--trivial 2000]

1. Throughput: the same sweep (short direct-entry nose-low flights, 10 s, at sampled altitudes
   and turbulence seeds, through the classical and the tuned classical washout) on a fresh
   embedded cluster of 1 and of N workers; runs per second of the sweep itself (cluster start
   excluded, flights included) and their ratio. ``--pairs K`` alternates the 1- and N-worker
   sweeps K times and reports each pair's ratio and their median: the host's speed drifts
   between minutes, and a pair measured back to back sees the same host.
2. Engine overhead ``1 - busy worker time / (workers x wall)``: busy time is the sum of the
   tasks' compute intervals in Dask's task stream (flights and runs); wall is the sweep's.
3. Driver capacity: completions per second of a trivial task through one driver.
4. Task-time percentiles and result sizes (for a scaling estimate on paper).
5. The machine's own ceiling for this work, without the engine: one process flying the sweep's
   first flight and running it through both washouts ``--copies`` times alone, then ``N`` such
   processes at once; ``N t_alone / t_together`` is the most any scheduler could get from N
   workers here (shared caches, memory bandwidth and a virtual machine's CPU time set it).
"""

from __future__ import annotations

import argparse
import operator
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from stewart_twin.batch.engine import Engine
from stewart_twin.batch.spec import load_spec
from stewart_twin.batch.sweep import run_sweep

SCENARIO = """\
name = "bench_nose_low"
upset = "nose_low"
duration_s = 10.0
[entry]
mode = "direct"
[recovery]
recognition_delay_s = 1.0
"""


def _spec(folder: Path, runs: int) -> Path:
    (folder / "bench.toml").write_text(SCENARIO)
    spec = folder / "sweep.toml"
    spec.write_text(
        f'name = "bench"\nseed = 1\nsamples = {max(1, runs // 2)}\n'
        'scenarios = ["bench.toml"]\nwashouts = ["classical", "classical-tuned"]\n'
        '[vary]\n"aircraft.altitude_ft" = { uniform = [8000, 20000] }\n'
        '"turbulence.seed" = { integers = [1, 100000] }\n'
    )
    return spec


def _pct(x: list[float]) -> str:
    if not x:
        return "-"
    p = np.percentile(np.asarray(x), [50, 90, 99])
    return f"p50 {p[0]:.3f}  p90 {p[1]:.3f}  p99 {p[2]:.3f}  max {max(x):.3f}"


def bench_sweep(spec: Path, workers: int, tmp: Path) -> dict[str, float | list[float]]:
    """One sweep on a fresh cluster; throughput and engine overhead."""
    from distributed import get_task_stream

    plan = load_spec(spec)
    t0 = time.perf_counter()
    with Engine(workers=workers) as engine:
        start_s = time.perf_counter() - t0
        with get_task_stream(engine.client) as ts:
            t1 = time.perf_counter()
            res = run_sweep(plan, tmp / f"out{workers}", engine, progress=False)
            wall = time.perf_counter() - t1
        records = ts.data
    busy = 0.0
    run_times: list[float] = []
    fly_times: list[float] = []
    for rec in records:
        dt = sum(s["stop"] - s["start"] for s in rec["startstops"] if s["action"] == "compute")
        busy += dt
        (fly_times if "flight" in str(rec["key"]) else run_times).append(dt)
    failed = sum(r["status"] != "ok" for r in res.rows)
    from stewart_twin.batch.sweep import fly_task, run_task

    cues = fly_task(plan.flights[0].scenario)
    outcome = run_task(cues, plan.variants[0])
    return {
        "workers": workers,
        "runs": len(res.rows),
        "failed": failed,
        "start_s": start_s,
        "wall_s": wall,
        "runs_per_s": len(res.rows) / wall,
        "busy_s": busy,
        "overhead": 1.0 - busy / (workers * wall),
        "run_task_s": run_times,
        "flight_task_s": fly_times,
        "result_bytes": len(pickle.dumps(outcome)),
        "cues_bytes": len(pickle.dumps(cues)),
    }


_COPY = """\
import sys, time
from stewart_twin.batch.spec import load_spec
from stewart_twin.batch.sweep import fly_task, run_task
plan = load_spec(sys.argv[1])
t0 = time.perf_counter()
for _ in range(int(sys.argv[2])):
    cues = fly_task(plan.flights[0].scenario)
    for v in plan.variants:
        run_task(cues, v)
print(time.perf_counter() - t0)
"""


def bench_ceiling(spec: Path, workers: int, copies: int) -> dict[str, float]:
    """Wall time of the same serial job alone and as ``workers`` simultaneous processes."""

    def together(n: int) -> list[float]:
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _COPY, str(spec), str(copies)],
                stdout=subprocess.PIPE,
                text=True,
            )
            for _ in range(n)
        ]
        return [float(p.communicate()[0].strip().splitlines()[-1]) for p in procs]

    alone = together(1)[0]
    many = together(workers)
    mean = float(np.mean(many))
    return {"alone_s": alone, "together_s": mean, "ceiling": workers * alone / mean}


def _clear(folder: Path) -> None:
    """Remove a sweep's output folder so the next sweep starts fresh (not a resume)."""
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


def bench_trivial(workers: int, n: int) -> float:
    """Completions per second of a trivial task through one driver."""
    with Engine(workers=workers) as engine:
        list(engine.map_unordered(operator.neg, range(50)))  # warm up
        t0 = time.perf_counter()
        k = sum(1 for d in engine.map_unordered(operator.neg, range(n)) if d.ok)
        return k / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40, help="runs of the sweep (default 40)")
    ap.add_argument("--workers", type=int, default=2, help="workers to compare with 1")
    ap.add_argument("--trivial", type=int, default=2000, help="trivial tasks (default 2000)")
    ap.add_argument("--copies", type=int, default=4, help="jobs per process of the ceiling (4)")
    ap.add_argument("--pairs", type=int, default=1, help="alternated 1 / N sweeps (default 1)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as d:
        tmp = Path(d)
        spec = _spec(tmp, args.runs)
        ratios = []
        for _ in range(args.pairs):
            one = bench_sweep(spec, 1, tmp)
            many = bench_sweep(spec, args.workers, tmp)
            ratios.append(many["runs_per_s"] / one["runs_per_s"])
            for r in (one, many):
                _clear(tmp / f"out{r['workers']}")
        ceil = bench_ceiling(spec, args.workers, args.copies)
    print(f"sweep of {one['runs']} runs ({one['failed']} failed), short flights (10 s)")
    print("workers | cluster start s | sweep wall s | runs/s | busy s | engine overhead")
    for r in (one, many):
        print(
            f"{r['workers']:7d} | {r['start_s']:15.2f} | {r['wall_s']:12.2f} | "
            f"{r['runs_per_s']:6.3f} | {r['busy_s']:6.1f} | {100 * r['overhead']:6.1f} %"
        )
    print(
        f"throughput ratio {args.workers} / 1 workers: {many['runs_per_s'] / one['runs_per_s']:.2f}"
    )
    if len(ratios) > 1:
        each = " ".join(f"{r:.2f}" for r in ratios)
        print(f"alternated pairs: {each}; median {float(np.median(ratios)):.2f}")
    print(
        f"machine ceiling without the engine: one job alone {ceil['alone_s']:.2f} s, "
        f"{args.workers} at once {ceil['together_s']:.2f} s each -> {ceil['ceiling']:.2f} x; "
        f"engine ratio / ceiling {many['runs_per_s'] / one['runs_per_s'] / ceil['ceiling']:.3f}"
    )
    one_runs = np.mean(one["run_task_s"]) if one["run_task_s"] else float("nan")
    many_runs = np.mean(many["run_task_s"]) if many["run_task_s"] else float("nan")
    print(f"mean run task s: 1 worker {one_runs:.3f}, {args.workers} workers {many_runs:.3f}")
    print(f"run task s    ({args.workers} workers): {_pct(many['run_task_s'])}")
    print(f"flight task s ({args.workers} workers): {_pct(many['flight_task_s'])}")
    kb = many["cues_bytes"] / 1e3
    print(f"run result (pickled) {many['result_bytes']} B; flight cues (pickled) {kb:.0f} kB")
    for w in (1, args.workers):
        print(f"trivial completions/s through one driver, {w} worker(s): "
              f"{bench_trivial(w, args.trivial):.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
