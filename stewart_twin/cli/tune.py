"""``stewart-twin tune``: tune the classical washout on a set of flights (fast linear path).

The flights are the four FAA scenarios, or the population of a sweep spec (``--spec train``:
tune on the bundled train population, report on the test one).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stewart_twin.cli.dispatch import add_engine_arguments, make_engine
from stewart_twin.cli.sweep import resolve_spec
from stewart_twin.registry import TUNED_PATH

if TYPE_CHECKING:
    from stewart_twin.analysis.tuning import Evaluation


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin tune``."""
    parser.add_argument("--seed", type=int, default=8, help="optimiser seed (default 8)")
    parser.add_argument("--popsize", type=int, default=2, help="population per parameter (2)")
    parser.add_argument("--maxiter", type=int, default=12, help="sweeps / generations (default 12)")
    parser.add_argument(
        "--method",
        choices=("pattern", "de"),
        default="pattern",
        help="compass pattern search from the defaults (default) or differential evolution",
    )
    parser.add_argument(
        "--spec",
        default=None,
        help="tune on this sweep spec's population (a TOML file, or a bundled one by name: "
        "train, test, turbulence) instead of the four FAA scenarios",
    )
    parser.add_argument(
        "--flights",
        type=int,
        default=None,
        help="with --spec: tune on an evenly spaced subset of this many of its flights",
    )
    add_engine_arguments(parser)
    parser.add_argument(
        "--out", type=Path, default=TUNED_PATH, help=f"parameter file (default {TUNED_PATH})"
    )
    parser.add_argument(
        "--verify", action="store_true", help="also run defaults and winner in the MuJoCo loop"
    )


def _channel_line(label: str, evs: list[Evaluation]) -> str:
    import numpy as np

    ch = np.mean([e.channel_score for e in evs], axis=0)
    cells = " ".join(f"{c:7.3f}" for c in ch)
    return f"  {label:<10} {np.mean([e.score for e in evs]):7.3f} | {cells}"


def main(args: argparse.Namespace) -> int:
    """Run the tuning, write the parameter file, print per-scenario and per-channel results."""
    from stewart_twin.analysis.tuning import (
        DEFAULT_GAINS_1RAD_S,
        GAIN_FLOOR_FRACTION,
        ROD_MARGIN_M,
        TUNED_BOUNDS,
        evaluate,
        load_faa_data,
        load_population_data,
        tune,
    )
    from stewart_twin.core.errors import UserError
    from stewart_twin.core.limits import DOF_NAMES
    from stewart_twin.washout.classical import ClassicalParams, direct_gains

    if args.popsize < 1 or args.maxiter < 1:
        raise UserError("--popsize and --maxiter must be >= 1")
    if args.flights is not None and (args.flights < 1 or args.spec is None):
        raise UserError("--flights must be >= 1 and needs --spec")
    with make_engine(args) as engine:
        engine.check_workers()
        print(f"tune: engine {engine.describe()}", flush=True)
        if args.spec is None:
            print("tune: flying the four FAA scenarios ...", flush=True)
            data, failed = load_faa_data(), []
            flights = "the FAA scenarios"
        else:
            spec = resolve_spec(args.spec)
            print(f"tune: flying the population of {spec.name} ...", flush=True)
            data, failed = load_population_data(spec, engine, flights=args.flights)
            flights = f"the {len(data)} flights of sweep spec {spec.name}"
            for line in failed:
                print(f"tune: skipped (not flyable) {line}", flush=True)
            if not data:
                raise UserError(f"{spec}: no flight of the population could be flown")
        res = tune(
            data,
            seed=args.seed,
            popsize=args.popsize,
            maxiter=args.maxiter,
            progress=lambda s: print(f"tune: {s}", flush=True),
            method=args.method,
            engine=engine,
        )
    default = ClassicalParams()
    ev_d = [evaluate(default, d) for d in data]
    ev_t = [evaluate(res.params, d) for d in data]
    doc: dict[str, Any] = {
        "name": "classical-tuned",
        "generated_by": "stewart-twin tune",
        "settings": res.settings | {"n_evaluations": res.n_evaluations},
        "flights": flights,
        "flights_not_flyable": failed,
        "objective": f"mean over {flights} of the fast-path score; zero rod violations "
        f"(exact IK, margin {ROD_MARGIN_M} m)",
        "bounds": {k: list(v) for k, v in TUNED_BOUNDS.items()},
        "gain_floor_fraction": GAIN_FLOOR_FRACTION,
        "direct_gains_1rad_s": {
            "defaults": dict(zip(DOF_NAMES, DEFAULT_GAINS_1RAD_S.tolist(), strict=True)),
            "tuned": dict(zip(DOF_NAMES, direct_gains(res.params).tolist(), strict=True)),
        },
        "fast_path": {
            d.name: {
                "default_score": e0.score,
                "tuned_score": e1.score,
                "default_channels": dict(zip(DOF_NAMES, e0.channel_score.tolist(), strict=True)),
                "tuned_channels": dict(zip(DOF_NAMES, e1.channel_score.tolist(), strict=True)),
                "tuned_leg_min_m": e1.leg_min_m,
                "tuned_leg_max_m": e1.leg_max_m,
            }
            for d, e0, e1 in zip(data, ev_d, ev_t, strict=True)
        },
        "wall_s": res.wall_s,
        "params": res.params.to_dict(),
    }
    print(f"tune: {res.n_evaluations} evaluations in {res.wall_s:.0f} s")
    print("  per channel score terms (RMS perceived error / cue scale), mean over scenarios:")
    print(f"  {'':<10} {'score':>7} | " + " ".join(f"{n:>7}" for n in DOF_NAMES))
    print(_channel_line("defaults", ev_d))
    print(_channel_line("tuned", ev_t))
    for d, e0, e1 in zip(data, ev_d, ev_t, strict=True):
        print(
            f"  {d.name:<16} default {e0.score:.3f}  tuned {e1.score:.3f}  legs "
            f"{e1.leg_min_m:.3f}..{e1.leg_max_m:.3f} m"
        )
    _write_json(doc, Path(args.out))
    if args.verify:
        from stewart_twin import loop as pipeline
        from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
        from stewart_twin.washout.classical import ClassicalWashout

        loop: dict[str, Any] = {}
        for name in FAA_SCENARIOS:
            cues = scenario_cues(resolve_scenario(name), dt_s=0.01)
            row = {}
            for label, p in (("default", default), ("tuned", res.params)):
                r = pipeline.run_closed_loop(cues, ClassicalWashout(p), washout_name=label)
                saf = r.metrics.get("safety") or {}
                row[label] = {
                    "score": r.score,
                    "channels": {k: v["rms_error"] for k, v in r.metrics["channels"].items()},
                    "violations_cmd": r.metrics["legs"]["violations_cmd"],
                    "violations_measured": r.metrics["legs"]["violations_measured"],
                    "safety_interventions": int(sum(int(v) for v in saf.values())),
                }
            loop[name] = row
            print(f"  MuJoCo {name:<16} {json.dumps(row)}", flush=True)
        doc["mujoco_loop"] = loop
    _write_json(doc, Path(args.out))
    return 0


def _write_json(doc: dict[str, Any], out: Path) -> None:
    from stewart_twin.core.atomic import write_atomic

    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, json.dumps(doc, indent=2) + "\n")
    print(f"tune: wrote {out}", flush=True)
