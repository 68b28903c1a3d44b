"""Coordinate search of the MPC's perceived-error weights ``q`` in the MuJoCo loop.

Objective: the mean over a set of flights (the four FAA scenarios, or with ``--spec`` an evenly
spaced subset of ``--flights`` flights of a sweep spec's population, e.g. the bundled ``train``)
of the closed-loop score of the MPC divided by that of ``--baseline`` (default ``classical``,
the literature defaults: a fixed per-flight scale that does not move when the tuned classical
is re-tuned; both run here through :func:`stewart_twin.loop.run_closed_loop`), subject to zero
commanded and measured leg violations (a candidate with any is infeasible) and, with
``--faa-guard TOL``, to no FAA scenario scoring more than ``TOL`` above the starting weights.
The search is :func:`stewart_twin.analysis.tuning.pattern_search` on ``log q``: each sweep
tries every weight times ``2**step`` and ``2**-step`` (``step`` = 1 at first), plus the
combined move of every improving weight; the best move that gains more than 1e-4 is taken,
otherwise the step halves. Deterministic (the loop is bit-identical); every sweep's runs are
tasks of the batch engine (``--workers`` local processes, default the machine's cores, or the
Dask scheduler at ``--address``), on cues flown once here and shared. The classical-tuned
baseline is tuned on the same population (``stewart-twin tune --spec train --flights N``).

Usage::

    .venv/bin/python tools/tune_mpc_weights.py [--start "(1.5,6,0.04,0.5,1,2)"] [--sweeps 3]
        [--spec train --flights 24 --faa-guard 0.01] [--baseline classical] [--workers N]
        [--address ADDR] [--log FILE]
"""

from __future__ import annotations

import argparse
import ast
import math
import sys
import time
from pathlib import Path

import numpy as np

from stewart_twin.analysis.tuning import pattern_search
from stewart_twin.batch.engine import Engine
from stewart_twin.batch.sweep import fly_population
from stewart_twin.cli.dispatch import add_engine_arguments, make_engine
from stewart_twin.cli.sweep import resolve_spec
from stewart_twin.core.threads import single_threaded_blas
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
from stewart_twin.loop import run_closed_loop
from stewart_twin.washout.mpc import MPCParams, MPCWashout

RANGE_DOUBLINGS = 10.0
"""Each weight is searched within ``q0 * 2**(+-RANGE_DOUBLINGS)``."""


def _run(cues: object, q: tuple[float, ...] | str) -> tuple[float, int]:
    """One closed-loop run (an engine task): the baseline washout named ``q`` or the MPC with
    weights ``q``."""
    w = q if isinstance(q, str) else MPCWashout(MPCParams(q=q), dt_s=0.01)
    m = run_closed_loop(cues, w, washout_name="candidate").metrics
    return float(m["score"]), int(m["legs"]["violations_cmd"] + m["legs"]["violations_measured"])


def _flights(a: argparse.Namespace, engine: Engine) -> list[AircraftCues]:
    """The cues of the FAA four, or of ``a.flights`` evenly spaced flyable flights of a spec."""
    if a.spec is None:
        return [scenario_cues(resolve_scenario(s), dt_s=0.01) for s in FAA_SCENARIOS]
    ok, _failed = fly_population(resolve_spec(a.spec), engine, flights=a.flights)
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", default=None, help="starting q (default: MPCParams().q)")
    ap.add_argument("--sweeps", type=int, default=3)
    ap.add_argument("--spec", default=None, help="sweep spec (file or bundled name) to tune on")
    ap.add_argument("--flights", type=int, default=24, help="flights of --spec used (default 24)")
    ap.add_argument(
        "--faa-guard",
        type=float,
        default=None,
        help="with --spec: a candidate scoring more than this above the start q on any of the "
        "four FAA scenarios is infeasible (they stay the named compare scenarios)",
    )
    ap.add_argument(
        "--baseline",
        default="classical",
        help="washout whose score divides the MPC's per flight (default classical)",
    )
    add_engine_arguments(ap)
    ap.add_argument("--log", type=Path, default=None)
    a = ap.parse_args()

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
    with single_threaded_blas(), make_engine(a) as engine:
        engine.check_workers()
        say(f"engine {engine.describe()}")
        flown = _flights(a, engine)
        scen = [c.name for c in flown]
        say(f"{len(flown)} flights: " + " ".join(scen))
        guard = a.faa_guard is not None and a.spec is not None
        guard_cues = (
            [scenario_cues(resolve_scenario(s), dt_s=0.01) for s in FAA_SCENARIOS] if guard else []
        )
        cues = [engine.scatter(c) for c in flown + guard_cues]
        n_obj = len(flown)

        def runs(
            qs: list[tuple[float, ...] | str], on: list | None = None
        ) -> list[tuple[float, int]]:
            """Every scenario (of ``on``, default all) with each q, q-major (tasks take their
            flight from the cluster)."""
            futs = [engine.submit(_run, c, q) for q in qs for c in (cues if on is None else on)]
            return [f.result() for f in futs]

        base = [s for s, _ in runs([a.baseline], cues[:n_obj])]
        say(f"{a.baseline} " + " ".join(f"{s:.4f}" for s in base))
        guard_ref: list[float] = []
        if guard:
            guard_ref = [s for s, _ in runs([tuple(float(v) for v in q0)], cues[n_obj:])]
            say(f"FAA guard: start q scores {[round(s, 4) for s in guard_ref]} + {a.faa_guard}")

        def evaluate_batch(xs: list[np.ndarray]) -> list[float]:
            qs = [tuple(float(v) for v in np.exp2(x)) for x in xs]
            out = runs(qs)
            vals = []
            for i, q in enumerate(qs):
                all_q = out[i * len(cues) : (i + 1) * len(cues)]
                runs_q, faa_q = all_q[:n_obj], all_q[n_obj:]
                ratio = sum(o[0] / b for o, b in zip(runs_q, base, strict=True)) / n_obj
                viol = sum(o[1] for o in all_q)
                worse = [o[0] > r + a.faa_guard for o, r in zip(faa_q, guard_ref, strict=True)]
                say(
                    f"q={[round(v, 4) for v in q]} mean ratio {ratio:.4f} "
                    f"scores {[round(o[0], 4) for o in runs_q]} violations {viol}"
                    + (f" FAA {[round(o[0], 4) for o in faa_q]}" if faa_q else "")
                    + (" (FAA guard broken)" if any(worse) else "")
                    + f" ({time.perf_counter() - t0:.0f} s)"
                )
                vals.append(ratio if viol == 0 and not any(worse) else math.inf)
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
