"""Throughput of the closed loop, each figure beside its physical floor measured in the same run.

Usage::

    python tools/bench_loop.py                      # this tree, every section, the FAA scenarios
    python tools/bench_loop.py --baseline REV       # also git revision REV, side by side
    python tools/bench_loop.py --scenarios bank_nose_high --washouts mpc
    python tools/bench_loop.py --baseline REV --repeat 3 --parts   # medians, cost per part

Sections (each in its own process, so a baseline and this tree alternate under the same load;
first a short closed loop per washout and tree, untimed, so that a fresh checkout's compiled
kernels are cached before any figure):

a. bare ``mujoco.mj_step`` on ``models/scene.xml`` (one call per 1 ms step, and one
   ``mj_step(nstep=10)`` per 10 ms tick): the floor of the twin.
b. the twin alone (:class:`~stewart_twin.platform.twin.StewartTwin`), 100 Hz leg commands
   precomputed from IK of a multi-axis 0.5 Hz pose motion: ``set_leg_commands`` + ``step(10)``.
c. bare DAQP inside the MPC: ``Model.solve`` (the warm-started active-set iterations only),
   and ``Model.update`` + ``solve`` (DAQP's own refresh of the rows it is handed, then the
   iterations): the floor of the MPC step.
d. the whole MPC step (reference, QP build, solve, bookkeeping), open loop on a 60 s FAA cue.
e. closed loop per washout and FAA scenario, the whole run: ``run_closed_loop`` then
   ``timeseries.csv`` + ``metrics.json``; then again with ``cues.png`` + ``run.rrd``
   (the one-off import of matplotlib / rerun is reported apart, and so is the one-off start
   of the compiled per-tick kernels in the fresh process); with ``--parts`` one more
   run with timers around the washout, leg stage, twin and log (us per cue period). Each loop
   is printed beside its floor: the physics of every twin tick at the bare ``mj_step(nstep=10)``
   rate of section a (the park tail included) plus, for the MPC, section c's bare DAQP
   update + solve per cue period, as if nothing else cost anything; both are measured in the
   loop's own process (bare ticks just before and after the run, DAQP timed during it), as is
   the bare rate a loop's own ratio is taken to.
f. ``stewart-twin --help`` wall time (subprocess), beside ``python -c pass``.

Real-time factors are simulated seconds per wall second; the closed loop counts the cue
record's duration (the park tail is in the wall time, as in ``metrics.json``). The machine is
shared: every figure is printed with its ratio to the floor measured in the same process, and
the loop figures are repeated on thread CPU time (what a busy core does not steal).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
DT = 0.01
BARE_BESIDE_LOOP_S = 5.0  # simulated s of bare mj_step ticks just before and after each loop


# --------------------------------------------------------------------------------------------
# workers (run inside the tree under test)
# --------------------------------------------------------------------------------------------
def _pct(x, qs=(50, 99)) -> list[float]:
    import numpy as np

    a = np.asarray(x, dtype=float)
    return [float(v) for v in np.percentile(a, qs)] if a.size else [float("nan")] * len(qs)


def _scene():  # noqa: ANN202
    """``models/scene.xml`` as bare MuJoCo model and data, at the ``home`` keyframe."""
    import mujoco

    from stewart_twin.core.resources import MODELS_DIR

    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("home").id)
    return m, d


def sec_mujoco(seconds: float) -> dict:
    import mujoco
    import numpy as np

    m, d = _scene()
    n = int(round(seconds / m.opt.timestep))
    step = mujoco.mj_step
    t0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(n):
        step(m, d)
    loop, loop_cpu = time.perf_counter() - t0, time.thread_time() - c0
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("home").id)
    ticks = []
    t0 = time.perf_counter()
    for _ in range(n // 10):
        t1 = time.perf_counter()
        step(m, d, 10)
        ticks.append(time.perf_counter() - t1)
    nstep = time.perf_counter() - t0
    return {
        "mj_rtf_loop": seconds / loop,
        "mj_rtf_loop_cpu": seconds / loop_cpu,
        "mj_rtf_nstep": seconds / nstep,
        "mj_us_per_step": loop / n * 1e6,
        "mj_tick_us_p50_p99": [v * 1e6 for v in _pct(ticks)],
        "mj_finite": bool(np.all(np.isfinite(d.qpos))),
    }


def sec_twin(seconds: float) -> dict:
    import numpy as np

    from stewart_twin.platform.kinematics import leg_lengths, pose_rate_jacobian
    from stewart_twin.platform.twin import StewartTwin

    tw = StewartTwin()
    tw.reset()
    w = 2 * np.pi * 0.5
    amp = np.array([0.15, 0.1, 0.08, 0.08, 0.08, 0.1])
    n = int(round(seconds / DT))
    n_sub = int(round(DT / tw.dt_s))
    t = np.arange(n) * DT
    cmds = []
    for tk in t:
        pose = amp * np.sin(w * tk)
        vel = amp * w * np.cos(w * tk)
        cmds.append((leg_lengths(pose), pose_rate_jacobian(pose) @ vel))
    ticks = []
    t0, c0 = time.perf_counter(), time.thread_time()
    for legs, vel in cmds:
        t1 = time.perf_counter()
        tw.set_leg_commands(legs, vel)
        tw.step(n_sub)
        ticks.append(time.perf_counter() - t1)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    r = tw.read()
    return {
        "twin_rtf": seconds / wall,
        "twin_rtf_cpu": seconds / cpu,
        "twin_tick_us_p50_p99": [v * 1e6 for v in _pct(ticks)],
        "twin_final_pose": [float(v) for v in r.pose],
    }


def sec_mpc(seconds: float) -> dict:
    import numpy as np

    from stewart_twin.cues import AircraftCues
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues
    from stewart_twin.washout.mpc import MPCWashout

    qp_s = _timed_daqp()
    c = scenario_cues(resolve_scenario("bank_nose_high"), DT)
    n = int(round(seconds / DT))
    idx = np.minimum(np.arange(n), len(c) - 1)
    cues = AircraftCues(c.name, np.arange(n) * DT, c.f_mps2[idx], c.omega_rad_s[idx])
    mpc = MPCWashout(dt_s=DT)
    mpc.reset(cues.sample(0))
    qp_s.clear()
    cpu = []
    for k in range(n):
        c0 = time.thread_time()
        mpc.step(cues.sample(k))
        cpu.append(time.thread_time() - c0)
    st = mpc.stats
    fb = st.fallbacks
    return {
        "mpc_step_ms_p50_p99": [v * 1e3 for v in _pct(st.step_times_s)],
        "mpc_step_cpu_ms_p50_p99": [v * 1e3 for v in _pct(cpu)],
        "mpc_backend_ms_p50_p99": [v * 1e3 for v in _pct(st.solve_times_s)],
        "daqp_solve_ms_p50_p99": [v * 1e3 for v in _pct([q[1] for q in qp_s])],
        "daqp_update_solve_ms_p50_p99": [v * 1e3 for v in _pct([q[0] + q[1] for q in qp_s])],
        "mpc_open_loop_fallbacks": int(fb.get("shifted", 0) + fb.get("brake", 0)),
    }


def _kernel_startup() -> float:
    """The one-off start of the compiled kernels in a fresh process (numba's first dispatch:
    about a second, paid once per process, like an import), s; 0 for a tree without them."""
    try:
        from stewart_twin.core.numeric import all_finite
    except ImportError:
        return 0.0
    import numpy as np

    t0 = time.perf_counter()
    all_finite(np.zeros(1))
    return time.perf_counter() - t0


def _bare_tick_rtf(seconds: float) -> float:
    """x real time of bare ``mj_step(nstep=10)`` ticks on ``models/scene.xml``."""
    import mujoco

    m, d = _scene()
    n = int(round(seconds / DT))
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d, 10)
    return seconds / (time.perf_counter() - t0)


def _timed_daqp() -> list[tuple[float, float]]:
    """Make every ``daqp.Model`` of this process time its solves: each ``solve`` appends
    ``(update_s, solve_s)`` to the returned list, ``update_s`` the ``update`` since the
    previous solve of that model (0 after a fresh setup): the solver's own share of a run."""
    import daqp

    spent: list[tuple[float, float]] = []
    base = getattr(daqp.Model, "untimed", daqp.Model)

    class TimedModel(base):
        untimed = base

        def update(self, **kw):  # noqa: ANN003, D102
            t0 = time.perf_counter()
            out = super().update(**kw)
            self._t_update = time.perf_counter() - t0
            return out

        def solve(self):  # noqa: D102
            t0 = time.perf_counter()
            out = super().solve()
            spent.append((getattr(self, "_t_update", 0.0), time.perf_counter() - t0))
            self._t_update = 0.0
            return out

    daqp.Model = TimedModel
    return spent


