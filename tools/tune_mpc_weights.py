"""Coordinate search of the MPC's perceived-error weights ``q`` in the MuJoCo loop.

Objective: the mean over the four FAA scenarios of the closed-loop score of the MPC divided by
that of ``classical-tuned`` (both run here through :func:`stewart_twin.loop.run_closed_loop`),
subject to zero commanded and measured leg violations (a candidate with any is infeasible).
The search is :func:`stewart_twin.analysis.tuning.pattern_search` on ``log q``: each sweep
tries every weight times ``2**step`` and ``2**-step`` (``step`` = 1 at first), plus the
combined move of every improving weight; the best move that gains more than 1e-4 is taken,
otherwise the step halves. Deterministic (the loop is bit-identical); every sweep's runs go in
parallel over ``--workers`` processes. The classical baseline was tuned on the same four
scenarios (``stewart-twin tune``).

Usage::

    .venv/bin/python tools/tune_mpc_weights.py [--start "(1.5,6,0.04,0.5,1,2)"] [--sweeps 3]
        [--workers 2] [--log FILE]
"""

from __future__ import annotations

import argparse
import ast
import math
import sys
import time
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from stewart_twin.analysis.tuning import pattern_search
from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
from stewart_twin.loop import run_closed_loop
from stewart_twin.washout.mpc import MPCParams, MPCWashout

_CUES: dict = {}

RANGE_DOUBLINGS = 10.0
"""Each weight is searched within ``q0 * 2**(+-RANGE_DOUBLINGS)``."""


def _cues(scen: str):  # noqa: ANN202
    if scen not in _CUES:
        _CUES[scen] = scenario_cues(resolve_scenario(scen), dt_s=0.01)
    return _CUES[scen]


def _run(job: tuple[str, tuple[float, ...] | None]) -> tuple[float, int]:
    scen, q = job
    w = "classical-tuned" if q is None else MPCWashout(MPCParams(q=q), dt_s=0.01)
    m = run_closed_loop(_cues(scen), w, washout_name="candidate").metrics
    return float(m["score"]), int(m["legs"]["violations_cmd"] + m["legs"]["violations_measured"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", default=None, help="starting q (default: MPCParams().q)")
    ap.add_argument("--sweeps", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--log", type=Path, default=None)
    a = ap.parse_args()

    scen = list(FAA_SCENARIOS)
    q0 = np.array(ast.literal_eval(a.start) if a.start else MPCParams().q, dtype=float)
    log = a.log.open("a") if a.log else None

    def say(msg: str) -> None:
        print(msg, flush=True)
        if log:
            print(msg, file=log, flush=True)

    # log2 q, bounded so that step0 = 1 / (2 RANGE_DOUBLINGS) of the span is one doubling
    x0 = np.log2(q0)
    lo, hi = x0 - RANGE_DOUBLINGS, x0 + RANGE_DOUBLINGS
    step0 = 1.0 / (2.0 * RANGE_DOUBLINGS)
    t0 = time.perf_counter()
    with get_context("fork").Pool(a.workers) as pool:
        base = [s for s, _ in pool.map(_run, [(s, None) for s in scen])]
        say("classical-tuned " + " ".join(f"{s:.4f}" for s in base))

        def evaluate_batch(xs: list[np.ndarray]) -> list[float]:
            qs = [tuple(float(v) for v in np.exp2(x)) for x in xs]
            out = pool.map(_run, [(s, q) for q in qs for s in scen])
            vals = []
            for i, q in enumerate(qs):
                runs = out[i * len(scen) : (i + 1) * len(scen)]
                ratio = sum(o[0] / b for o, b in zip(runs, base, strict=True)) / len(scen)
                viol = sum(o[1] for o in runs)
                say(
                    f"q={[round(v, 4) for v in q]} mean ratio {ratio:.4f} "
                    f"scores {[round(o[0], 4) for o in runs]} violations {viol} "
                    f"({time.perf_counter() - t0:.0f} s)"
                )
                vals.append(ratio if viol == 0 else math.inf)
            return vals

        xb, fb, n_eval = pattern_search(
            evaluate_batch,
            x0,
            lo,
            hi,
            step0=step0,
            min_step=step0 / 4.0,
            max_sweeps=a.sweeps,
            progress=say,
            min_improvement=1e-4,
        )
    q_best = [round(float(v), 4) for v in np.exp2(xb)]
    say(f"final q={q_best} mean ratio {fb:.4f} ({n_eval} candidates)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
