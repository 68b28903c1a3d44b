"""``stewart-twin sweep`` on real Dask clusters: rows equal ``run``, resume, worker loss, specs.

One small sweep (a short direct-entry JSBSim scenario at two altitudes and a cue CSV; the
classical washout with one parameter axis and the tuned classical: 9 runs) is run on the
embedded cluster with 2 workers and serves as the reference table for the other tests.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stewart_twin import cli
from stewart_twin.batch.spec import load_spec
from stewart_twin.batch.sweep import metric_values, read_results

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = """\
name = "short_nose_low"
upset = "nose_low"
duration_s = 8.0
[entry]
mode = "direct"
[recovery]
recognition_delay_s = 1.0
[turbulence]
seed = 1
"""
SPEC = """\
name = "small"
scenarios = ["short.toml", "level.csv"]
washouts = ["classical", "classical-tuned"]
[vary]
"aircraft.altitude_ft" = [10000, 12000]
[washout.classical]
hp_trans_gain_x = [0.5, 0.6]
"""
N_RUNS = 9


def _write_inputs(d: Path) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / "short.toml").write_text(SCENARIO)
    lines = ["t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,q_rad_s,r_rad_s"]
    for k in range(801):
        t = 0.01 * k
        lines.append(
            f"{t:.2f},{0.5 * math.sin(t):.6f},0,{-9.81 + 0.3 * math.sin(2 * t):.6f},"
            f"0,{0.02 * math.sin(t):.6f},0"
        )
    (d / "level.csv").write_text("\n".join(lines) + "\n")
    (d / "small.toml").write_text(SPEC)
    return d / "small.toml"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _without_wall(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def _rows_in(path: Path) -> int:
    try:
        return max(0, len(path.read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _sweep_cmd(spec: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "stewart_twin.cli", "sweep", str(spec), "--out", str(out),
            "--quiet", *extra]  # fmt: skip


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _write_inputs(tmp_path_factory.mktemp("sweep_inputs"))


@pytest.fixture(scope="module")
def reference(spec_path: Path, tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, str]]:
    """The small sweep on the embedded cluster with 2 workers."""
    out = tmp_path_factory.mktemp("sweep_ref") / "out"
    argv = ["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--quiet"]
    assert cli.main([*argv, "--save-runs", "worst", "--worst", "1"]) == 0
    rows = read_results(out / "results.csv")
    for name in ("summary.json", "report.md", "sweep_scores.png", "sweep_paired.png"):
        assert (out / name).is_file(), name
    # the worst run of each washout variant (the report's worst flights) is saved as a normal
    # run folder, linked from the report
    summary = json.loads((out / "summary.json").read_text())
    report = (out / "report.md").read_text()
    variants = sorted({r["variant"] for r in rows})
    assert len(variants) == 3  # the classical's parameter axis makes two of them
    for variant in variants:
        worst = max((r for r in rows if r["variant"] == variant), key=lambda r: float(r["score"]))
        folder = next((out / "runs").glob(f"*-{worst['run_id']}"))
        assert {p.name for p in folder.iterdir()} >= {"metrics.json", "timeseries.csv"}
        assert json.loads((folder / "metrics.json").read_text())["score"] == float(worst["score"])
        assert f"runs/{folder.name}" in report
    assert summary["runs"] == N_RUNS and summary["failed"] == 0
    return rows


def test_rows_equal_run_command(reference, spec_path, tmp_path):
    plan = load_spec(spec_path)
    assert [r["run_id"] for r in reference] == [r.run_id for r in plan.runs]
    assert len(reference) == N_RUNS and all(r["status"] == "ok" for r in reference)
    by = {(r["scenario"], r["aircraft.altitude_ft"], r["variant"]): r for r in reference}
    # registered washouts through `stewart-twin run` itself
    cases = [
        ("short_nose_low", "12000.0", "classical-tuned"),
        ("short_nose_low", "10000.0", "classical-tuned"),
        ("level", "", "classical-tuned"),
    ]
    for scen, alt, washout in cases:
        if scen == "level":
            arg = spec_path.parent / "level.csv"
        else:
            text = SCENARIO + f"[aircraft]\naltitude_ft = {alt}\n"
            arg = tmp_path / f"short_{alt}.toml"
            arg.write_text(text.replace('name = "short_nose_low"\n', 'name = "short_nose_low"\n'))
        out = tmp_path / f"run_{scen}_{alt}_{washout}"
        argv = ["run", str(arg), "--washout", washout, "--out", str(out), "--no-rrd", "--no-png"]
        assert cli.main([*argv, "--quiet"]) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        row = by[(scen, alt, washout)]
        expected = {k: v for k, v in metric_values(metrics).items() if k != "wall_s"}
        for k, v in expected.items():
            cell = "" if v is None else repr(float(v)) if isinstance(v, float) else str(v)
            assert row[k] == cell, (scen, alt, washout, k)
    # a parameter override: the same loop with the overridden parameter set
    from stewart_twin.cues.scenario import load_scenario, scenario_cues
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.washout.classical import ClassicalParams, ClassicalWashout

    cues = scenario_cues(load_scenario(spec_path.parent / "level.csv"), dt_s=0.01)
    params = dataclasses.replace(ClassicalParams(), hp_trans_gain_x=0.5)
    res = run_closed_loop(cues, ClassicalWashout(params, dt_s=0.01))
    assert by[("level", "", "classical#1")]["score"] == repr(res.metrics["score"])


def _exercise(engine) -> None:
    """The engine API: map_unordered (results, failures, keys), scatter, submit on futures."""
    import operator

    done = list(engine.map_unordered(operator.neg, [1, 2, "x"], keys=["a", "b", "c"], retries=0))
    by = {d.key: d for d in done}
    assert sorted(d.index for d in done) == [0, 1, 2]
    assert by["a"].result == -1 and by["b"].result == -2 and by["b"].ok
    assert not by["c"].ok and isinstance(by["c"].error, TypeError)
    shared = engine.scatter([1.0, 2.0, 3.0])
    futs = [engine.submit(operator.getitem, shared, i) for i in range(3)]
    got = sorted(r for _, r, e in engine.as_completed(futs) if e is None)
    assert got == [1.0, 2.0, 3.0]
    assert engine.map(operator.mul, [1, 2, 3], shared) == [[1.0, 2.0, 3.0] * k for k in (1, 2, 3)]
    with pytest.raises(TypeError):
        engine.map(operator.neg, [1, "x"], retries=0)


def test_serial_engine():
    from stewart_twin.batch.engine import Engine

    with Engine(workers=0) as engine:
        assert engine.mode == "serial"
        _exercise(engine)


def test_local_cluster_listens_on_loopback_only():
    import psutil

    from stewart_twin.batch.engine import Engine

    with Engine(workers=1) as engine:
        assert engine.n_workers == 1
        _exercise(engine)
        # scheduler in this process; nannies and workers are its descendants
        pids = {os.getpid()} | {c.pid for c in psutil.Process().children(recursive=True)}
        ss = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, check=True).stdout
    ours = [ln for ln in ss.splitlines() if any(f"pid={p}," in ln for p in pids)]
    assert ours, ss
    for line in ours:
        assert line.split()[3].startswith("127.0.0.1:"), line


def _worker_blas_threads(_: object = None) -> list[int]:
    from threadpoolctl import threadpool_info

    from stewart_twin.core.threads import single_threaded_blas

    with single_threaded_blas():  # loads NumPy's and SciPy's BLAS, then leaves the limits
        pass
    return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: BLAS has one thread anyway")
def test_workers_run_blas_on_one_thread():
    import dask
    import distributed  # noqa: F401 - its defaults are loaded before the override below

    from stewart_twin.batch.engine import Engine

    # without Dask's own thread variables in the workers' environment, only the plugin acts
    with dask.config.set({"distributed.nanny.pre-spawn-environ": {}}), Engine(workers=1) as e:
        seen = e.client.run(_worker_blas_threads)
        assert seen and all(n and set(n) == {1} for n in seen.values()), seen
        assert set(e.map(_worker_blas_threads, [None, None])[1]) == {1}  # and inside a task


def _worker_profiler_on() -> bool:
    import dask

    return bool(dask.config.get("distributed.worker.profile.enabled"))


def test_embedded_workers_do_not_run_dasks_profiler():
    from stewart_twin.batch.engine import Engine

    with Engine(workers=1) as e:
        assert set(e.client.run(_worker_profiler_on).values()) == {False}


def test_one_worker_gives_identical_table(reference, spec_path, tmp_path):
    out = tmp_path / "one"
    assert cli.main(["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert _without_wall(read_results(out / "results.csv")) == _without_wall(reference)


def test_interrupt_and_resume(reference, spec_path, tmp_path):
    out = tmp_path / "resumed"
    # SIGINT as from a terminal: a shell without job control starts background jobs with SIGINT
    # ignored, and the child would inherit that (this test then sees the sweep finish, exit 0)
    proc = subprocess.Popen(
        _sweep_cmd(spec_path, out, "--workers", "1"),
        env=_env(),
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 90
        while _rows_in(out / "results.csv") < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, "sweep ended before it could be interrupted"
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    before = {r["run_id"]: r for r in read_results(out / "results.csv")}
    assert 3 <= len(before) < N_RUNS
    assert cli.main(["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--quiet",
                     "--resume"]) == 0  # fmt: skip
    after = read_results(out / "results.csv")
    assert _without_wall(after) == _without_wall(reference)
    for r in after:  # finished runs were kept, not repeated
        if r["run_id"] in before:
            assert r["wall_s"] == before[r["run_id"]]["wall_s"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed"] == len(before) and summary["ran_now"] == N_RUNS - len(before)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cli_cluster():
    """``dask scheduler`` + two ``dask worker`` processes (no nanny) on 127.0.0.1."""
    dask_cli = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = _env()
    procs = [
        subprocess.Popen(
            [dask_cli, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    ]  # fmt: skip
    workers = [
        subprocess.Popen(
            [dask_cli, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
             "127.0.0.1", "--no-dashboard", "--no-nanny"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
        for _ in range(2)
    ]  # fmt: skip
    procs += workers
    try:
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):  # only the processes this fixture started
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_cluster_by_address(reference, spec_path, tmp_path, cli_cluster):
    address, _ = cli_cluster
    out = tmp_path / "remote"
    assert cli.main(["sweep", str(spec_path), "--out", str(out), "--address", address,
                     "--quiet"]) == 0  # fmt: skip
    assert _without_wall(read_results(out / "results.csv")) == _without_wall(reference)


def test_worker_killed_mid_sweep(reference, spec_path, tmp_path, cli_cluster):
    address, workers = cli_cluster
    out = tmp_path / "killed"
    proc = subprocess.Popen(_sweep_cmd(spec_path, out, "--address", address), env=_env())
    try:
        deadline = time.monotonic() + 90
        while _rows_in(out / "results.csv") < 1 and time.monotonic() < deadline:
            assert proc.poll() is None, "sweep ended early"
            time.sleep(0.02)
        assert _rows_in(out / "results.csv") < N_RUNS - 2, "too late to kill mid-sweep"
        os.kill(workers[0].pid, signal.SIGKILL)
        assert proc.wait(timeout=120) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    rows = read_results(out / "results.csv")
    assert sorted(r["run_id"] for r in rows) == sorted(r["run_id"] for r in reference)
    assert _without_wall(rows) == _without_wall(reference)


BAD_SPECS = [
    ('"aircraft.wingspan_ft" = [1, 2]', "vary", "unknown scenario field"),
    ('"aircraft.altitude_ft" = [50000]', "aircraft.altitude_ft", "out of range [{lo}, 41000]"),
    ('"aircraft.altitude_ft" = []', "aircraft.altitude_ft", "empty population"),
    ('"aircraft.altitude_ft" = { uniform = [4000, 9000] }', "aircraft.altitude_ft", "samples"),
    ('"aircraft.weight_lb" = { fraction = [0.2, 1.5] }', "aircraft.weight_lb", "[0, 1]"),
    ('"aircraft.weight_lb" = [150000]', "aircraft.weight_lb", "[107000, 139000] for the 737"),
]


@pytest.mark.parametrize(
    ("body", "field", "allowed"),
    [(f'washouts = ["classical"]\n[vary]\n{v}\n', f, a) for v, f, a in BAD_SPECS]
    + [
        ('washouts = ["clasical"]\n', "washouts[0]", "unknown washout"),
        ('washouts = ["classical"]\n[washout.classical]\nhp_gain = 1.0\n', "hp_gain", "valid:"),
        ('washouts = ["classical"]\n[washout.classical]\nhp_trans_gain_x = -1\n',
         "hp_trans_gain_x", "must be in"),
        ('washouts = ["classical"]\n[washout.mpc]\nhorizon_s = 2.0\n', "washout.mpc",
         "not in washouts"),
        ('washouts = ["classical"]\nsamples = 0\n', "samples", "[1, 100000]"),
        ('washouts = ["classical"]\ncolour = 1\n', "colour", "allowed"),
    ],
)  # fmt: skip
def test_bad_spec_is_one_line_exit_2(spec_path, tmp_path, capsys, body, field, allowed):
    spec = spec_path.parent / f"bad_{abs(hash(body))}.toml"
    spec.write_text('scenarios = ["short.toml"]\n' + body)
    out = tmp_path / "never"
    assert cli.main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    from stewart_twin.cues.scenario import SCHEMA

    allowed = allowed.format(lo=f"{SCHEMA['aircraft']['altitude_ft'].lo:g}")
    assert str(spec) in err and field in err and allowed in err, err
    assert not out.exists()


def test_csv_scenarios_take_no_flight_axes(spec_path, tmp_path, capsys):
    spec = spec_path.parent / "csv_only.toml"
    spec.write_text('scenarios = ["level.csv"]\nwashouts = ["classical"]\n'
                    '[vary]\n"aircraft.altitude_ft" = [10000]\n')  # fmt: skip
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "x")]) == 2
    assert "CSV scenarios take no flight axes" in capsys.readouterr().err


def test_sampling_is_seeded_and_resolves_fractions(spec_path):
    spec = spec_path.parent / "lhs.toml"
    spec.write_text(
        'scenarios = ["short.toml"]\nwashouts = ["classical"]\nseed = 4\nsamples = 12\n'
        '[vary]\n"aircraft.type" = ["737", "A320"]\n'
        '"aircraft.weight_lb" = { fraction = [0.0, 1.0] }\n'
        '"turbulence.seed" = { integers = [1, 5] }\n'
        '"aircraft.altitude_ft" = { integers = [8000, 9000] }\n'
    )
    a, b = load_spec(spec), load_spec(spec)
    assert [f.flight_id for f in a.flights] == [f.flight_id for f in b.flights]
    from stewart_twin.cues.aircraft.jsbsim_source import AIRCRAFT

    types = set()
    for f in a.flights:
        info = AIRCRAFT[f.scenario.aircraft]
        assert info.min_weight_lb <= f.scenario.weight_lb <= info.max_weight_lb
        assert 1 <= f.scenario.turbulence_seed <= 5
        assert isinstance(f.scenario.altitude_ft, float) and f.scenario.altitude_ft.is_integer()
        types.add(f.scenario.aircraft)
    assert types == {"737", "A320"} and len(a.flights) == 12


def test_bundled_populations():
    from stewart_twin.cli.sweep import resolve_spec

    ids = {}
    for name in ("train", "test"):
        plan = load_spec(resolve_spec(name))
        assert len(plan.flights) >= 100
        assert {f.scenario.aircraft for f in plan.flights} == {"737", "A320"}
        assert {f.scenario.upset for f in plan.flights} == {
            "nose_low", "nose_high", "bank_nose_low", "bank_nose_high"
        }  # fmt: skip
        assert "aircraft.weight_lb" in plan.flight_columns
        ids[name] = {f.flight_id for f in plan.flights}
    assert not ids["train"] & ids["test"]
    turb = load_spec(resolve_spec("turbulence"))
    assert {f.scenario.turbulence_severity for f in turb.flights} == {"light", "moderate", "severe"}
    assert len({f.flight_id for f in turb.flights}) == len(turb.flights) == 20


def test_every_parametrised_washout_has_a_base():
    from stewart_twin import registry
    from stewart_twin.batch.spec import BASE_PARAMS

    assert set(BASE_PARAMS) == set(registry.PARAMS_TYPES)
    for name, type_name in registry.PARAMS_TYPES.items():
        assert type(BASE_PARAMS[name]()).__name__ == type_name


# --- peak error, false cues and the soft QP in the table and the report ----------------------


def _hand_metrics() -> dict:
    """A metrics.json mapping with distinct known values in every column metric_values reads."""
    from stewart_twin.batch.sweep import CHANNELS

    channels = {
        c: {"nrmse": 0.1 * k, "corr": 0.9, "peak_error": 1.5 + k, "false_cue_peak": 0.25 * k}
        for k, c in enumerate(CHANNELS)
    }
    return {
        "score": 0.625,
        "channels": channels,
        "legs": {"min_m": 1.35, "max_m": 1.85, "violations_cmd": 0, "violations_measured": 0},
        "safety": {"pose_accel": 2, "actuator_saturation": 1},
        "solver": {
            "p99_ms": 4.5,
            "fallbacks": 1,
            "soft_solves": 7,
            "max_slack": 0.03125,
            "rough_steps": 120,
        },
        "wall_s": 2.0,
    }


def test_new_columns_carry_the_metrics_values(spec_path):
    from stewart_twin.batch.sweep import CHANNELS, columns, make_row, variant_labels

    plan = load_spec(spec_path)
    header = columns(plan)
    for c in CHANNELS:
        assert f"{c}_peak_error" in header and f"{c}_false_cue_peak" in header
    assert {"soft_solves", "max_slack", "rough_steps"} <= set(header)
    m = _hand_metrics()
    outcome = {"status": "ok", "error": "", "metrics": metric_values(m)}
    row = make_row(plan, plan.runs[0], outcome, variant_labels(plan))
    assert list(row) == header
    for k, c in enumerate(CHANNELS):
        assert float(row[f"{c}_peak_error"]) == 1.5 + k == m["channels"][c]["peak_error"]
        assert float(row[f"{c}_false_cue_peak"]) == 0.25 * k
    assert row["soft_solves"] == "7" and float(row["max_slack"]) == 0.03125
    assert row["rough_steps"] == "120"
    m["solver"] = None  # a washout without a solver: empty cells
    row = make_row(plan, plan.runs[0], {**outcome, "metrics": metric_values(m)}, ["x"] * 3)
    assert row["soft_solves"] == row["max_slack"] == row["solver_p99_ms"] == ""
    assert row["rough_steps"] == ""


def _jolt_row(variant: str, flight: str, peaks, false_surge: float, status="ok") -> dict:
    from stewart_twin.batch.sweep import CHANNELS

    row = {"status": status, "variant": variant, "washout": variant.split("#")[0]}
    row["flight_id"] = flight
    for c, p in zip(CHANNELS, peaks, strict=True):
        row[f"{c}_peak_error"] = "" if status != "ok" else repr(float(p))
        row[f"{c}_false_cue_peak"] = repr(false_surge if c == "surge" else 0.0)
    return row


def test_sweep_report_peak_share_and_false_cue_quantiles():
    from stewart_twin.viz.sweep import jolt_markdown, jolt_summary

    one, half = [1.0] * 6, [0.5] * 6
    rows = [
        _jolt_row("classical", "f1", [2.0] * 6, 0.9),
        *(_jolt_row("classical-tuned", f, one, 0.1) for f in ("f1", "f2", "f3")),
        _jolt_row("classical-tuned", "f4", one, 0.1, status="failed"),
        _jolt_row("mpc", "f1", half, 0.0),  # below in every channel
        _jolt_row("mpc", "f2", [2.0] + half[1:], 0.2),  # surge above
        _jolt_row("mpc", "f3", one, 0.4),  # equal counts as <=
        _jolt_row("mpc", "f4", half, 0.6),  # baseline failed: not paired
    ]
    j = jolt_summary(rows, ["classical", "classical-tuned", "mpc"])
    assert j["baseline"] == "classical-tuned" and set(j["peak_share"]) == {"classical", "mpc"}
    mpc = j["peak_share"]["mpc"]
    assert mpc["n"] == 3 and mpc["surge"] == pytest.approx(2 / 3) and mpc["all"] == 2 / 3
    assert all(mpc[c] == 1.0 for c in ("sway", "heave", "roll", "pitch", "yaw"))
    assert j["peak_share"]["classical"] == {
        "n": 1, "surge": 0.0, "sway": 0.0, "heave": 0.0, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
        "all": 0.0,
    }  # fmt: skip
    fc = j["false_cue_peak"]["mpc"]["surge"]  # 0, 0.2, 0.4, 0.6
    assert fc["n"] == 4 and fc["p50"] == pytest.approx(0.3) and fc["max"] == 0.6
    assert fc["p90"] == pytest.approx(0.4 + 0.7 * 0.2)  # linear between the 3rd and 4th value
    assert j["false_cue_peak"]["classical-tuned"]["surge"]["n"] == 3  # the failed row is out
    # within the Table 1 threshold: surge 2.0 vs 1.0 is more than 0.17 above; the classical's 2.0
    # vs 1.0 too, in every channel
    w = j["peak_share_within_threshold"]
    assert w["mpc"] == {**mpc, "surge": pytest.approx(2 / 3)} and w["classical"]["all"] == 0.0
    above = [1.1, 1.1, 1.1, 1.05, 1.05, 1.05]
    near = [_jolt_row("classical-tuned", "f1", one, 0.1), _jolt_row("mpc", "f1", above, 0.0)]
    jn = jolt_summary(near, ["classical-tuned", "mpc"])
    # under the thresholds of surge / sway / heave (0.1 above) and roll / pitch (0.05 above),
    # not yaw (0.05 above its 0.045)
    assert jn["peak_share"]["mpc"]["all"] == 0.0
    wn = jn["peak_share_within_threshold"]["mpc"]
    assert [wn[c] for c in ("surge", "sway", "heave", "roll", "pitch", "yaw")] == [1, 1, 1, 1, 1, 0]
    assert j["peak_p50"]["mpc"]["surge"] == pytest.approx(0.75)  # 0.5, 2.0, 1.0, 0.5
    md = "\n".join(jolt_markdown(j))
    assert "| mpc | 3 | 0.67 | 1.00 | 1.00 | 1.00 | 1.00 | 1.00 | 0.67 |" in md
    assert "| mpc | 0.750 | 0.500 | 0.500 | 0.500 | 0.500 | 0.500 |" in md
    assert "| variant | surge (m/s^2) | sway (m/s^2) | heave (m/s^2) | roll (rad/s) |" in md
    assert "| mpc | 0.300 / 0.540 / 0.600 | 0.000 / 0.000 / 0.000 |" in md
    # without the baseline there is no comparison, and a parametrised baseline is its first
    j = jolt_summary([r for r in rows if r["variant"] != "classical-tuned"], ["classical", "mpc"])
    assert j["baseline"] is None and j["peak_share"] == {}
    assert "No `classical-tuned` variant" in "\n".join(jolt_markdown(j))
    renamed = [{**r, "variant": "classical-tuned#2"} if r["variant"] == "mpc" else r for r in rows]
    renamed = [
        {**r, "variant": "classical-tuned#1"} if r["variant"] == "classical-tuned" else r
        for r in renamed
    ]
    j = jolt_summary(renamed, ["classical", "classical-tuned#1", "classical-tuned#2"])
    assert j["baseline"] == "classical-tuned#1" and j["peak_share"]["classical-tuned#2"] == mpc


def test_summary_of_a_non_finite_washout_axis_is_strict_json(tmp_path):
    from stewart_twin.batch.sweep import SweepResult, summarise, write_summary

    spec = tmp_path / "s.toml"
    spec.write_text(
        'name = "inf-axis"\nscenarios = ["nose_low"]\nwashouts = ["mpc"]\n'
        "[washout.mpc]\ncausal_rough_thr = [[inf, inf, inf, inf, inf, inf], "
        "[1.5, 1.5, 1.5, 1.5, 1.5, 1.5]]\n"
    )
    plan = load_spec(spec)
    summary = summarise(plan, SweepResult(rows=[], ran=0, skipped=0, wall_s=0.0))
    path = write_summary(tmp_path, summary)
    doc = json.loads(path.read_text())
    axes = [v["axes"]["washout.mpc.causal_rough_thr"] for v in doc["variants"].values()]
    assert axes == [["inf"] * 6, [1.5] * 6]


def test_fly_population_names_the_flights_in_spec_order(spec_path):
    from stewart_twin.analysis.tuning import load_population_data
    from stewart_twin.batch.engine import Engine
    from stewart_twin.batch.sweep import fly_population, fly_task

    plan = load_spec(spec_path)
    with Engine(workers=0) as engine:
        flown, failed = fly_population(spec_path, engine)
        data, failed_data = load_population_data(spec_path, engine)
    assert failed == failed_data == []
    assert (
        [c.name for c in flown]
        == [f"{f.scenario.name}-{f.flight_id}" for f in plan.flights]
        == [d.name for d in data]
    )
    import numpy as np

    first = fly_task(plan.flights[0].scenario)
    np.testing.assert_array_equal(flown[0].f_mps2, first.f_mps2)
    np.testing.assert_array_equal(data[0].f_mps2, first.f_mps2)
    with Engine(workers=0) as engine:
        two, _ = fly_population(spec_path, engine, flights=2)
    assert [c.name for c in two] == [flown[0].name, flown[-1].name]
    np.testing.assert_array_equal(two[-1].f_mps2, flown[-1].f_mps2)


def test_evenly_spaced_keeps_both_ends_and_never_repeats():
    from stewart_twin.batch.sweep import evenly_spaced

    assert evenly_spaced(120, 24)[:3] == [0, 5, 10]
    for total, n in ((120, 24), (115, 40), (7, 3), (5, 5), (3, 10), (9, 1)):
        idx = evenly_spaced(total, n)
        assert len(idx) == min(n, total) and idx == sorted(set(idx))
        assert idx[0] == 0 and (n == 1 or idx[-1] == total - 1)
    assert evenly_spaced(4, None) == [0, 1, 2, 3]
    with pytest.raises(ValueError, match="n must be >= 1"):
        evenly_spaced(4, 0)
