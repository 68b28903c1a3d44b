"""Benchmark: wall and CPU time to generate each FAA scenario's cues (fly + resample to 100 Hz).

Target: a 60 s scenario in well under 2 s of wall time. Every scenario is flown for 60 s (its
TOML duration is overridden) in both entry modes, ``--repeats`` times each, uncached.

    python tools/bench_aircraft.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from stewart_twin.cues.aircraft.flight import fly
from stewart_twin.cues.aircraft.jsbsim_source import FLIGHT_RATE_HZ
from stewart_twin.cues.resample import resample_cues
from stewart_twin.cues.scenario import (
    FAA_SCENARIOS,
    SCENARIOS_DIR,
    flight_setup,
    load_scenario,
)

TARGET_S = 2.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration-s", type=float, default=60.0)
    args = ap.parse_args()
    print(f"flight model {FLIGHT_RATE_HZ:g} Hz, output 100 Hz, {args.duration_s:g} s per run")
    print(f"{'scenario':<16} {'entry':<7} {'wall p50':>9} {'wall max':>9} {'cpu p50':>8} "
          f"{'x real time':>11} {'target/wall':>11}")  # fmt: skip
    all_wall = []
    for name in FAA_SCENARIOS:
        base = load_scenario(SCENARIOS_DIR / f"{name}.toml")
        for mode in ("fly-in", "direct"):
            sc = dataclasses.replace(base, entry_mode=mode, duration_s=args.duration_s)
            setup = flight_setup(sc)
            wall, cpu = [], []
            for _ in range(args.repeats):
                w0, c0 = time.perf_counter(), time.process_time()
                resample_cues(fly(setup).cues, 0.01)
                wall.append(time.perf_counter() - w0)
                cpu.append(time.process_time() - c0)
            all_wall += wall
            w50 = float(np.median(wall))
            print(
                f"{name:<16} {mode:<7} {w50:8.3f}s {max(wall):8.3f}s {np.median(cpu):7.3f}s "
                f"{args.duration_s / w50:10.0f}x {TARGET_S / w50:10.1f}x"
            )
    aw = np.array(all_wall)
    print(
        f"all runs: wall p50 {np.percentile(aw, 50):.3f} s, p90 {np.percentile(aw, 90):.3f} s, "
        f"max {aw.max():.3f} s; target {TARGET_S:g} s -> worst ratio {TARGET_S / aw.max():.1f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
