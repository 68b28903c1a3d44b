"""Lowest score any washout can reach on each FAA scenario (linear model), and where it sits.

For each scenario: the linear-model score of the MPC-cost optimum
(:func:`~stewart_twin.analysis.optimal.solve_optimal`) and of the score minimum
(:func:`~stewart_twin.analysis.optimal.score_bound`, one SOCP per rod linearisation), their
per-channel terms, solve times, and the
score-minimum trajectory replayed through the MuJoCo twin. With ``--targets`` it prints each
target score (e.g. 0.8 x the classical washout's) against the minimum.

Usage::

    .venv/bin/python tools/bench_score_bound.py [--iterations 4] [--json OUT] [scenario ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*")
    ap.add_argument("--iterations", type=int, default=4, help="rod re-linearisations")
    ap.add_argument("--no-twin", action="store_true", help="skip the MuJoCo replay")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()

    from stewart_twin.analysis.optimal import (
        OptimalWashout,
        linear_score,
        score_bound,
        solve_optimal,
    )
    from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop

    dt = 0.01
    out: dict[str, dict] = {}
    for scen in a.scenarios or list(FAA_SCENARIOS):
        t0 = time.perf_counter()
        cues = scenario_cues(resolve_scenario(scen), dt_s=dt)
        opt = solve_optimal(cues, dt_s=dt)
        s_opt, t_opt = linear_score(cues, opt.pose, opt.vel, opt.acc, dt)
        t1 = time.perf_counter()
        b = score_bound(cues, dt_s=dt, iterations=a.iterations)
        t_sb = time.perf_counter() - t1
        row = {
            "optimal_mpc_cost_linear": s_opt,
            "optimal_terms": [float(x) for x in t_opt],
            "score_min_linear": b.score,
            "score_min_terms": [float(x) for x in b.terms],
            "history": list(b.history),
            "score_min_solve_s": t_sb,
        }
        if not a.no_twin:
            res = run_closed_loop(
                cues, OptimalWashout(cues, dt_s=dt, result=b.result), washout_name="score-min"
            )
            row["score_min_twin"] = res.metrics["score"]
            row["twin_violations"] = res.metrics["legs"]["violations_measured"]
        out[scen] = row
        terms = " ".join(f"{x:5.3f}" for x in b.terms)
        twin = f" twin {row['score_min_twin']:.4f}" if "score_min_twin" in row else ""
        print(
            f"{scen:<15} MPC-cost optimum {s_opt:.4f} | score minimum {b.score:.4f}"
            f" ({terms}){twin} | IRLS {' '.join(f'{h:.4f}' for h in b.history)}"
            f" | {time.perf_counter() - t0:.0f} s",
            flush=True,
        )
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
