"""The ``run`` and ``compare`` subcommands: happy path, and bad input as one line, exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart_twin import registry
from stewart_twin.cli import main
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.csv_source import write_cues_csv
from tests.paths import REPO_ROOT

DT = 0.01


@pytest.fixture(scope="module")
def cue_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    n = 151
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += 0.8 * np.exp(-(((t - 0.8) / 0.3) ** 2))
    w = np.zeros((n, 3))
    w[:, 1] = 0.05 * np.sin(2 * np.pi * t)
    path = tmp_path_factory.mktemp("cues") / "pulse.csv"
    write_cues_csv(AircraftCues("pulse", t, f, w), path)
    return path


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


def test_run_writes_the_outputs(cue_csv: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    rc = main(["run", str(cue_csv), "--washout", "classical", "--out", str(out), "--quiet"])
    assert rc == 0
    assert {p.name for p in out.iterdir()} == {
        "timeseries.csv",
        "metrics.json",
        "run.rrd",
        "cues.png",
    }
    m = json.loads((out / "metrics.json").read_text())
    assert m["washout"] == "classical" and m["scenario"] == "pulse"


def test_compare_writes_report_and_runs(cue_csv: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "cmp"
    rc = main(
        ["compare", str(cue_csv), "--washouts", "classical,mpc", "--out", str(out), "--no-rrd"]
    )
    assert rc == 0
    captured = capsys.readouterr()
    assert "[1/2]" in captured.err and "[2/2]" in captured.err  # progress
    for name in ("report.md", "summary.json", "comparison.png"):
        assert (out / name).is_file(), name
    for w in ("classical", "mpc"):
        assert (out / "pulse" / w / "metrics.json").is_file()
        assert not (out / "pulse" / w / "run.rrd").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["washouts"] == ["classical", "mpc"]
    assert [r["washout"] for r in summary["runs"]] == ["classical", "mpc"]
    run_m = json.loads((out / "pulse" / "mpc" / "metrics.json").read_text())
    assert summary["runs"][1]["score"] == run_m["score"]
    assert summary["runs"][1]["solver_p99_ms"] == run_m["solver"]["p99_ms"]
    ratio = summary["score_ratio_mpc_over_classical"]["pulse"]
    assert ratio == pytest.approx(run_m["score"] / summary["runs"][0]["score"])
    report = (out / "report.md").read_text()
    assert "| pulse | mpc |" in report and "(pulse/mpc/)" in report


@pytest.mark.parametrize(
    "argv_tail",
    [
        ["run", "no/such/file.csv", "--washout", "classical"],
        ["run", "PULSE", "--washout", "nonsense"],
        ["compare", "PULSE", "--washouts", "classical,nonsense"],
        ["compare", "PULSE", "--washouts", ","],
        ["run", "BADCSV", "--washout", "classical"],
        ["run", "BADTOML", "--washout", "classical"],
        ["run", "NANCSV", "--washout", "classical"],
        ["run", "DIR", "--washout", "classical"],
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    argv_tail: list[str], cue_csv: Path, tmp_path: Path, capsys
) -> None:
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("t_s,fx_mps2\n0,1\n")
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("name = 'x'\nupset = 'nose_low'\nwobble = 3\n")
    nan_csv = tmp_path / "nan.csv"
    text = cue_csv.read_text().splitlines()
    cols = text[5].split(",")
    cols[1] = "nan"
    text[5] = ",".join(cols)
    nan_csv.write_text("\n".join(text) + "\n")
    subs = {
        "PULSE": str(cue_csv),
        "BADCSV": str(bad_csv),
        "BADTOML": str(bad_toml),
        "NANCSV": str(nan_csv),
        "DIR": str(tmp_path),
    }
    argv = [subs.get(a, a) for a in argv_tail]
    out = tmp_path / "out"
    rc = main([*argv, "--out", str(out)])
    assert rc == 2
    err = _one_line_error(capsys)
    assert err.startswith(f"stewart-twin {argv[0]}: error: ")
    assert not out.exists()


def test_out_that_is_a_file_is_a_user_error(cue_csv: Path, tmp_path: Path, capsys) -> None:
    f = tmp_path / "occupied"
    f.write_text("x")
    rc = main(["run", str(cue_csv), "--washout", "classical", "--out", str(f)])
    assert rc == 2
    assert "not a folder" in _one_line_error(capsys)


def test_cli_process_exit_code_and_stderr(cue_csv: Path, tmp_path: Path) -> None:
    """As a real process: non-zero exit, one line on stderr, no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "stewart_twin.cli", "run", "missing.toml", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_compare_skips_an_unavailable_default_washout(
    cue_csv: Path, tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    def missing(cues, dt):
        raise FileNotFoundError("no parameter file, run the tuning first")

    monkeypatch.setitem(registry.WASHOUTS, "needs-file", missing)
    monkeypatch.setattr(registry, "COMPARE_WASHOUTS", ["classical", "needs-file"])
    out = tmp_path / "cmp"
    # the monkeypatched registry exists in this process only: serial engine
    argv = ["compare", str(cue_csv), "--out", str(out), "--no-rrd", "--no-png", "--workers", "0"]
    rc = main(argv)
    assert rc == 0
    assert "skipping needs-file" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["washouts"] == ["classical"]
    # asked for explicitly, it is a user error
    x = str(tmp_path / "x")
    rc = main(
        ["compare", str(cue_csv), "--washouts", "needs-file", "--out", x, "--quiet", "--workers=0"]
    )
    assert rc == 2
    assert "not available" in _one_line_error(capsys)


def test_compare_on_two_workers_equals_serial(cue_csv: Path, tmp_path: Path) -> None:
    """Scores, channels and run files do not depend on the engine's worker count."""
    summaries, series = [], []
    for workers in ("0", "2"):
        out = tmp_path / f"w{workers}"
        argv = ["compare", str(cue_csv), "--washouts", "classical,mpc", "--out", str(out)]
        assert main([*argv, "--no-rrd", "--no-png", "--quiet", "--workers", workers]) == 0
        summaries.append(json.loads((out / "summary.json").read_text()))
        series.append(
            [(out / "pulse" / w / "timeseries.csv").read_bytes() for w in ("classical", "mpc")]
        )
    serial, parallel = summaries
    assert [(r["scenario"], r["washout"]) for r in parallel["runs"]] == [
        ("pulse", "classical"),
        ("pulse", "mpc"),
    ]
    for a, b in zip(serial["runs"], parallel["runs"], strict=True):
        assert (a["scenario"], a["washout"], a["score"]) == (
            b["scenario"],
            b["washout"],
            b["score"],
        )
    assert series[0] == series[1]


def test_two_processes_write_bit_identical_timeseries(cue_csv: Path, tmp_path: Path) -> None:
    outs = []
    for i in range(2):
        out = tmp_path / f"p{i}"
        proc = subprocess.run(
            [
                sys.executable,
                "-m",
                "stewart_twin.cli",
                "run",
                str(cue_csv),
                "--washout",
                "classical",
                "--out",
                str(out),
                "--no-rrd",
                "--no-png",
                "--quiet",
            ],
            capture_output=True,
            text=True,
            cwd=REPO_ROOT,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        outs.append((out / "timeseries.csv").read_bytes())
    assert outs[0] == outs[1]


def test_a_diverging_run_is_reported_and_the_others_kept(
    cue_csv: Path, tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    from stewart_twin import loop as pipeline
    from stewart_twin.core.errors import SimulationError
    from stewart_twin.platform.twin import StewartTwin

    real = pipeline._make_twin

    class Diverging(StewartTwin):
        def step(self, n_steps: int = 1):
            r = super().step(n_steps)
            if r.t_s > 1.0:
                raise SimulationError("test divergence at t > 1 s")
            return r

    def make() -> StewartTwin:
        return Diverging() if make.calls == 1 else real()

    make.calls = 0

    def counting() -> StewartTwin:
        make.calls += 1
        return make()

    monkeypatch.setattr(pipeline, "_make_twin", counting)
    out = tmp_path / "cmp"
    argv = ["compare", str(cue_csv), "--washouts", "mpc,classical", "--out", str(out)]
    rc = main([*argv, "--no-rrd", "--no-png", "--workers", "0"])  # the patch is in this process
    assert rc == 1
    err = capsys.readouterr().err
    assert "FAILED: test divergence" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert [r["washout"] for r in summary["runs"]] == ["classical"]
    assert summary["failed"][0]["washout"] == "mpc"
    assert not (out / "pulse" / "mpc").exists()
    assert "## Failed runs" in (out / "report.md").read_text()


def _blas_threads() -> dict[str, int]:
    from threadpoolctl import threadpool_info

    return {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}


def test_every_command_runs_with_one_blas_thread_in_every_blas_library(monkeypatch) -> None:
    import types

    import scipy.linalg  # noqa: F401 - SciPy's BLAS loaded, so both libraries are seen
    from threadpoolctl import threadpool_limits

    from stewart_twin import cli

    seen: list[dict[str, int]] = []
    fake = types.ModuleType("fake_blas_command")
    fake.add_arguments = lambda parser: None  # type: ignore[attr-defined]
    fake.main = lambda args: seen.append(_blas_threads()) or 0  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fake_blas_command", fake)
    monkeypatch.setitem(cli.COMMANDS, "fake-blas", ("fake_blas_command", "test command"))
    with threadpool_limits(limits=2, user_api="blas"):  # more than one, whatever the machine
        before = _blas_threads()
        assert len(before) >= 2 and set(before.values()) == {2}  # NumPy's and SciPy's
        assert main(["fake-blas"]) == 0
        assert _blas_threads() == before  # restored after the command
    assert len(seen) == 1
    assert set(seen[0]) == set(before) and set(seen[0].values()) == {1}