def sec_loop(scenario: str, washout: str, out: Path) -> dict:
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.viz import outputs

    cues = scenario_cues(resolve_scenario(scenario), dt_s=DT)
    kernel_start_s = _kernel_startup()
    qp_s = _timed_daqp()
    bare = [_bare_tick_rtf(BARE_BESIDE_LOOP_S)]
    t0, c0 = time.perf_counter(), time.thread_time()
    res = run_closed_loop(cues, washout)
    t1 = time.perf_counter()
    n_qp = len(qp_s)
    outputs.write_run_outputs(res, out / "min", rrd=False, png=False)
    t2, c2 = time.perf_counter(), time.thread_time()
    import matplotlib.pyplot  # noqa: F401 - the one-off import, timed apart
    import rerun  # noqa: F401

    from stewart_twin.viz import plotting, rrd  # noqa: F401

    t3 = time.perf_counter()
    outputs.write_run_outputs(res, out / "all", rrd=True, png=True)
    t4 = time.perf_counter()
    bare.append(_bare_tick_rtf(BARE_BESIDE_LOOP_S))
    m = res.metrics
    dur = float(m["duration_s"])
    solver = m.get("solver") or {}
    park_s = float((m.get("park") or {}).get("duration_s", 0.0))
    return {
        "duration_s": dur,
        "ticks": int(round((dur + park_s) / DT)),
        "loop_s": t1 - t0,
        "outputs_min_s": t2 - t1,
        "viz_import_s": t3 - t2,
        "kernel_start_s": kernel_start_s,
        "outputs_all_s": t4 - t3,
        "bare_tick_rtf": 0.5 * (bare[0] + bare[1]),
        "qp_update_solve_s": float(sum(u + v for u, v in qp_s[:n_qp])),
        "rtf_min": dur / (t2 - t0),
        "rtf_min_cpu": dur / (c2 - c0),
        "rtf_all": dur / (t1 - t0 + t4 - t3),
        "outputs_min_frac": (t2 - t1) / (t2 - t0),
        "outputs_all_frac": (t4 - t3) / (t1 - t0 + t4 - t3),
        "score": float(m["score"]),
        "fallbacks": solver.get("fallbacks"),
        "step_p99_ms": solver.get("step_p99_ms"),
        "solve_median_ms": solver.get("median_ms"),
    }


