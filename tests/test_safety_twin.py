"""Adversarial cues through both washouts, the safety layer and the MuJoCo twin.

The invariants checked are the product's safety promise: the *measured* leg lengths never leave
the rod stroke, the commanded leg velocity never exceeds the servo slew limit, the actuator
forces stay inside their force range, and no exception escapes. The default suite runs a few
short hypothesis examples; ``-m slow`` runs many long ones.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.core.limits import TABLE4
from stewart_twin.cues.base import CueSample
from stewart_twin.loop import SATURATION_FRACTION
from stewart_twin.platform.dynamics import leg_force_map
from stewart_twin.platform.kinematics import GEOMETRY, lengths_and_jacobian
from stewart_twin.platform.safety import SafetyLayer, SafetyParams
from stewart_twin.washout.base import PoseCommand
from tests.cue_strategies import F_MAX_MPS2, cue_segments

twin_mod = pytest.importorskip("stewart_twin.platform.twin")
classical_mod = pytest.importorskip("stewart_twin.washout.classical")
mpc_mod = pytest.importorskip("stewart_twin.washout.mpc")

DT = 0.01
G = GRAVITY_MPS2
F_MAX = F_MAX_MPS2
SAT_FRACTION = SATURATION_FRACTION  # what metrics.json counts as saturated
SAT_MAX_SHARE = 0.02  # tolerated share of saturated samples under attack
WASHOUTS = {
    "classical": lambda: classical_mod.ClassicalWashout(dt_s=DT),
    "mpc": lambda: mpc_mod.MPCWashout(dt_s=DT),
}


@pytest.fixture(scope="module")
def twin():
    return twin_mod.StewartTwin()


def fly(samples, washout, layer: SafetyLayer, twin=None):
    """Step-mode loop: screen -> washout -> safety -> (twin). Returns recorded arrays."""
    layer.reset()
    washout.reset(CueSample(0.0, np.array([0.0, 0.0, -G]), np.zeros(3)))
    n_sub = 0 if twin is None else int(round(DT / twin.dt_s))
    if twin is not None:
        twin.reset()
    rec = {k: [] for k in ("cmd_len", "cmd_vel", "pose", "raw", "meas_len", "force")}
    for s in samples:
        cmd = washout.step(s) if layer.check_cue(s) else None
        rec["raw"].append(np.full(6, np.nan) if cmd is None else np.asarray(cmd.pose, float))
        out = layer.step(cmd)
        rec["cmd_len"].append(out.lengths_m)
        rec["cmd_vel"].append(out.vel_mps)
        rec["pose"].append(out.pose)
        if twin is not None:
            twin.set_leg_commands(out.lengths_m, out.vel_mps)
            r = twin.step(n_sub)
            rec["meas_len"].append(r.leg_lengths_m)
            rec["force"].append(r.actuator_force_n)
    return {k: np.array(v) for k, v in rec.items()}


def check(rec, layer: SafetyLayer, twin=None) -> None:
    p = layer.params
    assert np.all(np.isfinite(rec["cmd_len"])) and np.all(np.isfinite(rec["pose"]))
    assert rec["cmd_len"].min() >= layer.leg_min_m - 1e-12
    assert rec["cmd_len"].max() <= layer.leg_max_m + 1e-12
    assert np.abs(rec["cmd_vel"]).max() <= p.leg_vel_max_mps * (1 + 1e-9)
    acc = np.abs(np.diff(np.vstack([np.zeros(6), rec["cmd_vel"]]), axis=0)).max() / DT
    assert acc <= p.leg_acc_max_mps2 * (1 + 1e-9) + 1e-7
    assert layer.counters["rod_clip"] == 0
    if twin is not None:
        assert np.abs(rec["cmd_vel"]).max() <= twin.slew_limit_mps.min() + 1e-9
        meas = rec["meas_len"]
        assert meas.min() >= GEOMETRY.rod_min_m and meas.max() <= GEOMETRY.rod_max_m
        # MuJoCo clamps actuator forces to forcerange, so this guards the model (forcerange
        # present and honoured); saturation itself is physical here: Table 4's surge
        # acceleration alone needs ~20 kN per leg on top of the ~3.8 kN static load.
        f = rec["force"]
        assert np.all(np.isfinite(f))
        assert np.all(f >= twin.force_range_n[:, 0]) and np.all(f <= twin.force_range_n[:, 1])
        # "within forcerange" is trivially true (MuJoCo clamps), so also bound how often an
        # actuator sits at its limit (saturated: the servo cannot follow its command). Measured
        # on 300 random short attacks each: with its leg-force rows the MPC 0 samples of 37556;
        # without them 12 samples in 6 attacks, one of them over this bound (a corner, below).
        assert _saturated(rec, twin) <= SAT_MAX_SHARE * len(f) + 3


# ------------------------------------------------------------------------------ cue strategies


def _segments():
    return cue_segments(F_MAX, step_max_n=150, sine_max_n=200, bad=True)


def expand(segments, hold_s: float = 0.0):
    """Cue samples (step mode, may contain bad samples) from segment descriptions."""
    out: list[CueSample] = []
    one_g = np.array([0.0, 0.0, -G])

    def add(f, w, bad_time=False):
        t = len(out) * DT
        if bad_time:
            t = max(0.0, t - 0.5)
        f = np.asarray(f, float)
        if np.all(np.isfinite(f)):
            f = np.clip(f, -F_MAX, F_MAX)
        out.append(CueSample(t, f, np.asarray(w, float)))

    for kind, arg, n in segments:
        for k in range(n):
            if kind == "step":
                add(one_g + arg[0], arg[1])
            elif kind == "spike":
                add(one_g + np.array(arg[0]), arg[1])
            elif kind == "sine":
                f, af, aw = arg
                s = math.sin(2 * math.pi * f * k * DT)
                add(one_g + s * np.array(af), s * np.array(aw))
            else:
                bad = {"nan": np.nan, "inf": np.inf, "huge": 1e6}.get(arg, 0.0)
                add(one_g + bad, np.zeros(3), bad_time=arg == "back")
    for _ in range(int(hold_s / DT)):  # sustained input at the end
        add(out[-1].f_mps2 if np.all(np.isfinite(out[-1].f_mps2)) else one_g, np.zeros(3))
    return out


# ------------------------------------------------------------------------------ tests


@pytest.mark.parametrize("name", sorted(WASHOUTS))
@settings(
    max_examples=3,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(st.lists(_segments(), min_size=1, max_size=4))
def test_twin_stays_inside_limits_on_adversarial_cues(twin, name, segments):
    layer = SafetyLayer(dt_s=DT)
    rec = fly(expand(segments), WASHOUTS[name](), layer, twin)
    check(rec, layer, twin)


# A sustained sway cue takes the MPC's plan to a sway / heave / roll corner where holding the cab
# alone takes 10-12 kN per leg; without the leg-force rows the reversal that follows needs more
# than the actuators' 30 kN (6 of its 105 samples).
CORNER_REVERSAL = [
    ("step", ([0, 0, 0], [0, 0, 0]), 5),
    ("step", ([0, -2, 0], [0, 0, 0]), 85),
    ("step", ([1, 3, 0], [0, 1, 0]), 15),
]


def _saturated(rec, twin) -> int:
    f, fr = rec["force"], twin.force_range_n
    return int(
        np.count_nonzero(
            ((f <= SAT_FRACTION * fr[:, 0]) | (f >= SAT_FRACTION * fr[:, 1])).any(axis=1)
        )
    )


def _planned_force_peak(washout) -> float:
    """Largest leg force (N) of the rigid-payload model over the washout's own commands."""
    washout.reset(CueSample(0.0, np.array([0.0, 0.0, -G]), np.zeros(3)))
    peak = 0.0
    for s in expand(CORNER_REVERSAL):
        cmd = washout.step(s)
        f_map, f_static = leg_force_map(cmd.pose, lengths_and_jacobian(cmd.pose)[1])
        peak = max(peak, float(np.abs(f_map @ cmd.acc + f_static).max()))
    return peak


