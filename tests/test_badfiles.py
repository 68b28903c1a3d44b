"""Bad input files through ``stewart-twin run``: one clear line, exit 2, nothing written.

Every case goes through the real CLI entry point (:func:`stewart_twin.cli.main`) and checks the
whole promise: return code 2, exactly one line on stderr naming the problem, no traceback, and
the ``--out`` folder never created. Huge files (sparse, 2 GiB) must be refused from their size,
before any byte is read.
"""

from __future__ import annotations

import builtins
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stewart_twin.cli import main
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.csv_source import write_cues_csv
from tests.paths import REPO_ROOT

DT = 0.01
TWO_GIB = 2 * 1024**3


@pytest.fixture(scope="module")
def good_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    n = 101
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += 0.5 * np.sin(2 * np.pi * t)
    w = np.zeros((n, 3))
    path = tmp_path_factory.mktemp("good") / "good.csv"
    write_cues_csv(AircraftCues("good", t, f, w), path)
    return path


def _edit_cell(text: str, row: int, col: int, value: str) -> str:
    lines = text.splitlines()
    cells = lines[row].split(",")
    cells[col] = value
    lines[row] = ",".join(cells)
    return "\n".join(lines) + "\n"


def _csv_case(kind: str, good: str) -> str:
    lines = good.splitlines()
    if kind == "nan":
        return _edit_cell(good, 7, 1, "nan")
    if kind == "inf":
        return _edit_cell(good, 9, 5, "inf")
    if kind == "text_value":
        return _edit_cell(good, 3, 2, "abc")
    if kind == "missing_column":
        return "\n".join(",".join(ln.split(",")[:-1]) for ln in lines) + "\n"
    if kind == "wrong_unit_header":  # specific force in g instead of m/s^2
        return good.replace("fx_mps2", "fx_g", 1)
    if kind == "time_backwards":
        return _edit_cell(good, 20, 0, "0.05")
    if kind == "time_repeated":
        t19 = lines[19].split(",")[0]
        return _edit_cell(good, 20, 0, t19)
    if kind == "ragged_row":
        return good.replace(lines[4], lines[4] + ",1.0", 1)
    if kind == "absurd_value":  # 1e6 m/s^2 passes the parser, fails the 10 g screening
        return _edit_cell(good, 11, 1, "1e6")
    if kind == "header_only":
        return lines[0] + "\n"
    if kind == "empty":
        return ""
    raise AssertionError(kind)


CSV_CASES = {
    "nan": "nan",
    "inf": "inf",
    "text_value": "abc",
    "missing_column": "missing column",
    "wrong_unit_header": "fx_mps2",
    "time_backwards": "t_s",
    "time_repeated": "t_s",
    "ragged_row": "cells",
    "absurd_value": "allowed",
    "header_only": "data rows",
    "empty": "empty",
}

TOML_CASES = {
    "malformed": ("name = 'x\nupset = nose_low\n", "invalid TOML"),
    "unknown_key": ("upset = 'nose_low'\nwobble = 3\n", "wobble"),
    "unknown_section": ("upset = 'nose_low'\n[engine]\nthrust = 1\n", "engine"),
    "string_for_number": ("upset = 'nose_low'\nduration_s = '60 s'\n", "must be a number"),
    "bool_for_number": ("upset = 'nose_low'\nduration_s = true\n", "must be a number"),
    "wrong_unit_key": ("upset = 'nose_low'\nduration_ms = 60000\n", "duration_ms"),
    "out_of_range_units": (  # a weight in kg where pounds are expected
        "upset = 'nose_low'\n[aircraft]\nweight_lb = 59000\n",
        "weight_lb",
    ),
    "unknown_choice": ("upset = 'tumble'\n", "upset"),
    "empty": ("", "upset is required"),
    "missing_csv": ("[source]\nkind = 'csv'\npath = 'nope.csv'\n", "no such file"),
}


def _check_refused(capsys: pytest.CaptureFixture[str], rc: int, out: Path, needle: str) -> str:
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("stewart-twin run: error: "), err
    assert needle.lower() in err.lower(), err
    assert not out.exists(), "nothing may be written for a bad input"
    return err


def _run(path: Path, out: Path) -> int:
    return main(["run", str(path), "--washout", "classical", "--out", str(out), "--quiet"])


@pytest.mark.parametrize("kind", sorted(CSV_CASES))
def test_bad_csv_is_one_line_exit_2_and_writes_nothing(
    kind: str, good_csv: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / f"{kind}.csv"
    bad.write_text(_csv_case(kind, good_csv.read_text()))
    out = tmp_path / "out"
    _check_refused(capsys, _run(bad, out), out, CSV_CASES[kind])


@pytest.mark.parametrize("kind", sorted(TOML_CASES))
def test_bad_toml_is_one_line_exit_2_and_writes_nothing(
    kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, needle = TOML_CASES[kind]
    bad = tmp_path / f"{kind}.toml"
    bad.write_text(text)
    out = tmp_path / "out"
    _check_refused(capsys, _run(bad, out), out, needle)


def test_binary_toml_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "blob.toml"
    bad.write_bytes(bytes(range(256)) * 4)
    out = tmp_path / "out"
    _check_refused(capsys, _run(bad, out), out, "blob.toml")


@pytest.mark.parametrize("suffix", [".csv", ".toml"])
def test_two_gib_file_is_refused_unread(
    suffix: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:
    """A sparse 2 GiB file is refused from its size: opening it at all fails the test."""
    big = tmp_path / f"big{suffix}"
    with open(big, "wb") as fh:
        fh.truncate(TWO_GIB)
    assert big.stat().st_size == TWO_GIB
    real_open = builtins.open

    def guarded_open(file, *args, **kwargs):
        if Path(str(file)).resolve() == big.resolve():
            raise AssertionError("the 2 GiB file was opened")
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded_open)
    monkeypatch.setattr(Path, "open", lambda self, *a, **k: guarded_open(self, *a, **k))
    out = tmp_path / "out"
    _check_refused(capsys, _run(big, out), out, "MiB")


def test_bad_file_as_a_process_has_no_traceback(good_csv: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text(_csv_case("time_backwards", good_csv.read_text()))
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "stewart_twin.cli", "run", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not out.exists()


def test_the_good_file_runs(good_csv: Path, tmp_path: Path, capsys) -> None:
    """The base file of the cases above is valid, so each case fails for its own defect."""
    out = tmp_path / "out"
    assert _run(good_csv, out) == 0
    assert (out / "timeseries.csv").is_file()