_PARTS = (
    ("washout", None, "step"),
    ("leg stage", "stewart_twin.loop:LegStage", "step"),
    ("twin set", "stewart_twin.platform.twin:StewartTwin", "set_leg_commands"),
    ("twin step", "stewart_twin.platform.twin:StewartTwin", "step"),
    ("tick log", "stewart_twin.loop:TickLog", "append"),
)


def sec_parts(scenario: str, washout: str) -> dict:
    """Wall time per cue period (us) of each part of one more closed-loop run, by timers
    around the parts' methods; ``rest`` is the run's remainder (setup, park tail glue, metrics).
    """
    import importlib

    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.registry import make_washout

    cues = scenario_cues(resolve_scenario(scenario), dt_s=DT)
    wo = make_washout(washout, cues, DT)
    spent: dict[str, list[float]] = {}

    def timed(owner: type, name: str, label: str) -> None:
        fn = getattr(owner, name)

        def wrapper(*a, **k):  # noqa: ANN002, ANN003, ANN202
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent.setdefault(label, []).append(time.perf_counter() - t0)

        setattr(owner, name, wrapper)

    for label, where, name in _PARTS:
        if where is None:
            owner = type(wo)
        else:
            mod, cls = where.split(":")
            owner = getattr(importlib.import_module(mod), cls)
        timed(owner, name, label)
    t0 = time.perf_counter()
    run_closed_loop(cues, wo)
    wall = time.perf_counter() - t0
    n = len(cues)
    per = {k: sum(v) / n * 1e6 for k, v in spent.items()}
    per["rest"] = wall / n * 1e6 - sum(per.values())
    return {"parts_us_per_period": per}


