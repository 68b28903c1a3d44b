"""Same inputs, bit-identical outputs: twice in one process, in two processes, for BOTH washouts,
and independent of how long the MPC's solves take (no wall-clock budget in batch runs)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stewart_twin import loop as pipeline
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.csv_source import write_cues_csv
from stewart_twin.viz import outputs
from tests.paths import REPO_ROOT

DT = 0.01
WASHOUTS = ["classical", "mpc"]
TIMING_KEYS = {"wall_s", "realtime_factor"}


def cues(n: int = 151) -> AircraftCues:
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -GRAVITY_MPS2], (n, 1))
    f[:, 0] += 2.0 * np.exp(-(((t - 0.6) / 0.25) ** 2))
    f[:, 1] += 1.0 * np.sin(2 * np.pi * 1.3 * t)
    w = np.zeros((n, 3))
    w[:, 2] = 0.2 * np.sin(2 * np.pi * 0.8 * t)
    return AircraftCues("det", t, f, w)


def _strip_timing(m: dict) -> dict:
    m = {k: v for k, v in m.items() if k not in TIMING_KEYS}
    if m.get("solver"):
        m["solver"] = {k: v for k, v in m["solver"].items() if not k.endswith("_ms")}
    return m


@pytest.mark.parametrize("name", WASHOUTS)
def test_same_run_twice_in_one_process_is_bit_identical(name: str) -> None:
    a = pipeline.run_closed_loop(cues(), name)
    b = pipeline.run_closed_loop(cues(), name)
    assert outputs.timeseries_csv(a) == outputs.timeseries_csv(b)
    assert _strip_timing(a.metrics) == _strip_timing(b.metrics)
    assert a.safety_events == b.safety_events


class _SlowClock:
    """Wraps the MPC's backend and reports absurd, varying solve times (a loaded machine)."""

    def __init__(self, inner) -> None:
        self.inner, self.k = inner, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def reset(self) -> None:
        self.inner.reset()

    def solve(self, *args, **kwargs):
        self.k += 1
        res = self.inner.solve(*args, **kwargs)
        return replace(res, solve_time_s=0.5 * (self.k % 7))


def test_mpc_result_does_not_depend_on_solve_time() -> None:
    """The batch MPC has no wall-clock budget (``time_budget_s=None``), so a machine that
    solves slowly produces the very same run; the metrics say so (``deterministic``)."""
    from stewart_twin.washout.mpc import MPCParams, MPCWashout
    from stewart_twin.washout.qp import make_backend

    assert MPCParams().time_budget_s is None
    ref = pipeline.run_closed_loop(cues(), "mpc")
    assert ref.metrics["solver"]["deterministic"] is True
    slow = MPCWashout(dt_s=DT, backend=_SlowClock(make_backend(MPCParams().solver)))
    res = pipeline.run_closed_loop(cues(), slow, washout_name="mpc")
    assert outputs.timeseries_csv(res) == outputs.timeseries_csv(ref)
    assert res.metrics["solver"]["fallbacks"] == 0


def test_a_wall_clock_budget_is_flagged_non_deterministic() -> None:
    from stewart_twin.washout.mpc import MPCParams, MPCWashout

    wo = MPCWashout(MPCParams(time_budget_s=0.005), dt_s=DT)
    res = pipeline.run_closed_loop(cues(51), wo, washout_name="mpc-rt")
    assert res.metrics["solver"]["deterministic"] is False
    assert res.metrics["solver"]["time_budget_s"] == 0.005


@pytest.mark.parametrize("name", WASHOUTS)
def test_two_processes_write_bit_identical_outputs(name: str, tmp_path: Path) -> None:
    src = tmp_path / "det.csv"
    write_cues_csv(cues(), src)
    texts = []
    for i in range(2):
        out = tmp_path / f"p{i}"
        proc = subprocess.run(
            [sys.executable, "-m", "stewart_twin.cli", "run", str(src), "--washout", name,
             "--out", str(out), "--no-rrd", "--no-png", "--quiet"],
            capture_output=True, text=True, cwd=REPO_ROOT, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        metrics = json.loads((out / "metrics.json").read_text())
        texts.append(((out / "timeseries.csv").read_bytes(), _strip_timing(metrics)))
    assert texts[0][0] == texts[1][0]
    assert texts[0][1] == texts[1][1]
