"""Optimal bound vs causal washouts on the FAA scenarios, in the linear model (no MuJoCo).

For each scenario: the offline solve (wall time, interior-point iterations, exact-IK rod margin),
then the linear-model score (:func:`stewart_twin.analysis.optimal.linear_score`) of classical
(defaults), classical-tuned, MPC causal, MPC preview and the optimal bound, the MPC's cost
(:func:`trajectory_cost`, same function, 100 Hz quadrature) against the optimum's, and the
ratios. Usage: ``python tools/bench_optimal.py [scenario ...]``.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from stewart_twin.analysis.optimal import (
    OptimalWashout,
    linear_score,
    model_trajectory,
    trajectory_cost,
)
from stewart_twin.cues.base import CueSample
from stewart_twin.cues.scenario import FAA_SCENARIOS, resolve_scenario, scenario_cues
from stewart_twin.registry import TUNED_PATH, load_tuned_params
from stewart_twin.washout.classical import ClassicalParams, classical_commands
from stewart_twin.washout.mpc import MPCParams, MPCWashout, perceived_reference

DT = 0.01


def run(w, cues):
    w.reset(cues.sample(0))
    out = [
        w.step(CueSample(float(cues.t_s[k]), cues.f_mps2[k], cues.omega_rad_s[k]))
        for k in range(len(cues))
    ]
    return tuple(np.array([getattr(c, a) for c in out]) for a in ("pose", "vel", "acc"))


def main(names: list[str]) -> int:
    prm = MPCParams()
    w = prm.cost_weights()
    tuned = load_tuned_params() if TUNED_PATH.exists() else None
    rows = []
    for name in names:
        cues = scenario_cues(resolve_scenario(name), dt_s=DT)
        n = len(cues)
        _, ref = perceived_reference(cues, DT)
        ref_pts = ref[np.minimum(np.arange(1, n + 1), n - 1)]
        t0 = time.perf_counter()
        opt = OptimalWashout(cues, prm, dt_s=DT)
        t_opt = time.perf_counter() - t0
        r = opt.result
        cmds = {"classical": classical_commands(ClassicalParams(), cues.f_mps2, cues.omega_rad_s)}
        if tuned is not None:
            cmds["classical-tuned"] = classical_commands(tuned, cues.f_mps2, cues.omega_rad_s)
        t0 = time.perf_counter()
        cmds["mpc"] = run(MPCWashout(prm, dt_s=DT), cues)
        t_mpc = time.perf_counter() - t0
        prev = dataclasses.replace(prm, reference="preview")
        cmds["mpc-preview"] = run(MPCWashout(prev, dt_s=DT, preview=cues), cues)
        cmds["optimal"] = run(opt, cues)
        scores = {k: linear_score(cues, *v, DT) for k, v in cmds.items()}
        costs = {
            k: trajectory_cost(w, DT, model_trajectory(cmds[k][2], DT), cmds[k][2], ref_pts)
            for k in ("mpc", "mpc-preview", "optimal")
        }
        print(
            f"{name}: optimal solve {t_opt:.1f} s (IPM iterations {r.ipm_iterations}, grid "
            f"{r.input_dt_s} s, {r.inputs.shape[0]} steps), rod margin {r.rod_margin_used_m:.4f} "
            f"m, rod violation {r.rod_violation_m:.2e} m; MPC causal loop {t_mpc:.1f} s"
        )
        for k, (s, ch) in scores.items():
            print(f"  {k:<16} score {s:7.3f} | " + " ".join(f"{c:6.3f}" for c in ch))
        print(
            "  cost: "
            + ", ".join(f"{k} {v:.1f}" for k, v in costs.items())
            + f"; MPC/optimal cost {costs['mpc'] / costs['optimal']:.3f}"
        )
        rows.append((name, scores, costs))
    print("\nscenario          " + " ".join(f"{k:>15}" for k in rows[0][1]) + "  mpc/opt")
    for name, scores, _ in rows:
        ratio = scores["mpc"][0] / scores["optimal"][0]
        print(
            f"{name:<17} " + " ".join(f"{v[0]:15.3f}" for v in scores.values()) + f"  {ratio:.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:] or list(FAA_SCENARIOS)))
