"""Benchmark: cost of one SafetyLayer.step (microseconds per call, percentiles).

Three command streams at 100 Hz:

* ``feasible``  : a slow multi-axis sine well inside every limit (the layer only checks);
* ``limiting``  : a 0.5 Hz sine 3x larger than the workspace (rod braking, Table 4 limits);
* ``adversarial``: random steps, spikes, huge values, 0.01-20 Hz sines and NaN/None bursts.

Also times plain inverse kinematics (``kinematics.leg_lengths``), which is what the loop would
cost without the layer, and prints the layer's cost relative to it and to a 10 ms washout
period. ``cpu us`` is process CPU time per call (less sensitive to a loaded machine than the
wall-clock percentiles). Usage: ``.venv/bin/python tools/bench_safety.py [--steps N]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from stewart_twin.platform.kinematics import leg_lengths
from stewart_twin.platform.safety import SafetyLayer, SafetyParams
from stewart_twin.washout.base import PoseCommand

DT_S = 0.01


def _streams(n: int, rng: np.random.Generator) -> dict[str, list[PoseCommand | None]]:
    t = np.arange(n) * DT_S
    z = np.zeros(6)
    amp = np.array([0.05, 0.05, 0.03, 0.03, 0.03, 0.05])
    feas = np.sin(2 * np.pi * 0.2 * t)[:, None] * amp
    big = np.sin(2 * np.pi * 0.5 * t)[:, None] * np.array([1.5, 1.5, 1.0, 0.8, 0.8, 1.2])
    adv: list[PoseCommand | None] = []
    while len(adv) < n:
        kind = int(rng.integers(5))
        m = int(rng.integers(5, 200))
        if kind == 0:
            adv += [PoseCommand(rng.normal(size=6) * 0.5, z, z)] * m
        elif kind == 1:
            adv += [PoseCommand(rng.normal(size=6) * 1e6, z, z)] * 2
        elif kind == 2:
            f = 10 ** rng.uniform(-2, np.log10(20))
            a = rng.normal(size=6) * 0.5
            adv += [PoseCommand(np.sin(2 * np.pi * f * k * DT_S) * a, z, z) for k in range(m)]
        elif kind == 3:
            adv += [PoseCommand(np.full(6, np.nan), z, z)] * int(rng.integers(1, 20))
        else:
            adv += [None] * int(rng.integers(1, 20))
    return {
        "feasible": [PoseCommand(p, z, z) for p in feas],
        "limiting": [PoseCommand(p, z, z) for p in big],
        "adversarial": adv[:n],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    streams = _streams(args.steps, rng)

    pose = np.zeros(6)
    ik_us = []
    for _ in range(min(args.steps, 5000)):
        t0 = time.perf_counter_ns()
        leg_lengths(pose)
        ik_us.append((time.perf_counter_ns() - t0) / 1e3)
    ik_med = float(np.median(ik_us))
    print(f"kinematics.leg_lengths (reference): median {ik_med:.1f} us")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (wall times inflate)")

    layer = SafetyLayer(SafetyParams(), dt_s=DT_S)
    print(
        f"{'stream':<12} {'p50 us':>8} {'p90 us':>8} {'p99 us':>8} {'max us':>8} "
        f"{'cpu us':>7} {'x IK':>6} {'% of 10 ms':>10}  interventions (episodes)"
    )
    for name, cmds in streams.items():
        layer.reset()
        for c in cmds[:200]:  # warm-up
            layer.step(c)
        layer.reset()
        us = np.empty(len(cmds))
        step = layer.step
        cpu0 = time.process_time()
        for k, c in enumerate(cmds):
            t0 = time.perf_counter_ns()
            step(c)
            us[k] = (time.perf_counter_ns() - t0) / 1e3
        cpu_us = (time.process_time() - cpu0) / len(cmds) * 1e6
        p50, p90, p99 = np.percentile(us, [50, 90, 99])
        active = {k: v for k, v in layer.counters.items() if v}
        print(
            f"{name:<12} {p50:8.1f} {p90:8.1f} {p99:8.1f} {us.max():8.1f} {cpu_us:7.1f} "
            f"{p50 / ik_med:6.2f} "
            f"{100 * p50 * 1e-6 / DT_S:10.3f}  {active}"
        )


if __name__ == "__main__":
    main()
