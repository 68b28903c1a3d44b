"""Closed-loop (MuJoCo twin) scores of the washouts on the FAA scenarios, with MPC ratios.

For each scenario: classical (defaults), classical-tuned, MPC causal, MPC preview and the optimal
bound (all with the *current* defaults of :class:`~stewart_twin.washout.mpc.MPCParams`, or a
variant given with ``--mpc key=value``), each run through
:func:`stewart_twin.loop.run_closed_loop`. Prints the score, its per-channel terms, the
commanded / measured leg violations and the safety-layer interventions, then the table of ratios
MPC / classical, MPC / classical-tuned and MPC / optimal.

Usage::

    .venv/bin/python tools/bench_loop_scores.py [--washouts classical,mpc,...] [--json OUT]
        [--mpc rod_margin_m=0.04 --mpc "q=(1,1,1,1,1,1)"] [scenario ...]
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import json
import sys
import time
from pathlib import Path

ALL = ("classical", "classical-tuned", "mpc", "mpc-preview", "optimal")


def _mpc_params(overrides: list[str]):  # noqa: ANN202
    from stewart_twin.washout.mpc import MPCParams

    kw = {}
    for item in overrides:
        key, val = item.split("=", 1)
        try:
            kw[key] = ast.literal_eval(val)
        except (ValueError, SyntaxError):
            kw[key] = val
    return MPCParams(**kw)


def _make(name: str, cues, prm, dt: float):  # noqa: ANN001, ANN202
    """The washout ``name``; the MPC-based ones with ``prm`` (the registry has the defaults)."""
    from stewart_twin.analysis.optimal import OptimalWashout
    from stewart_twin.registry import make_washout
    from stewart_twin.washout.mpc import MPCWashout

    if name == "mpc":
        return MPCWashout(prm, dt_s=dt)
    if name == "mpc-preview":
        return MPCWashout(dataclasses.replace(prm, reference="preview"), dt_s=dt, preview=cues)
    if name == "optimal":
        return OptimalWashout(cues, prm, dt_s=dt)
    return make_washout(name, cues, dt)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*")
    ap.add_argument("--washouts", default=",".join(ALL))
    ap.add_argument("--mpc", action="append", default=[], help="MPCParams override key=value")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()

    import numpy as np

    from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.perception.scoring import perceived_rest, score_from_rms

    dt = 0.01
    prm = _mpc_params(a.mpc)
    names = a.washouts.split(",")
    rows: dict[str, dict[str, dict]] = {}
    for scen in a.scenarios or list(FAA_SCENARIOS):
        cues = scenario_cues(resolve_scenario(scen), dt_s=dt)
        rows[scen] = {}
        for w in names:
            t0 = time.perf_counter()
            res = run_closed_loop(cues, _make(w, cues, prm, dt), washout_name=w)
            m = res.metrics
            err = np.sqrt(np.mean((res.perceived - res.reference) ** 2, axis=0))
            rr = np.sqrt(np.mean((res.reference - perceived_rest()) ** 2, axis=0))
            terms = score_from_rms(err, rr)[1]
            saf = m.get("safety", {})
            interv = {k: v for k, v in saf.items() if v and k not in ("engage", "park")}
            sol = m.get("solver") or {}
            rows[scen][w] = {
                "score": m["score"],
                "terms": [float(x) for x in terms],
                "viol_cmd": m["legs"]["violations_cmd"],
                "viol_meas": m["legs"]["violations_measured"],
                "margin_m": m["legs"]["margin_m"],
                "safety": interv,
                "p99_ms": sol.get("p99_ms"),
                "fallbacks": sol.get("fallbacks"),
            }
            r = rows[scen][w]
            print(
                f"{scen:<15} {w:<16} score {r['score']:6.3f} | "
                + " ".join(f"{x:5.2f}" for x in r["terms"])
                + f" | viol {r['viol_cmd']}/{r['viol_meas']} margin {r['margin_m']:.3f} m"
                f" | safety {interv} | {time.perf_counter() - t0:.0f} s",
                flush=True,
            )
    print("\nscenario        " + " ".join(f"{w:>15}" for w in names) + "  mpc/cl mpc/tu mpc/opt")
    for scen, r in rows.items():
        line = f"{scen:<15} " + " ".join(f"{r[w]['score']:15.3f}" for w in names)
        if "mpc" in r:
            for base in ("classical", "classical-tuned", "optimal"):
                if base in r:
                    line += f" {r['mpc']['score'] / r[base]['score']:6.3f}"
        print(line)
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
