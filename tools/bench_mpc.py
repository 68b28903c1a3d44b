"""Benchmark of the MPC washout: per-step time, iterations, constraint violation.

Usage::

    .venv/bin/python tools/bench_mpc.py                 # default config, 60 s FAA scenario + table
    .venv/bin/python tools/bench_mpc.py --quick         # shorter table windows

1. The default :class:`MPCWashout` over a 60 s FAA scenario (``bank_nose_high``, 50 s flown,
   padded to 60 s by holding its last sample): whole-step wall time (update + solve +
   extract) median / p95 / p99 / max, backend time, iterations, fallbacks, violations.
2. A table across solvers and horizons, condensed (DAQP and the comparison backends of
   ``tools/qp_compare.py``, ``bench`` extra) and sparse (OSQP native on
   ``qp_compare.SparseQP``), over a window of the same scenario. One-shot qpsolvers
   paths rebuild everything each call (10-25 ms per step): they get a shorter window.

The machine is shared (2 cores, several other processes): quote medians, and repeat.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from qp_compare import OsqpBackend, QpsolversBackend, SparseQP

from stewart_twin.cues import AircraftCues
from stewart_twin.cues.scenario import resolve_scenario, scenario_cues
from stewart_twin.washout.mpc import MPCParams, MPCWashout, cue_deviation
from stewart_twin.washout.qp import DaqpBackend

DT = 0.01


def pct_ms(x) -> str:
    a = np.asarray(x) * 1e3
    if a.size == 0:
        return "-"
    p = np.percentile(a, [50, 95, 99, 100])
    return f"{p[0]:7.3f} {p[1]:7.3f} {p[2]:7.3f} {p[3]:8.3f}"


def padded_cues(name: str, duration_s: float) -> AircraftCues:
    c = scenario_cues(resolve_scenario(name), DT)
    n = int(round(duration_s / DT))
    if len(c) >= n:
        idx = np.arange(n)
    else:
        idx = np.minimum(np.arange(n), len(c) - 1)
    return AircraftCues(c.name, np.arange(n) * DT, c.f_mps2[idx], c.omega_rad_s[idx])


def run_mpc(mpc: MPCWashout, cues: AircraftCues, k0: int, k1: int) -> list[float]:
    """Run and return the per-step *thread CPU* time (s): the step's own work, without the time
    the OS had the thread descheduled (the wall time is in ``mpc.stats.step_times_s``)."""
    mpc.reset(cues.sample(k0))
    cpu = []
    for k in range(k0, k1):
        c0 = time.thread_time()
        mpc.step(cues.sample(k))
        cpu.append(time.thread_time() - c0)
    return cpu


def run_sparse(params: MPCParams, cues: AircraftCues, k0: int, k1: int, eps: float) -> dict:
    """The same control loop with the sparse QP (OSQP native), same model and constraints."""
    mpc = MPCWashout(params)  # only for its problem data and running filters
    p = mpc.problem
    sq = SparseQP(
        p.pred, params.cost_weights(), p.box.points, p.limits, p.rods, params.n_fine, eps=eps
    )
    mpc.reset(cues.sample(k0))
    x = np.zeros(24)
    ves = mpc._ves_d
    xr = mpc._xr.copy()
    cue = cue_deviation(cues.f_mps2[k0], cues.omega_rad_s[k0])
    steps, solves, its, viol, fails = [], [], [], 0.0, 0
    pbar = np.tile(x[:6], (p.rods.points.size, 1))
    for k in range(k0, k1):
        t0 = time.perf_counter()
        xr = ves.a @ xr + ves.b @ cue
        cue = cue_deviation(cues.f_mps2[k], cues.omega_rad_s[k])
        r = (p.ref_x @ xr + p.ref_u @ cue).reshape(-1, 6)
        res = sq.solve(x, r, pbar)
        solves.append(res.solve_time_s)
        its.append(res.iterations)
        if res.status == "optimal":
            u = res.x
            viol = max(viol, sq.violation)
            pbar = sq.predicted_poses(p.rods.points)
        else:
            fails += 1
            u = np.zeros(6)
        x = mpc._a0 @ x + mpc._b0 @ np.clip(u, p.lb[:6], p.ub[:6])
        steps.append(time.perf_counter() - t0)
    return dict(steps=steps, solves=solves, its=its, viol=viol, fails=fails)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="bank_nose_high")
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--quick", action="store_true", help="short table windows")
    args = ap.parse_args()
    cues = padded_cues(args.scenario, args.duration)
    n = len(cues)
    print(f"scenario {cues.name}: {n} steps of {DT} s ({n * DT:.0f} s)")

    # 1. Default configuration, whole scenario.
    mpc = MPCWashout(dt_s=DT)
    t0 = time.perf_counter()
    cpu = run_mpc(mpc, cues, 0, n)
    wall = time.perf_counter() - t0
    st = mpc.stats
    p = mpc.params
    print(
        f"\nDEFAULT: horizon {p.horizon_s} s, grid {mpc.problem.pred.grid.n_points} points "
        f"({p.n_fine} x {DT} s + {p.prediction_dt_s} s), {mpc.problem.pred.n_u} variables, "
        f"{mpc._a_full.shape[0]} rows + {mpc.problem.pred.n_u} bounds, solver {mpc.backend.name}"
    )
    print("                       median     p95     p99      max  (ms)")
    print(f"  whole step (wall) {pct_ms(st.step_times_s)}")
    print(f"  whole step (CPU)  {pct_ms(cpu)}   (thread CPU time: excludes preemption)")
    print(f"  backend solve     {pct_ms(st.solve_times_s)}")
    it = np.asarray(st.iterations)
    print(
        f"  iterations median {np.median(it):.0f}, p99 {np.percentile(it, 99):.0f}, max {it.max()}"
    )
    print(f"  fallbacks {dict((k, v) for k, v in st.fallbacks.items() if v) or 'none'}")
    print(
        f"  max violation: QP rows {st.max_qp_violation:.1e}, realised box "
        f"{st.max_box_violation:.1e}, exact-IK rods {st.max_rod_violation_m:.1e} m"
    )
    print(
        f"  loop wall time {wall:.1f} s for {n * DT:.0f} s simulated ({wall / (n * DT):.3f} x RT)"
    )

    # 2. Table across solvers and horizons.
    k0 = int(5.0 / DT)
    win_fast = int((8.0 if args.quick else 20.0) / DT)
    win_slow = int((2.0 if args.quick else 4.0) / DT)
    configs = []
    for hor in (1.0, 2.0, 3.0):
        nm = {1.0: 10, 2.0: 15, 3.0: 18}[hor]
        configs.append((hor, nm))
    backends = [
        ("daqp native LDP warm", lambda: DaqpBackend(), win_fast),
        ("daqp native plain warm", lambda: DaqpBackend(ldp=False), win_fast),
        ("daqp native LDP cold", lambda: DaqpBackend(warm=False), win_fast),
        ("osqp native dense eps1e-3", lambda: OsqpBackend(), win_fast),
        ("osqp native dense eps1e-5", lambda: OsqpBackend(1e-5, 1e-5), win_fast),
        ("qpsolvers quadprog", lambda: QpsolversBackend("quadprog"), win_slow),
        ("qpsolvers daqp", lambda: QpsolversBackend("daqp"), win_slow),
    ]
    print(
        f"\nTABLE (window {k0 * DT:.0f}-{(k0 + win_fast) * DT:.0f} s for native solvers, "
        f"{win_slow * DT:.0f} s for one-shot qpsolvers; times in ms)"
    )
    hdr = (
        f"{'formulation / solver':28s} {'hor':>4s} {'vars':>4s} {'step med':>8s} {'p95':>7s} "
        f"{'p99':>7s} {'max':>8s} {'solve med':>9s} {'it med':>6s} {'it max':>6s} "
        f"{'viol':>8s} {'du0 max':>8s} {'fb':>4s}"
    )
    print(hdr)
    for hor, nm in configs:
        params = dataclasses.replace(MPCParams(), horizon_s=hor, n_moves=nm)
        ref_u = None
        for label, make, win in backends:
            m = MPCWashout(params, dt_s=DT, backend=make())
            # First inputs along a reference trajectory: compare every solver on the SAME QPs.
            us = []
            m.reset(cues.sample(k0))
            for k in range(k0, k0 + win):
                c = m.step(cues.sample(k))
                us.append(c.acc)
            us = np.array(us)
            if ref_u is None:
                ref_u = us
            du = np.max(np.abs(us - ref_u[: len(us)]))
            s = m.stats
            it = np.asarray(s.iterations)
            nfb = s.fallbacks["failed"] + s.fallbacks["infeasible"]
            print(
                f"{'condensed ' + label:28s} {hor:4.1f} {m.problem.pred.n_u:4d} "
                f"{pct_ms(s.step_times_s)} {np.median(s.solve_times_s) * 1e3:9.3f} "
                f"{np.median(it):6.0f} {it.max():6d} {s.max_qp_violation:8.1e} {du:8.1e} {nfb:4d}",
                flush=True,
            )
        for eps in (1e-3, 1e-5):
            r = run_sparse(params, cues, k0, k0 + win_slow * 2, eps)
            it = np.asarray(r["its"])
            print(
                f"{f'sparse osqp native eps{eps:g}':28s} {hor:4.1f} {'-':>4s} "
                f"{pct_ms(r['steps'])} {np.median(r['solves']) * 1e3:9.3f} {np.median(it):6.0f} "
                f"{it.max():6d} {r['viol']:8.1e} {'-':>8s} {r['fails']:4d}",
                flush=True,
            )
    print(
        "\nviol = max row violation of accepted QP solutions; du0 = max difference of the applied"
        "\ninput to the first solver's closed loop (closed loops diverge once any input differs);"
        "\nfb = failed/infeasible solves (fallbacks used)."
    )


if __name__ == "__main__":
    main()
