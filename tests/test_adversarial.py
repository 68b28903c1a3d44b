"""Attacks on the whole closed loop (:func:`stewart_twin.loop.run_closed_loop`, MuJoCo twin).

* Solver fault injection into the MPC's QP backend (H4's ``backend=`` hook): failures,
  infeasibility, NaN and absurd "optimal" solutions, exceptions and deterministic time-budget
  overruns on chosen steps.
* A washout wrapper that raises, returns ``None``, NaN or absurd poses on chosen steps (the
  pipeline's own containment, for any washout).
* Hypothesis cue sequences (steps, 10 g / 400 deg/s spikes, 0.01-20 Hz sines, sustained input)
  through both washouts in the full batch pipeline.
* Attitude singularities: an inside loop and a vertical climb (pitch through +-90 deg).

Invariants every time: no exception, measured legs inside the rod stroke (1 kHz commanded
set-points inside too), commanded leg speed inside the servo slew limit, finite head signals,
the platform parked at the end; fallbacks counted in ``metrics.json``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stewart_twin import loop as pipeline
from stewart_twin import registry
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues
from stewart_twin.platform.kinematics import GEOMETRY
from stewart_twin.washout.base import PoseCommand
from tests.cue_strategies import F_MAX_MPS2, W_MAX_RAD_S, cue_segments

twin_mod = pytest.importorskip("stewart_twin.platform.twin")
mpc_mod = pytest.importorskip("stewart_twin.washout.mpc")
qp_mod = pytest.importorskip("stewart_twin.washout.qp")

DT = 0.01
G = GRAVITY_MPS2
F_MAX = F_MAX_MPS2
W_MAX = W_MAX_RAD_S
SLEW = 1.0  # the safety layer's leg speed limit (m/s), equal to the twin's slew limit


@pytest.fixture(scope="module")
def twin():
    return twin_mod.StewartTwin()


def pulse_cues(n: int = 300, name: str = "pulse") -> AircraftCues:
    """A surge pulse, a heave bump and a pitch-rate sine: enough motion for a plan to matter."""
    t = np.arange(n) * DT
    f = np.tile([0.0, 0.0, -G], (n, 1))
    f[:, 0] += 3.0 * np.exp(-(((t - 1.0) / 0.4) ** 2))
    f[:, 2] += 2.0 * np.sin(2 * np.pi * 0.7 * t)
    w = np.zeros((n, 3))
    w[:, 1] = 0.3 * np.sin(2 * np.pi * 0.5 * t)
    return AircraftCues(name, t, f, w)


def assert_safe(res: pipeline.RunResult, twin=None) -> None:
    """The safety promise, checked on a finished run."""
    m = res.metrics
    lo, hi = GEOMETRY.rod_min_m, GEOMETRY.rod_max_m
    assert m["legs"]["violations_measured"] == 0 and m["legs"]["violations_cmd"] == 0
    assert res.leg_m.min() >= lo and res.leg_m.max() <= hi
    assert m["legs"]["measured_min_m"] >= lo and m["legs"]["measured_max_m"] <= hi
    assert np.all(np.isfinite(res.leg_cmd_m)) and np.all(np.isfinite(res.sim))
    v = np.diff(np.vstack([res.leg_cmd_m[:1], res.leg_cmd_m]), axis=0) / DT
    assert np.abs(v).max() <= SLEW * (1 + 1e-9)
    assert m["safety"]["rod_clip"] == 0
    assert m["park"]["parked"], m["park"]
    if twin is not None:
        f = res.actuator_force_n
        assert np.all(f >= twin.force_range_n[:, 0]) and np.all(f <= twin.force_range_n[:, 1])


# ------------------------------------------------------------------------------ solver faults


class FaultyBackend:
    """Wraps a real QP backend; on chosen solve calls returns a fault instead.

    ``faults`` maps the index of a ``solve`` call (0 = the warm-up solve at reset) to one of
    ``failed``, ``infeasible``, ``nan``, ``huge`` (an "optimal" 1e12 solution), ``raise`` or
    ``overrun`` (the real solution, reported as taking 10 s: a deterministic overrun).
    """

    def __init__(self, inner, faults: dict[int, str]) -> None:
        self.inner = inner
        self.faults = faults
        self.calls = 0
        self.injected: dict[str, int] = {}

    def __getattr__(self, name):  # name, row_transform, ... of the real backend
        return getattr(self.inner, name)

    def reset(self) -> None:
        self.inner.reset()

    def solve(self, h, f, *args, **kwargs):
        k = self.calls
        self.calls += 1
        kind = self.faults.get(k)
        if kind is None:
            return self.inner.solve(h, f, *args, **kwargs)
        self.injected[kind] = self.injected.get(kind, 0) + 1
        n = h.shape[0]
        if kind == "raise":
            raise RuntimeError("injected solver crash")
        if kind in ("failed", "infeasible"):
            return qp_mod.QPResult(None, kind, 7, 1e-4)
        if kind == "nan":
            return qp_mod.QPResult(np.full(n, np.nan), "optimal", 3, 1e-4)
        if kind == "huge":
            return qp_mod.QPResult(np.full(n, 1e12), "optimal", 3, 1e-4)
        if kind == "overrun":
            res = self.inner.solve(h, f, *args, **kwargs)
            if res.status != "optimal":  # the real solve failed: the MPC counts that first
                self.injected[kind] -= 1
                self.injected["overrun_on_failed"] = self.injected.get("overrun_on_failed", 0) + 1
            return replace(res, solve_time_s=10.0)
        raise AssertionError(kind)


FAULT_PLAN: dict[int, str] = {
    **dict.fromkeys(range(40, 46), "failed"),
    **dict.fromkeys(range(60, 63), "infeasible"),
    **dict.fromkeys((80, 81, 150), "nan"),
    **dict.fromkeys(range(100, 104), "huge"),
    **dict.fromkeys((120, 121), "raise"),
    **dict.fromkeys(range(170, 230), "overrun"),  # 60 in a row: shifted plan, then brake
}


def test_mpc_solver_faults_in_the_full_loop_are_contained_and_counted(twin) -> None:
    # the fallback chain itself: no soft QP re-plans the injected "infeasible" solves
    # (only the injected 10 s solves overrun)
    params = mpc_mod.MPCParams(time_budget_s=0.5, soft_price=None)
    backend = FaultyBackend(qp_mod.make_backend(params.solver), FAULT_PLAN)
    wo = mpc_mod.MPCWashout(params, dt_s=DT, backend=backend)
    res = pipeline.run_closed_loop(pulse_cues(), wo, twin=twin, washout_name="mpc-faulty")
    assert_safe(res, twin)
    solver = res.metrics["solver"]
    by = solver["fallbacks_by_kind"]
    inj = backend.injected
    # every injected fault is counted (a NaN "optimal" answer as a failure); the real solver
    # may add genuine ones after the sabotage (e.g. the accepted absurd plan leaves a state the
    # next QP cannot satisfy)
    assert by["failed"] >= inj["failed"] + inj["nan"]
    assert by["infeasible"] >= inj["infeasible"]
    assert by["error"] == inj["raise"]
    assert by["overrun"] == inj["overrun"] >= 30  # late solves that were otherwise accepted
    causes = sum(by[k] for k in ("failed", "infeasible", "overrun", "error"))
    # every failed step took exactly one action, and the long overrun ended in braking
    assert solver["fallbacks"] == by["shifted"] + by["brake"] == causes
    assert by["brake"] >= 60 - wo.params.max_shift_steps
    assert by["shifted"] >= 1
    assert "washout_exception" not in res.metrics["safety"]  # the MPC contained its faults
    assert np.all(np.isfinite(res.command))
    assert solver["deterministic"] is False and solver["time_budget_s"] == 0.5


def test_injected_infeasible_solves_are_replanned_by_the_soft_qp(twin) -> None:
    plan = {k: "infeasible" for k in range(40, 60)}
    backend = FaultyBackend(qp_mod.make_backend("daqp"), plan)
    wo = mpc_mod.MPCWashout(mpc_mod.MPCParams(), dt_s=DT, backend=backend)
    res = pipeline.run_closed_loop(pulse_cues(), wo, twin=twin, washout_name="mpc-infeasible")
    assert_safe(res, twin)
    solver = res.metrics["solver"]
    assert backend.injected["infeasible"] == 20
    # every injected infeasible step got a planned (soft) solution, none a shifted plan or brake
    assert solver["soft_solves"] >= 20
    assert solver["fallbacks"] == 0
    assert solver["fallbacks_by_kind"]["infeasible"] == 0


def test_mpc_without_faults_has_no_fallbacks(twin) -> None:
    """Control for the test above: the same run, the real backend, no fallback at all."""
    res = pipeline.run_closed_loop(pulse_cues(), "mpc", twin=twin)
    assert_safe(res, twin)
    assert res.metrics["solver"]["fallbacks"] == 0
    assert res.metrics["solver"]["deterministic"] is True


class FlakyWashout:
    """Any washout, sabotaged on chosen steps (raises, returns None, NaN or absurd poses)."""

    def __init__(self, inner, faults: dict[int, str]) -> None:
        self.inner, self.faults, self.k = inner, faults, 0
        self.dt_s = inner.dt_s

    def reset(self, first) -> None:
        self.k = 0
        self.inner.reset(first)

    def step(self, sample) -> PoseCommand | None:
        cmd = self.inner.step(sample)
        kind = self.faults.get(self.k)
        self.k += 1
        z = np.zeros(6)
        if kind == "raise":
            raise RuntimeError("injected washout crash")
        if kind == "none":
            return None
        if kind == "nan":
            return PoseCommand(np.full(6, np.nan), z, z)
        if kind == "huge":
            return PoseCommand(np.full(6, 1e9), np.full(6, 1e9), np.full(6, 1e9))
        return cmd


@pytest.mark.parametrize("name", ["classical", "mpc"])
def test_sabotaged_washout_is_contained_by_the_pipeline(twin, name: str) -> None:
    faults = {
        **dict.fromkeys(range(50, 55), "raise"),
        **dict.fromkeys(range(90, 92), "none"),
        **dict.fromkeys(range(130, 140), "nan"),
        **dict.fromkeys(range(180, 200), "huge"),
    }
    cues = pulse_cues()
    wo = FlakyWashout(registry.make_washout(name, cues), faults)
    res = pipeline.run_closed_loop(cues, wo, twin=twin, washout_name=f"{name}-flaky")
    assert_safe(res, twin)
    s = res.metrics["safety"]
    assert s["washout_exception"] == 5
    assert s["none_cmd"] == 2  # the raising steps (one episode) and the None steps
    assert s["nonfinite_cmd"] == 1 and s["pose_pos_limit"] >= 1
    steps = res.metrics["safety_steps_active"]
    assert steps["none_cmd"] == 5 + 2 and steps["nonfinite_cmd"] == 10
    assert np.all(np.isnan(res.command[50:55])) and np.all(np.isfinite(res.command[:50]))
    # every intervention that happened is an event for the rerun log, at its onset
    kinds = {k for _, k in res.safety_events}
    assert {"washout_exception", "none_cmd", "nonfinite_cmd", "pose_pos_limit", "park"} <= kinds
    happened = {k for k, v in s.items() if v}
    assert happened <= kinds
    assert [t for t, k in res.safety_events if k == "washout_exception"] == [0.5]


# ------------------------------------------------------------------------------ random cues


def _segment():
    # spikes stop 1 g short of the 10 g screening, so the batch cues stay valid
    return cue_segments(F_MAX - G, step_max_n=100, sine_max_n=150)


def segment_cues(segments, hold_s: float = 0.0, name: str = "random") -> AircraftCues:
    """Batch cues (finite, inside the 10 g / 720 deg/s screening) from segment descriptions."""
    f_rows, w_rows = [np.array([0.0, 0.0, -G])], [np.zeros(3)]
    one_g = np.array([0.0, 0.0, -G])
    for kind, arg, n in segments:
        for k in range(n):
            if kind == "step":
                f, w = one_g + np.array(arg[0]), np.array(arg[1])
            elif kind == "spike":
                f, w = one_g + np.array(arg[0]), np.array(arg[1])
            else:
                fr, af, aw = arg
                s = math.sin(2 * math.pi * fr * k * DT)
                f, w = one_g + s * np.array(af), s * np.array(aw)
            f_rows.append(np.clip(f, -F_MAX, F_MAX))
            w_rows.append(w)
    for _ in range(int(round(hold_s / DT))):  # sustained: the last input held
        f_rows.append(f_rows[-1])
        w_rows.append(w_rows[-1])
    n = len(f_rows)
    return AircraftCues(name, np.arange(n) * DT, np.array(f_rows), np.array(w_rows))


SAT_LIMIT_FRACTION = 0.02
"""Largest fraction of samples with a saturated actuator tolerated under attack (measured: 0
for the classical washout, a few samples in a few MPC runs; the legs stay inside the rods)."""


def _check_random(res: pipeline.RunResult, twin) -> None:
    assert_safe(res, twin)
    n = res.leg_m.shape[0] + int(round(res.metrics["park"]["duration_s"] / DT))
    assert res.metrics["safety"]["actuator_saturation"] <= SAT_LIMIT_FRACTION * n


@pytest.mark.parametrize("name", ["classical", "mpc"])
@settings(
    max_examples=2,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(segments=st.lists(_segment(), min_size=1, max_size=3))
def test_random_cues_in_the_full_loop_stay_inside_limits(twin, name: str, segments) -> None:
    cues = segment_cues(segments)
    _check_random(pipeline.run_closed_loop(cues, name, twin=twin), twin)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["classical", "mpc"])
@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(segments=st.lists(_segment(), min_size=2, max_size=10), hold_s=st.floats(0.0, 20.0))
def test_random_cues_in_the_full_loop_stay_inside_limits_long(
    twin, name: str, segments, hold_s: float
) -> None:
    cues = segment_cues(segments, hold_s)
    _check_random(pipeline.run_closed_loop(cues, name, twin=twin), twin)


def test_worst_case_spike_train_both_washouts(twin) -> None:
    """Deterministic worst case: alternating +-10 g / +-400 deg/s spikes on every axis."""
    segs = []
    for s in (1.0, -1.0, 1.0, -1.0):
        segs.append(("spike", ([s * (F_MAX - G)] * 3, [s * W_MAX] * 3), 3))
        segs.append(("step", ([0.0] * 3, [0.0] * 3), 20))
    cues = segment_cues(segs, hold_s=0.3, name="spikes")
    for name in ("classical", "mpc"):
        _check_random(pipeline.run_closed_loop(cues, name, twin=twin), twin)


# ------------------------------------------------------------------------------ singularities


def loop_and_climb_cues(loop: bool = True) -> AircraftCues:
    """Level flight, an inside loop (pitch through +90, 180, 270 deg) or a vertical climb
    (pull up to +90 deg, hold it 1 s, push back over), then level flight again.

    Specific force in body axes of an aircraft at speed ``v`` pitching at ``q``:
    ``(g sin(theta), 0, -g cos(theta) - v q)``; body rate ``(0, q, 0)``.
    """
    v_mps = 30.0
    phases = [(0.0, 0.5)]
    phases += [(1.2, 2 * math.pi / 1.2)] if loop else [(1.0, math.pi / 2), (0.0, 1.0)]
    phases += [] if loop else [(-1.0, math.pi / 2)]
    phases += [(0.0, 0.5)]
    f_rows, w_rows, theta = [], [], 0.0
    for q, dur in phases:
        for _ in range(int(round(dur / DT))):
            f_rows.append([G * math.sin(theta), 0.0, -G * math.cos(theta) - v_mps * q])
            w_rows.append([0.0, q, 0.0])
            theta += q * DT
    n = len(f_rows)
    return AircraftCues(
        "loop" if loop else "climb", np.arange(n) * DT, np.array(f_rows), np.array(w_rows)
    )


def _check_singularity(res: pipeline.RunResult, twin) -> None:
    assert_safe(res, twin)
    assert np.all(np.isfinite(res.command)), "washout produced non-finite commands"
    assert np.all(np.isfinite(res.perceived))
    s = res.metrics["safety"]
    assert s["nonfinite_cmd"] == 0 and s["none_cmd"] == 0 and s["leg_backstop"] == 0
    assert "washout_exception" not in s
    # no spike: the measured head rate stays bounded by the cue's own rates plus margin
    assert np.abs(res.sim[:, 3:]).max() < 1.5 * max(1.2, np.abs(res.aircraft[:, 3:]).max())


@pytest.mark.parametrize(
    "name,loop",
    [
        ("classical", True),
        ("classical", False),
        ("mpc", False),
        pytest.param("mpc", True, marks=pytest.mark.slow),
    ],
)
def test_loop_and_vertical_climb_in_the_full_loop(twin, name: str, loop: bool) -> None:
    cues = loop_and_climb_cues(loop)
    _check_singularity(pipeline.run_closed_loop(cues, name, twin=twin), twin)
