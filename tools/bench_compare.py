"""Benchmark of the whole ``compare`` (4 FAA scenarios x 2 washouts) against its 5 min target.

Usage::

    .venv/bin/python tools/bench_compare.py [--out DIR] [--workers N] [--washouts classical,mpc]
                                            [--no-rrd] [--scenarios a b ...]

Runs ``stewart-twin compare`` in-process (the JSBSim flights are part of the timed work, as they
are for a user), then prints the total wall time against the 300 s target, each run's wall time
and real-time factor, the MPC solver percentiles, and the score table.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 300.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    ap.add_argument("--workers", default=None, help="compare --workers (default: cores)")
    ap.add_argument("--washouts", default=None)
    ap.add_argument("--no-rrd", action="store_true")
    ap.add_argument("--scenarios", nargs="*", default=[])
    a = ap.parse_args()

    from stewart_twin.cli import main as cli_main

    out = a.out or Path(tempfile.mkdtemp(prefix="bench_compare_"))
    argv = ["compare", *a.scenarios, "--out", str(out)]
    if a.workers is not None:
        argv += ["--workers", a.workers]
    if a.washouts:
        argv += ["--washouts", a.washouts]
    if a.no_rrd:
        argv.append("--no-rrd")
    t0 = time.perf_counter()
    rc = cli_main(argv)
    wall = time.perf_counter() - t0
    if rc != 0:
        print(f"compare failed with exit code {rc}", file=sys.stderr)
        return rc
    summary = json.loads((out / "summary.json").read_text())
    print()
    print(f"compare wall time: {wall:.1f} s (target {TARGET_S:.0f} s, ratio {wall / TARGET_S:.2f})")
    print(f"{'scenario':<16} {'washout':<10} {'score':>7} {'wall_s':>7} {'RTF':>6} {'p99_ms':>7}")
    for r in summary["runs"]:
        p99 = r["solver_p99_ms"]
        print(
            f"{r['scenario']:<16} {r['washout']:<10} {r['score']:7.3f} {r['wall_s']:7.1f} "
            f"{r['realtime_factor']:6.2f} {'-' if p99 is None else format(p99, '7.2f'):>7}"
        )
    ratios = summary.get("score_ratio_mpc_over_classical") or {}
    for s, v in ratios.items():
        print(f"score ratio mpc / classical, {s}: {'-' if v is None else format(v, '.3f')}")
    print(f"outputs: {out}")
    return 0 if wall <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