def test_mpc_force_rows_keep_the_actuators_off_their_limits_after_a_corner(twin):
    params = mpc_mod.MPCParams()
    layer = SafetyLayer(dt_s=DT)
    rec = fly(expand(CORNER_REVERSAL), mpc_mod.MPCWashout(params, dt_s=DT), layer, twin)
    check(rec, layer, twin)
    assert _saturated(rec, twin) == 0
    # the commands keep the rows' bound (to the linearisation about the previous plan)
    f_max = params.leg_force_max_n
    assert _planned_force_peak(mpc_mod.MPCWashout(params, dt_s=DT)) <= f_max * (1 + 1e-3)
    # without the rows the same cue plans past the bound and reaches the actuators' limit
    free = mpc_mod.MPCParams(leg_force_max_n=None)
    assert _planned_force_peak(mpc_mod.MPCWashout(free, dt_s=DT)) > f_max * 1.02
    assert (
        _saturated(
            fly(expand(CORNER_REVERSAL), mpc_mod.MPCWashout(free, dt_s=DT), layer, twin), twin
        )
        > 3
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(WASHOUTS))
@settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(st.lists(_segments(), min_size=2, max_size=12), st.floats(0.0, 10.0))
def test_twin_stays_inside_limits_on_adversarial_cues_long(twin, name, segments, hold_s):
    layer = SafetyLayer(dt_s=DT)
    rec = fly(expand(segments, hold_s), WASHOUTS[name](), layer, twin)
    check(rec, layer, twin)


