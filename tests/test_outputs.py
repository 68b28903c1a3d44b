"""The output contract: documented columns and keys, rerun file read back, atomic writing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stewart_twin import loop as pipeline
from stewart_twin import registry
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.cues import AircraftCues
from stewart_twin.viz import outputs, rrd

DT = 0.01

DOCUMENTED_COLUMNS = (
    ["t_s"]
    + [f"ac_{c}" for c in ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s")]
    + [f"ref_{c}" for c in ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s")]
    + ["cmd_x_m", "cmd_y_m", "cmd_z_m", "cmd_roll_rad", "cmd_pitch_rad", "cmd_yaw_rad"]
    + [f"leg{i}_cmd_m" for i in range(1, 7)]
    + [f"leg{i}_m" for i in range(1, 7)]
    + [f"sim_{c}" for c in ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s")]
    + [f"per_{c}" for c in ("fx_mps2", "fy_mps2", "fz_mps2", "p_rad_s", "q_rad_s", "r_rad_s")]
)


def short_cues(duration_s: float = 2.5) -> AircraftCues:
    n = int(round(duration_s / DT)) + 1
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += 1.0 * np.exp(-(((t - 1.2) / 0.4) ** 2))
    w = np.zeros((n, 3))
    w[:, 0] = 0.1 * np.sin(2 * np.pi * 0.5 * t)
    return AircraftCues("short", t, f, w)


@pytest.fixture(scope="module", params=["classical", "mpc"])
def written(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    res = pipeline.run_closed_loop(short_cues(), request.param)
    out = tmp_path_factory.mktemp(f"run_{request.param}")
    outputs.write_run_outputs(res, out)
    return res, out


def test_all_outputs_exist_and_nothing_else(written) -> None:
    _, out = written
    assert sorted(p.name for p in out.iterdir()) == sorted(outputs.RUN_FILES)
    for name in outputs.RUN_FILES:
        assert (out / name).stat().st_size > 0


def test_timeseries_has_exactly_the_documented_columns(written) -> None:
    res, out = written
    header, data = outputs.read_timeseries(out / "timeseries.csv")
    assert header == DOCUMENTED_COLUMNS
    assert list(outputs.TIMESERIES_COLUMNS) == DOCUMENTED_COLUMNS
    assert data.shape == (len(res.t_s), len(DOCUMENTED_COLUMNS))
    # values round-trip exactly and sit in the right columns
    col = {c: i for i, c in enumerate(header)}
    assert np.array_equal(data[:, col["t_s"]], res.t_s)
    assert np.array_equal(data[:, col["ac_fz_mps2"]], res.aircraft[:, 2])
    assert np.array_equal(data[:, col["per_p_rad_s"]], res.perceived[:, 3])
    assert np.array_equal(data[:, col["leg6_m"]], res.leg_m[:, 5])
    assert np.array_equal(data[:, col["cmd_pitch_rad"]], res.command[:, 4])
    # at t = 0 the head feels 1 g, in aircraft axes (z down)
    assert data[0, col["sim_fz_mps2"]] == pytest.approx(-GRAVITY_MPS2, abs=1e-2)


def test_metrics_json_has_the_documented_keys(written) -> None:
    res, out = written
    m = json.loads((out / "metrics.json").read_text())
    for key in outputs.METRICS_KEYS:
        assert key in m, key
    assert m["scenario"] == "short" and m["washout"] == res.washout
    assert set(m["channels"]) == set(DOF_NAMES)
    for ch in m["channels"].values():
        assert set(outputs.CHANNEL_KEYS) <= set(ch)
    assert set(outputs.LEGS_KEYS) <= set(m["legs"])
    assert set(m["workspace"]) == set(DOF_NAMES)
    assert isinstance(m["safety"], dict)
    if res.washout == "classical":
        assert m["solver"] is None
    else:
        assert set(outputs.SOLVER_KEYS) <= set(m["solver"])
        assert m["solver"]["p99_ms"] >= m["solver"]["median_ms"] > 0.0
    assert m["score"] == pytest.approx(res.score)
    assert m["wall_s"] > 0 and m["realtime_factor"] > 0


def test_rrd_reads_back_with_the_logged_entities(written) -> None:
    _, out = written
    from rerun.chunk import RrdReader

    reader = RrdReader(str(out / "run.rrd"))
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1
    paths = rrd.read_entity_paths(out / "run.rrd")
    for p in (
        "world",
        "world/base",
        "world/base/platform",
        "world/base/platform/head",
        *[f"world/base/leg_{i}" for i in range(1, 7)],
        *[f"signals/{c}/perceived" for c in DOF_NAMES],
        "legs/limits/max",
    ):
        assert p in paths, p
    assert set(rrd.entity_paths()) <= paths


def test_rrd_platform_animation_has_one_row_per_sample(written) -> None:
    res, out = written
    from rerun.chunk import RrdReader

    rows = 0
    for ch in RrdReader(str(out / "run.rrd")).store().stream().to_chunks():
        if str(ch.entity_path).lstrip("/") == "world/base/platform" and not ch.is_static:
            rows += ch.num_rows
    assert rows == len(res.t_s)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
def test_interrupted_write_leaves_no_partial_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exc: BaseException
) -> None:
    res = pipeline.run_closed_loop(short_cues(1.0), "classical")
    import stewart_twin.viz.plotting as plotting

    def boom(result, path) -> None:  # the last writer fails after the others wrote theirs
        Path(path).write_bytes(b"half a png")
        raise exc

    monkeypatch.setattr(plotting, "plot_cues", boom)
    fresh = tmp_path / "fresh"
    with pytest.raises(type(exc)):
        outputs.write_run_outputs(res, fresh)
    assert list(fresh.iterdir()) == []  # no files, no staging folder left behind

    # with previous complete outputs present, they survive untouched
    monkeypatch.undo()
    prev = tmp_path / "prev"
    outputs.write_run_outputs(res, prev, rrd=False)
    before = _snapshot(prev)
    monkeypatch.setattr(plotting, "plot_cues", boom)
    with pytest.raises(type(exc)):
        outputs.write_run_outputs(res, prev, rrd=False)
    assert _snapshot(prev) == before


def test_exception_mid_run_writes_nothing(tmp_path: Path) -> None:
    """Compute first, write after: an exception in the loop leaves the folder empty."""
    from stewart_twin.cli.run import run_one

    class Exploding:
        dt_s = DT

        def __init__(self) -> None:
            self.k = 0

        def reset(self, first) -> None:
            self.k = 0

        def step(self, sample):
            from stewart_twin.washout.base import PoseCommand

            self.k += 1
            if self.k == 60:
                raise KeyboardInterrupt
            return PoseCommand.neutral()

    registry.register_washout("exploding-test", lambda cues, dt: Exploding())
    try:
        out = tmp_path / "run"
        with pytest.raises(KeyboardInterrupt):
            run_one(short_cues(1.0), "exploding-test", out)
        assert not out.exists() or list(out.iterdir()) == []
    finally:
        del registry.WASHOUTS["exploding-test"]


def test_json_is_strict() -> None:
    text = outputs.dumps_json({"a": float("nan"), "b": np.float64(1.5), "c": np.int64(3)})
    assert json.loads(text) == {"a": None, "b": 1.5, "c": 3}


def test_safety_events_are_logged_in_the_rrd(tmp_path: Path) -> None:
    class FailsOnce:
        dt_s = DT

        def __init__(self) -> None:
            self.k = 0

        def reset(self, first) -> None:
            self.k = 0

        def step(self, sample):
            from stewart_twin.washout.base import PoseCommand

            self.k += 1
            if self.k == 30:
                raise RuntimeError("one bad step")
            return PoseCommand.neutral()

    res = pipeline.run_closed_loop(short_cues(1.0), FailsOnce(), washout_name="fails-once")
    kinds = [k for _, k in res.safety_events]
    assert "none_cmd" in kinds
    assert res.metrics["safety"]["none_cmd"] >= 1
    assert res.metrics["safety"]["washout_exception"] == 1
    rrd.write_rrd(res, tmp_path / "run.rrd")
    assert "safety/events" in rrd.read_entity_paths(tmp_path / "run.rrd")


# ------------------------------------------------------------------------------ interruption
# Both starting states (a fresh folder, and a folder holding a previous complete run), both
# kinds of interruption (exception, KeyboardInterrupt), at every stage: inside the loop (the
# twin fails), and inside each writer of the set.


def _twin_that_fails_at(step_k: int, exc: BaseException):
    from stewart_twin.platform.twin import StewartTwin

    class FailingTwin(StewartTwin):
        calls = 0

        def step(self, n_steps: int = 1):
            FailingTwin.calls += 1
            if FailingTwin.calls == step_k:
                raise exc
            return super().step(n_steps)

    return FailingTwin()


@pytest.fixture(scope="module")
def previous_run(tmp_path_factory: pytest.TempPathFactory):
    """A complete earlier run (all four files), written once; tests copy it."""
    res = pipeline.run_closed_loop(short_cues(1.0), "classical")
    src = tmp_path_factory.mktemp("previous")
    outputs.write_run_outputs(res, src)
    return res, src


def _start(kind: str, tmp_path: Path, previous: Path) -> tuple[Path, dict[str, bytes]]:
    import shutil

    out = tmp_path / "out"
    if kind == "fresh":
        return out, {}
    shutil.copytree(previous, out)
    return out, _snapshot(out)


def _assert_untouched(out: Path, before: dict[str, bytes]) -> None:
    if not before:
        assert not out.exists() or list(out.iterdir()) == []
    else:
        assert _snapshot(out) == before  # byte-identical previous outputs, no staging left


@pytest.mark.parametrize("start", ["fresh", "previous"])
@pytest.mark.parametrize("exc", [RuntimeError("twin on fire"), KeyboardInterrupt()])
def test_interrupted_run_leaves_previous_outputs_or_none(
    start: str, exc: BaseException, tmp_path: Path, previous_run
) -> None:
    """The loop itself is interrupted (the twin raises mid-run) through ``run_one``."""
    from stewart_twin.cli.run import run_one

    out, before = _start(start, tmp_path, previous_run[1])
    twin = _twin_that_fails_at(50, exc)
    orig = pipeline._make_twin
    pipeline._make_twin = lambda: twin
    try:
        with pytest.raises(type(exc)):
            run_one(short_cues(1.0), "classical", out)
    finally:
        pipeline._make_twin = orig
    _assert_untouched(out, before)


@pytest.mark.parametrize("start", ["fresh", "previous"])
@pytest.mark.parametrize("failing", ["timeseries.csv", "metrics.json", "run.rrd", "cues.png"])
@pytest.mark.parametrize("exc", [OSError("disk full"), KeyboardInterrupt()])
def test_interrupted_writer_leaves_previous_outputs_or_none(
    start: str, failing: str, exc: BaseException, tmp_path: Path, previous_run, monkeypatch
) -> None:
    """Each writer of the set in turn fails after writing half its file."""
    res = previous_run[0]
    out, before = _start(start, tmp_path, previous_run[1])
    real = outputs.write_atomic_set

    def sabotaged(out_dir, writers):
        def half(path: Path) -> None:
            Path(path).write_bytes(b"half a file")
            raise exc

        return real(out_dir, {k: (half if k == failing else w) for k, w in writers.items()})

    monkeypatch.setattr(outputs, "write_atomic_set", sabotaged)
    with pytest.raises(type(exc)):
        outputs.write_run_outputs(res, out)
    _assert_untouched(out, before)


def test_cli_interrupt_keeps_previous_outputs(tmp_path: Path, previous_run, monkeypatch) -> None:
    """Ctrl-C in ``stewart-twin run`` (exit 130) leaves the previous complete outputs."""
    from stewart_twin.cli import main
    from stewart_twin.cues.csv_source import write_cues_csv

    csv_path = tmp_path / "cues.csv"
    write_cues_csv(short_cues(1.0), csv_path)
    out, before = _start("previous", tmp_path, previous_run[1])
    twin = _twin_that_fails_at(30, KeyboardInterrupt())
    monkeypatch.setattr(pipeline, "_make_twin", lambda: twin)
    rc = main(["run", str(csv_path), "--washout", "classical", "--out", str(out), "--quiet"])
    assert rc == 130
    _assert_untouched(out, before)


def test_metrics_report_every_intervention_kind_and_the_park(written) -> None:
    from stewart_twin.platform.safety import COUNTER_KINDS

    res, out = written
    m = json.loads((out / "metrics.json").read_text())
    assert set(COUNTER_KINDS) <= set(m["safety"]) and set(COUNTER_KINDS) <= set(
        m["safety_steps_active"]
    )
    assert all(isinstance(v, int) for v in m["safety"].values())
    for k in COUNTER_KINDS:  # an episode lasts at least one step
        assert m["safety_steps_active"][k] >= m["safety"][k]
    assert m["park"]["parked"] is True and m["park"]["duration_s"] > 0.0
    assert m["park"]["head_rate_max_over_threshold"] <= 0.5 * 1.05
    assert m["safety"]["actuator_saturation"] == 0
    # the tail is not scored and not in the time series
    assert (out / "timeseries.csv").read_text().count("\n") == len(res.t_s) + 1
    text = rrd.safety_markdown(m)
    assert all(f"| {k} |" in text for k in COUNTER_KINDS) and "Park: parked" in text


# --- the compare report, from hand-built metrics mappings ------------------------------------


def _metrics(scenario: str, washout: str, score: float, base: float = 0.0, soft=None) -> dict:
    """A metrics.json mapping with the keys the compare report reads; channel k's peak error
    is ``base + k`` and its false-cue peak ``base / 10 * k``."""
    channels = {
        c: {"nrmse": 0.5, "corr": 0.9, "peak_error": base + k, "false_cue_peak": base / 10 * k}
        for k, c in enumerate(DOF_NAMES)
    }
    solver = None
    if soft is not None:
        solver = {"p99_ms": 2.0, "fallbacks": 0, "soft_solves": soft[0], "max_slack": soft[1]}
    legs = {"min_m": 1.4, "max_m": 1.8, "violations_cmd": 0, "violations_measured": 0}
    return {
        "scenario": scenario,
        "washout": washout,
        "score": score,
        "channels": channels,
        "legs": legs,
        "solver": solver,
        "safety": {},
        "wall_s": 1.0,
        "realtime_factor": 2.0,
    }


SCORES = {  # scenario -> washout -> score; the optimal run of "c" failed
    "a": {"classical": 0.8, "classical-tuned": 0.7, "mpc": 0.5, "optimal": 0.4},
    "b": {"classical": 1.0, "classical-tuned": 0.9, "mpc": 1.1, "optimal": 0.6},
    "c": {"classical": 0.5, "classical-tuned": 0.45, "mpc": 0.3},
}
WASHOUTS = ["classical", "classical-tuned", "mpc", "optimal"]


def _runs(washouts=WASHOUTS):
    return [
        (
            _metrics(s, w, v, base=0.1 * (i + 1), soft=(3, 0.0125) if w == "mpc" else None),
            f"{s}/{w}",
        )
        for s, by in SCORES.items()
        for i, (w, v) in enumerate(by.items())
        if w in washouts
    ]


def test_share_of_achievable_improvement_is_the_formula() -> None:
    from stewart_twin.viz.report import report_markdown, share_of_improvement, summary_dict

    summary = summary_dict(_runs(), WASHOUTS, 1.0)
    share = summary["improvement_share"]
    assert share["reference"] == "classical" and share["bound"] == "optimal"
    assert share["bound_score"] == {"a": 0.4, "b": 0.6, "c": None}
    assert set(share["shares"]) == {"classical-tuned", "mpc"}  # not the reference, not the bound
    # (classical - washout) / (classical - bound)
    assert share["shares"]["mpc"]["a"] == pytest.approx((0.8 - 0.5) / (0.8 - 0.4))  # 0.75
    assert share["shares"]["classical-tuned"]["a"] == pytest.approx(0.25)
    assert share["shares"]["mpc"]["b"] == pytest.approx(-0.25)  # worse than classical
    assert share["shares"]["mpc"]["c"] is None  # no bound for this flight
    assert share_of_improvement(0.8, 0.4, 0.4) == 1.0 and share_of_improvement(0.8, 0.8, 0.4) == 0
    assert share_of_improvement(0.5, 0.4, 0.5) is None  # bound not below the reference
    assert json.loads(outputs.dumps_json(summary))["improvement_share"] == share
    md = report_markdown(summary)
    head = next(line for line in md.splitlines() if line.startswith("| scenario | classical"))
    assert head.endswith("| share classical-tuned | share mpc |")
    assert "| a | 0.800 | 0.700 | 0.500 | 0.400 |" in md
    row_a = next(line for line in md.splitlines() if line.startswith("| a | 0.800"))
    assert row_a.endswith("| 0.25 | 0.75 |")
    assert "bound the `optimal` washout's score" in md


def test_no_bound_without_the_optimal_run() -> None:
    from stewart_twin.viz.report import report_markdown, summary_dict

    washouts = ["classical", "mpc"]
    summary = summary_dict(_runs(washouts), washouts, 1.0)
    share = summary["improvement_share"]
    assert share["bound"] is None and share["shares"] == {} and share["bound_score"] == {}
    md = report_markdown(summary)
    assert "No bound: the `optimal` washout" in md and "share mpc" not in md


def test_compare_report_lists_peak_errors_false_cues_and_soft_solves() -> None:
    from stewart_twin.viz.report import report_markdown, summary_dict

    runs = _runs()
    summary = summary_dict(runs, WASHOUTS, 1.0)
    for (m, _), r in zip(runs, summary["runs"], strict=True):
        for c in DOF_NAMES:
            assert r["channels"][c]["peak_error"] == m["channels"][c]["peak_error"]
            assert r["channels"][c]["false_cue_peak"] == m["channels"][c]["false_cue_peak"]
    mpc_a = next(r for r in summary["runs"] if (r["scenario"], r["washout"]) == ("a", "mpc"))
    assert mpc_a["solver_soft_solves"] == 3 and mpc_a["solver_max_slack"] == 0.0125
    md = report_markdown(summary)
    lines = md.splitlines()
    i = lines.index("### a")
    assert lines[i + 2] == (
        "| washout | surge (m/s^2) | sway (m/s^2) | heave (m/s^2) | roll (rad/s) | pitch (rad/s) "
        "| yaw (rad/s) |"
    )
    # mpc on "a" is the third run there: peak 0.3 + k, false-cue peak 0.03 k
    assert (
        "| mpc | 0.3 / 0 | 1.3 / 0.03 | 2.3 / 0.06 | 3.3 / 0.09 | 4.3 / 0.12 | 5.3 / 0.15 |"
        in (lines[i + 4 : i + 9])
    )
    assert "a / mpc 3 soft solves, max slack 0.0125" in md
    assert "classical 3 soft solves" not in md  # classical runs have no solver