def sec_help(repeat: int) -> dict:
    env = dict(os.environ)

    def wall(cmd: list[str]) -> float:
        best = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            best.append(time.perf_counter() - t0)
        best.sort()
        return best[len(best) // 2]

    return {
        "help_s": wall([sys.executable, "-m", "stewart_twin", "--help"]),
        "python_s": wall([sys.executable, "-c", "pass"]),
    }


def sec_warm(washouts: list[str]) -> dict:
    """A short closed loop (park tail included) with the classical washout, the MPC (which
    sections c and d step) and any other washout asked for, so that the compiled kernels of a
    tree are in its cache before anything is timed."""
    from stewart_twin.cues import AircraftCues
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop

    c = scenario_cues(resolve_scenario("bank_nose_high"), dt_s=DT)
    n = int(round(3.0 / DT))
    short = AircraftCues(c.name, c.t_s[:n], c.f_mps2[:n], c.omega_rad_s[:n])
    t0 = time.perf_counter()
    for wo in dict.fromkeys(["classical", "mpc", *washouts]):
        run_closed_loop(short, wo)
    return {"warm_s": time.perf_counter() - t0}


def worker(args: argparse.Namespace) -> dict:
    if args.worker == "warm":
        return sec_warm(args.washouts.split(","))
    if args.worker == "micro":
        out = {}
        out.update(sec_mujoco(args.bare_s))
        out.update(sec_twin(args.bare_s))
        out.update(sec_mpc(args.mpc_s))
        out.update(sec_help(args.help_repeat))
        return out
    with tempfile.TemporaryDirectory(prefix="bench_loop_") as tmp:
        out = sec_loop(args.scenario, args.washout, Path(tmp))
    if args.parts:
        out.update(sec_parts(args.scenario, args.washout))
    return out


# --------------------------------------------------------------------------------------------
# driver
# --------------------------------------------------------------------------------------------
def _run_worker(tree: Path, argv: list[str]) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        path = fh.name
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), *argv, "--json-out", path]
    subprocess.run(cmd, env=env, check=True)
    data = json.loads(Path(path).read_text())
    os.unlink(path)
    return data


def _checkout(rev: str) -> Path:
    dst = Path(tempfile.mkdtemp(prefix="bench_loop_base_"))
    archive = subprocess.run(
        ["git", "-C", str(HERE), "archive", rev, "stewart_twin"], check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(dst)], input=archive, check=True)
    return dst


def _median(runs: list) -> object:
    """Median over repeated worker results, key by key (numbers, lists of numbers, dicts);
    anything else (scores, counts) from the first run."""
    import statistics

    first = runs[0]
    if isinstance(first, dict):
        return {k: _median([r[k] for r in runs]) for k in first}
    if isinstance(first, list) and all(isinstance(v, (int, float)) for v in first):
        return [statistics.median(col) for col in zip(*runs, strict=True)]
    if isinstance(first, float):
        return statistics.median(runs)
    return first


