"""Coordinate search of the MPC's perceived-error weights ``q`` in the MuJoCo loop.

Objective: the mean over the four FAA scenarios of the closed-loop score of the MPC divided by
that of ``classical-tuned`` (both run here through :func:`stewart_twin.loop.run_closed_loop`),
subject to zero commanded and measured leg violations. Each sweep tries every weight times 2
and times 0.5 (and, with ``--scale-move``, all six together); the first improving move is
taken. Deterministic (the loop is bit-identical); the scenarios run in parallel over
``--workers`` processes. This is how the default ``MPCParams.q`` was chosen; the classical
baseline was tuned on the same four scenarios (``stewart-twin tune``).

Usage::

    .venv/bin/python tools/tune_mpc_weights.py [--start "(1.5,6,0.04,0.5,1,2)"] [--sweeps 3]
        [--scale-move] [--workers 2] [--log FILE]
"""

from __future__ import annotations

import argparse
import ast
import sys
import time
from multiprocessing import get_context
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

_CUES: dict = {}


def _cues(scen: str):  # noqa: ANN202
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues

    if scen not in _CUES:
        _CUES[scen] = scenario_cues(resolve_scenario(scen), dt_s=0.01)
    return _CUES[scen]


def _run(job: tuple[str, tuple[float, ...] | None]) -> tuple[float, int]:
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.washout.mpc import MPCParams, MPCWashout

    scen, q = job
    w = "classical-tuned" if q is None else MPCWashout(MPCParams(q=q), dt_s=0.01)
    m = run_closed_loop(_cues(scen), w, washout_name="candidate").metrics
    return float(m["score"]), int(m["legs"]["violations_cmd"] + m["legs"]["violations_measured"])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", default=None, help="starting q (default: MPCParams().q)")
    ap.add_argument("--sweeps", type=int, default=3)
    ap.add_argument("--scale-move", action="store_true", help="also scale all six together")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--log", type=Path, default=None)
    a = ap.parse_args()

    from stewart_twin.cues.scenario import FAA_SCENARIOS
    from stewart_twin.washout.mpc import MPCParams

    scen = list(FAA_SCENARIOS)
    q = list(ast.literal_eval(a.start)) if a.start else list(MPCParams().q)
    log = a.log.open("a") if a.log else None

    def say(msg: str) -> None:
        print(msg, flush=True)
        if log:
            print(msg, file=log, flush=True)

    t0 = time.perf_counter()
    with get_context("fork").Pool(a.workers) as pool:
        base = [s for s, _ in pool.map(_run, [(s, None) for s in scen])]
        say("classical-tuned " + " ".join(f"{s:.4f}" for s in base))

        def evaluate(qc: list[float]) -> tuple[float, list[float], int]:
            out = pool.map(_run, [(s, tuple(qc)) for s in scen])
            ratios = [o[0] / b for o, b in zip(out, base, strict=True)]
            return sum(ratios) / len(ratios), [o[0] for o in out], sum(o[1] for o in out)

        best = evaluate(q)
        say(f"start q={q} mean ratio {best[0]:.4f} scores {best[1]} violations {best[2]}")
        n_moves = 7 if a.scale_move else 6
        for sweep in range(a.sweeps):
            for i in range(n_moves):
                for fac in (2.0, 0.5):
                    qc = [x * fac for x in q] if i == 6 else q[:i] + [q[i] * fac] + q[i + 1 :]
                    r = evaluate(qc)
                    took = r[2] == 0 and r[0] < best[0] - 1e-4
                    say(
                        f"sweep {sweep} move {i} x{fac}: q={[round(x, 4) for x in qc]} "
                        f"mean ratio {r[0]:.4f} scores {[round(s, 4) for s in r[1]]} "
                        f"violations {r[2]}{'  accepted' if took else ''} "
                        f"({time.perf_counter() - t0:.0f} s)"
                    )
                    if took:
                        best, q = r, qc
                        break
    say(f"final q={q} mean ratio {best[0]:.4f} scores {best[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