def test_twin_direct_slams_and_nan_bursts(twin):
    """Raw pose commands (no washout) slamming into every wall and NaN bursts, on the twin."""
    layer = SafetyLayer(SafetyParams(engage_ramp_s=0.0), dt_s=DT)
    z = np.zeros(6)
    cmds: list[PoseCommand | None] = []
    for axis in range(6):
        for sign in (1.0, -1.0):
            p = np.zeros(6)
            p[axis] = 3.0 * sign
            cmds += [PoseCommand(p, z, z)] * 60
    cmds += [PoseCommand(np.full(6, np.nan), z, z)] * 20 + [None] * 20
    layer.reset()
    twin.reset()
    meas, force, vel = [], [], []
    for c in cmds:
        out = layer.step(c)
        twin.set_leg_commands(out.lengths_m, out.vel_mps)
        r = twin.step(10)
        meas.append(r.leg_lengths_m)
        force.append(r.actuator_force_n)
        vel.append(out.vel_mps)
    meas, force = np.array(meas), np.array(force)
    assert meas.min() >= GEOMETRY.rod_min_m and meas.max() <= GEOMETRY.rod_max_m
    assert np.all(np.abs(force) <= twin.force_range_n[:, 1])
    assert np.abs(np.array(vel)).max() <= twin.slew_limit_mps.min() + 1e-9
    assert layer.counters["rod_brake"] >= 1 and layer.counters["nonfinite_cmd"] == 1


def _loop_and_climb(loop: bool = True) -> list[CueSample]:
    """An inside loop (pitch through +-90 and 180 deg) then a vertical climb held at 90 deg."""
    out: list[CueSample] = []
    if not loop:
        out += [CueSample(k * DT, np.array([0.0, 0.0, -G]), np.zeros(3)) for k in range(50)]
    v_mps, q = 30.0, 1.2  # loop: pitch rate 1.2 rad/s (~5.2 s), about 4.7 g at the bottom
    theta = 0.0
    for _ in range(int(2 * math.pi / q / DT) if loop else 0):
        f = np.array([G * math.sin(theta), 0.0, -G * math.cos(theta) - v_mps * q])
        out.append(CueSample(len(out) * DT, f, np.array([0.0, q, 0.0])))
        theta += q * DT
    # pull up into the vertical (q 1 rad/s for pi/2), hold 1 s, push over
    theta = 0.0
    for phase_q, dur in ((1.0, math.pi / 2), (0.0, 1.0), (-1.0, math.pi / 2)):
        for _ in range(int(dur / DT)):
            f = np.array([G * math.sin(theta), 0.0, -G * math.cos(theta) - v_mps * phase_q])
            out.append(CueSample(len(out) * DT, f, np.array([0.0, phase_q, 0.0])))
            theta += phase_q * DT
    return out


@pytest.mark.parametrize(
    "name,loop",
    [
        ("classical", True),
        ("mpc", False),
        pytest.param("mpc", True, marks=pytest.mark.slow),  # MPC solves slowly in the loop
    ],
)
def test_loop_and_vertical_climb_no_nan_no_violation(name, loop):
    """Attitude singularities (pitch through +-90 deg): the washout gives finite commands and
    the layer's output obeys every limit."""
    layer = SafetyLayer(dt_s=DT)
    samples = _loop_and_climb(loop)
    rec = fly(samples, WASHOUTS[name](), layer)
    assert np.all(np.isfinite(rec["raw"])), "washout produced non-finite commands"
    assert layer.counters["nonfinite_cmd"] == 0 and layer.counters["bad_cue"] == 0
    check(rec, layer)
    v = np.diff(rec["pose"], axis=0) / DT
    assert np.all(np.abs(v) <= TABLE4.vel_max * 1.1)