def _fmt_pair(v: list[float], unit: str = "") -> str:
    return f"{v[0]:.3f} / {v[1]:.3f}{unit}"


def _floor_rtf(loop: dict) -> float:
    """x real time of a loop in which only the physics and the solver cost anything, both
    measured in the loop's own process: bare ``mj_step(nstep=10)`` (mean of the rates just
    before and just after the run) for every twin tick, the park tail included, and the time
    DAQP's ``update`` + ``solve`` took over the run."""
    tick_s = DT / loop["bare_tick_rtf"]
    return loop["duration_s"] / (loop["ticks"] * tick_s + loop["qp_update_solve_s"])


def _report(label: str, micro: dict, loops: dict) -> list[tuple[str, str]]:
    mj = micro["mj_rtf_loop"]
    rows = [
        ("bare mj_step loop (1 call / ms), x real time", f"{mj:.1f}"),
        ("bare mj_step loop, x real time on thread CPU time", f"{micro['mj_rtf_loop_cpu']:.1f}"),
        ("bare mj_step(nstep=10) per tick, x real time", f"{micro['mj_rtf_nstep']:.1f}"),
        ("bare mj_step, us / step", f"{micro['mj_us_per_step']:.1f}"),
        (
            "twin alone, x real time (ratio to bare loop)",
            f"{micro['twin_rtf']:.1f} ({micro['twin_rtf'] / mj:.2f})",
        ),
        (
            "twin alone on thread CPU time (ratio to bare on CPU time)",
            f"{micro['twin_rtf_cpu']:.1f} ({micro['twin_rtf_cpu'] / micro['mj_rtf_loop_cpu']:.2f})",
        ),
        ("twin tick p50 / p99, us", _fmt_pair(micro["twin_tick_us_p50_p99"])),
        ("bare DAQP solve p50 / p99, ms", _fmt_pair(micro["daqp_solve_ms_p50_p99"])),
        (
            "bare DAQP update(A, f, bounds) + solve p50 / p99, ms",
            _fmt_pair(micro["daqp_update_solve_ms_p50_p99"]),
        ),
        ("MPC backend call p50 / p99, ms", _fmt_pair(micro["mpc_backend_ms_p50_p99"])),
        (
            "MPC step p50 / p99, ms (ratio p50 to bare QP)",
            f"{_fmt_pair(micro['mpc_step_ms_p50_p99'])} "
            f"({micro['mpc_step_ms_p50_p99'][0] / micro['daqp_solve_ms_p50_p99'][0]:.1f})",
        ),
        ("MPC step thread-CPU p50 / p99, ms", _fmt_pair(micro["mpc_step_cpu_ms_p50_p99"])),
        ("MPC open-loop fallbacks", str(micro["mpc_open_loop_fallbacks"])),
        (
            "stewart-twin --help, s (python -c pass)",
            f"{micro['help_s']:.3f} ({micro['python_s']:.3f})",
        ),
    ]
    for (sc, wo), r in loops.items():
        rows.append(
            (
                f"{wo:9s} {sc:15s} x real time csv+json (ratio to bare ticks beside it) | +png+rrd",
                f"{r['rtf_min']:.1f} ({r['rtf_min'] / r['bare_tick_rtf']:.2f}) | "
                f"{r['rtf_all']:.1f}",
            )
        )
        rows.append(
            (
                f"{wo:9s} {sc:15s} x real time csv+json on thread CPU time",
                f"{r['rtf_min_cpu']:.1f}",
            )
        )
        rows.append(
            (
                f"{wo:9s} {sc:15s} outputs share csv+json | +png+rrd | viz import s | jit start s",
                f"{100 * r['outputs_min_frac']:.1f} % | {100 * r['outputs_all_frac']:.1f} % | "
                f"{r['viz_import_s']:.2f} | {r.get('kernel_start_s', 0.0):.2f}",
            )
        )
        floor = _floor_rtf(r)
        rows.append(
            (
                f"{wo:9s} {sc:15s} floor x real time (ticks per cue period) | loop / floor",
                f"{floor:.1f} ({r['ticks'] * DT / r['duration_s']:.2f}) | "
                f"{r['rtf_min'] / floor:.2f}",
            )
        )
        if "parts_us_per_period" in r:
            parts = r["parts_us_per_period"]
            rows.append(
                (
                    f"{wo:9s} {sc:15s} us / period: " + " | ".join(parts),
                    " | ".join(f"{v:.0f}" for v in parts.values()),
                )
            )
        extra = f"score {r['score']:.12f}"
        if r.get("fallbacks") is not None:
            extra += f", fallbacks {r['fallbacks']}, step p99 {r['step_p99_ms']:.3f} ms"
        rows.append((f"{wo:9s} {sc:15s} result", extra))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="git revision to measure side by side (e.g. HEAD~3)")
    ap.add_argument("--scenarios", default="nose_low,nose_high,bank_nose_low,bank_nose_high")
    ap.add_argument("--washouts", default="classical,mpc")
    ap.add_argument("--bare-s", type=float, default=20.0, help="simulated s of sections a, b")
    ap.add_argument("--mpc-s", type=float, default=60.0, help="cue seconds of section d")
    ap.add_argument("--help-repeat", type=int, default=5)
    ap.add_argument("--no-loop", action="store_true", help="skip section e")
    ap.add_argument(
        "--parts", action="store_true", help="section e: one more run per case, cost per part"
    )
    ap.add_argument("--repeat", type=int, default=1, help="runs per figure (medians shown)")
    ap.add_argument("--json", type=Path, help="write all figures here")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--scenario", help=argparse.SUPPRESS)
    ap.add_argument("--washout", help=argparse.SUPPRESS)
    ap.add_argument("--json-out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        Path(args.json_out).write_text(json.dumps(worker(args)))
        return 0

    trees = {"this": HERE}
    if args.baseline:
        trees = {f"base {args.baseline}": _checkout(args.baseline), "this": HERE}
    common = ["--bare-s", str(args.bare_s), "--mpc-s", str(args.mpc_s)]
    common += ["--help-repeat", str(args.help_repeat)]
    reps = range(max(args.repeat, 1))
    for t in trees.values():  # a fresh checkout compiles its kernels here, not in a figure
        _run_worker(t, ["--worker", "warm", "--washouts", args.washouts])
    # trees alternate inside each repetition, so both see the same load drift
    micro_runs = [{k: _run_worker(t, ["--worker", "micro", *common]) for k, t in trees.items()}
                  for _ in reps]  # fmt: skip
    micro = {k: _median([r[k] for r in micro_runs]) for k in trees}
    loops: dict[str, dict] = {k: {} for k in trees}
    if not args.no_loop:
        for sc in args.scenarios.split(","):
            for wo in args.washouts.split(","):
                argv = ["--worker", "loop", "--scenario", sc, "--washout", wo]
                argv += ["--parts"] if args.parts else []
                runs = [{k: _run_worker(t, argv) for k, t in trees.items()} for _ in reps]
                for k in trees:
                    loops[k][(sc, wo)] = _median([r[k] for r in runs])
    tables = {k: _report(k, micro[k], loops[k]) for k in trees}
    names = list(trees)
    width = max(len(r[0]) for r in tables[names[-1]])
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"\nload average {load:.1f} on {os.cpu_count()} CPUs; medians of {len(reps)} run(s)")
    print(f"{'':{width}s}  " + "  ||  ".join(names))
    for i, (label, _) in enumerate(tables[names[-1]]):
        print(f"{label:{width}s}  " + "  ||  ".join(tables[k][i][1] for k in names))
    if args.json:
        blob = {
            k: {"micro": micro[k], "loops": {f"{s}/{w}": v for (s, w), v in loops[k].items()}}
            for k in trees
        }
        args.json.write_text(json.dumps(blob, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
