"""Re-run washouts on the FAA scenarios and compare with the recorded results.

``python tools/check_results.py [--washouts classical,mpc] [--tol 1e-9]`` runs each washout on the
four FAA scenarios in the MuJoCo loop (no outputs written) and compares score, per-channel nRMSE
and correlation, leg extremes, violations and safety counts with the recorded
``docs/results/compare_summary.json``.
Prints one line per run and the largest difference; exits 1 if any exceeds the tolerance.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from stewart_twin import registry
from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
from stewart_twin.loop import run_closed_loop

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "compare_summary.json"


def _flat(run: dict) -> dict[str, float]:
    out = {"score": run["score"]}
    for ch, v in run["channels"].items():
        out[f"{ch}_nrmse"], out[f"{ch}_corr"] = v["nrmse"], v["corr"]
    for k in ("min_m", "max_m", "violations_cmd", "violations_measured"):
        out[f"legs_{k}"] = run["legs"][k]
    for k, v in (run.get("safety") or {}).items():
        out[f"safety_{k}"] = v
    return out


def main() -> int:
    """Run and compare; exit code 1 on a difference above ``--tol``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--washouts", default="classical,classical-tuned,mpc")
    ap.add_argument("--tol", type=float, default=1e-9)
    args = ap.parse_args()
    recorded = {
        (r["scenario"], r["washout"]): _flat(r) for r in json.loads(RESULTS.read_text())["runs"]
    }
    worst = 0.0
    for sc in FAA_SCENARIOS:
        cues = scenario_cues(resolve_scenario(sc), dt_s=registry.DEFAULT_WASHOUT_DT_S)
        for name in args.washouts.split(","):
            now = _flat(run_closed_loop(cues, name).metrics)
            ref = recorded[(sc, name)]
            diffs = {k: abs(float(now[k]) - float(ref[k])) for k in ref if k in now}
            key = max(diffs, key=diffs.get)
            worst = max(worst, diffs[key])
            print(
                f"{sc:16s} {name:16s} score {now['score']:.12f} max diff {diffs[key]:.2e} ({key})"
            )
    print(f"largest difference {worst:.3e} (tolerance {args.tol:g})")
    return 0 if worst <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
