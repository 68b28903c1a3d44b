"""The live loop: newest UDP cue -> washout -> safety layer -> legs -> twin, paced by the clock.

One tick per washout period (100 Hz), scheduled on ``time.perf_counter()``:

1. drain the receiver (:class:`~stewart_twin.live.receiver.Receiver`), the newest valid packet
   wins, and hold it on the washout grid (zero-order hold: sample ``k`` at ``t = k dt`` is the
   newest cue at that tick; the washout always sees uniform time, whatever the source's);
2. one closed-loop period through the *same* stepper as the batch loop
   (:meth:`stewart_twin.loop.ClosedLoop.step`: washout, leg stage with the safety layer, the
   MuJoCo twin at 1 kHz), the leg command going out (:class:`~stewart_twin.live.sender.LegSender`)
   from its ``on_legs`` hook, before the twin steps; the tick goes into a
   :class:`~stewart_twin.loop.TickLog`.

Input faults. The first valid packet starts the run (``t = 0``). While packets are fresher than
``stale_s`` the newest one is held; beyond that the input is *stale*: the washout is not stepped
and the safety layer gets no command, so it holds the last target and washes it back to park at
sub-threshold rates (its fault path). When packets return, the washout is reset to the new cue
(re-synchronised, not integrated across the gap) and the safety layer ramps its authority back
in over ``engage_ramp_s``. A source restart (time jumping back) is re-synchronised by the
receiver. Malformed packets are counted and ignored.

Stop (``duration_s``, or the ``stop`` event set by SIGINT / SIGTERM in the CLI): the safety
layer parks the platform (the batch loop's park tail, paced to the clock and sent), then the
result is assembled exactly like a batch run (:func:`stewart_twin.loop.assemble_result`), with
``metrics["live"]`` (:func:`live_metrics`).

Timing figures (all in ms in the metrics):

* ``packet_to_leg``: from the tick that read a new packet off the socket to its leg command
  (decode, washout, safety layer, IK), ticks with a new packet only;
* ``input_age``: from the kernel receive time of the cue in use to the leg command, every
  engaged tick (includes the wait for the next tick, up to one period, and holds);
* ``tick_compute``: whole tick (drain, washout, safety, send, twin step);
* ``deadline_misses``: ticks whose work ended after the end of their period (the next tick
  then starts late); ``late_start``: tick start behind schedule (p99, max);
  ``mpc_overruns``: MPC solves beyond the wall-clock budget (fallbacks, counted by the MPC).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.core.errors import UserError
from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues import AircraftCues, CueSample
from stewart_twin.live.receiver import Received, Receiver
from stewart_twin.live.sender import FLAG_ENGAGED, FLAG_PARKING, LegSender
from stewart_twin.loop import (
    ClosedLoop,
    LegCommand,
    LegStage,
    LoopConfig,
    RunResult,
    TickLog,
    assemble_result,
)
from stewart_twin.platform.safety import SafetyLayer, SafetyParams
from stewart_twin.registry import DEFAULT_WASHOUT_DT_S, make_washout
from stewart_twin.washout.base import Washout

F64 = NDArray[np.float64]

__all__ = ["LIVE_WASHOUTS", "LiveConfig", "LiveResult", "STATES", "make_live_washout", "run_live"]

LIVE_WASHOUTS: tuple[str, ...] = ("classical", "classical-tuned", "mpc")
"""Causal washouts that can run live (preview and offline washouts need the future)."""

STATES: tuple[str, ...] = ("engaged", "stale")
"""Per-tick input state codes (index = code in :attr:`LiveResult.state`)."""
ENGAGED, STALE = 0, 1


@dataclass(frozen=True)
class LiveConfig:
    """Settings of a live run.

    Attributes
    ----------
    washout : str
        One of :data:`LIVE_WASHOUTS`.
    dt_s : float
        Washout period (s).
    duration_s : float or None
        Stop after this long from the first packet (s); ``None``: until ``stop``.
    stale_s : float
        No valid packet for this long (s) -> stale: hold, wash out to park.
    wait_s : float or None
        Longest wait for the first packet (s); ``None``: until ``stop``.
    mpc_budget_s : float
        Wall-clock budget of one MPC solve (s); longer solves fall back (counted).
    safety : SafetyParams
        Safety-layer settings (``park_ramp_s`` sets the shortest wash-out to park).
    park_max_s : float
        Longest end-of-run park tail (s).
    """

    washout: str = "classical"
    dt_s: float = DEFAULT_WASHOUT_DT_S
    duration_s: float | None = None
    stale_s: float = 0.5
    wait_s: float | None = None
    mpc_budget_s: float = 0.004
    safety: SafetyParams = field(default_factory=SafetyParams)
    park_max_s: float = 60.0

    def __post_init__(self) -> None:
        if self.washout not in LIVE_WASHOUTS:
            raise UserError(f"--washout {self.washout!r}; allowed live: {', '.join(LIVE_WASHOUTS)}")
        for name, lo, hi in (("stale_s", 0.01, 600.0), ("mpc_budget_s", 1e-4, self.dt_s)):
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):
                raise UserError(f"live {name} = {v!r}; allowed: [{lo:g}, {hi:g}] s")
        for name in ("duration_s", "wait_s"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and 0.0 < v <= 86_400.0):
                raise UserError(f"live {name} = {v!r}; allowed: (0, 86400] s")


@dataclass(frozen=True)
class LiveResult:
    """A finished live run.

    Attributes
    ----------
    run : RunResult
        The closed-loop result (same contract as a batch run; ``metrics["live"]`` added).
    state : ndarray (N,) of int
        Input state per tick (:data:`STATES`).
    packet_seq : ndarray (N,) of int
        Receiver sequence number of the cue used (-1 when stale).
    arrival_ns : ndarray (N,) of int
        Kernel receive time of that packet (CLOCK_REALTIME ns; 0 when stale).
    safety_gain : ndarray (N,)
        The safety layer's engage / park gain after each tick (0 parked, 1 engaged).
    """

    run: RunResult
    state: NDArray[np.int64]
    packet_seq: NDArray[np.int64]
    arrival_ns: NDArray[np.int64]
    safety_gain: F64

    @property
    def live(self) -> dict[str, Any]:
        """``metrics["live"]``."""
        return self.run.metrics["live"]


def make_live_washout(name: str, dt_s: float, mpc_budget_s: float) -> Washout:
    """A causal washout by name; the MPC with a wall-clock solve budget.

    Raises
    ------
    UserError
        A name outside :data:`LIVE_WASHOUTS` (or one that is not installed).
    """
    if name not in LIVE_WASHOUTS:
        raise UserError(f"--washout {name!r}; allowed live: {', '.join(LIVE_WASHOUTS)}")
    # the causal factories do not read the cue record; give them a minimal rest record
    rest = AircraftCues(
        "live",
        np.array([0.0, dt_s]),
        np.tile([0.0, 0.0, -GRAVITY_MPS2], (2, 1)),
        np.zeros((2, 3)),
    )
    params = {"time_budget_s": mpc_budget_s} if name == "mpc" else {}
    return make_washout(name, rest, dt_s, **params)


def _warm_up(loop: ClosedLoop) -> None:
    """Two periods of ``loop`` at rest before real time starts (the first packet's reset then
    starts the run afresh: twin, safety layer, washout and their counters).

    The first call of each compiled per-tick kernel in a process loads it from numba's cache,
    or compiles it on a fresh install (seconds); done here, that happens before the first
    packet is waited for, not inside the first live ticks.
    """
    f_rest, w_rest = np.array([0.0, 0.0, -GRAVITY_MPS2]), np.zeros(3)
    loop.reset(CueSample(0.0, f_rest, w_rest))
    loop.step(CueSample(loop.dt_s, f_rest, w_rest))
    loop.step(None)


def _percentiles_ms(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"p50": None, "p99": None, "max": None, "n": 0}
    a = np.asarray(values, dtype=float) * 1e3
    return {
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "n": int(a.size),
    }


def _reset_keeping_stats(washout: Washout, sample: CueSample) -> None:
    """Reset ``washout`` to ``sample``, carrying its run statistics (``stats``) across."""
    old = getattr(washout, "stats", None)
    washout.reset(sample)
    new = getattr(washout, "stats", None)
    if old is None or new is None or old is new or not dataclasses.is_dataclass(old):
        return
    for f in dataclasses.fields(old):
        a, b = getattr(old, f.name), getattr(new, f.name, None)
        if isinstance(a, list) and isinstance(b, list):
            setattr(new, f.name, a + b)
        elif isinstance(a, dict) and isinstance(b, dict):
            setattr(new, f.name, {key: a.get(key, 0) + b.get(key, 0) for key in a | b})
        elif isinstance(a, bool) or not isinstance(a, int | float) or b is None:
            continue
        elif f.name.startswith("max_"):
            setattr(new, f.name, max(a, b))
        else:
            setattr(new, f.name, a + b)


class _Pacer:
    """Sleeps to ``t0 + k dt`` on ``perf_counter``; re-anchors after a long stall."""

    def __init__(self, dt_s: float, stop: threading.Event) -> None:
        self.dt_s = dt_s
        self.stop = stop
        self.t0 = time.perf_counter()
        self.k = 0
        self.resyncs = 0

    def target(self) -> float:
        return self.t0 + self.k * self.dt_s

    def wait(self) -> float:
        """Sleep until the next tick; returns its scheduled start (s, perf_counter)."""
        target = self.target()
        now = time.perf_counter()
        if now - target > 10.0 * self.dt_s:  # stalled far behind: do not burst to catch up
            self.t0 += now - target
            self.resyncs += 1
            target = self.target()
        while now < target:
            time.sleep(min(target - now, 0.05))
            if self.stop.is_set():
                break
            now = time.perf_counter()
        return target


def _wait_first(receiver: Receiver, wait_s: float | None, stop: threading.Event) -> Received:
    t_end = None if wait_s is None else time.perf_counter() + wait_s
    while not stop.is_set():
        got = receiver.poll()
        if got is not None:
            return got
        if t_end is not None and time.perf_counter() > t_end:
            break
        time.sleep(0.002)
    raise UserError(
        f"no valid packet on {receiver.address.url()} "
        f"({receiver.counters.received} received, {receiver.counters.malformed} malformed"
        + (f", first error: {receiver.errors[0]}" if receiver.errors else "")
        + "); nothing written"
    )


TickHook = Callable[[int, float, Any, LegCommand, F64, int], None]
"""``hook(k, t_s, reading, legs, cue(6,), state)`` after each tick (e.g. live rerun)."""


class _Outbox:
    """The loop's ``on_legs`` hook: time-stamps a tick's leg command and sends it."""

    def __init__(self, sender: LegSender | None) -> None:
        self.sender = sender
        self.t_s = 0.0
        self.flags = 0
        self.legs = LegCommand(np.zeros(6), np.zeros(6))  # the last one sent
        self.perf_s = 0.0  # perf_counter when the leg command was ready
        self.wall_ns = 0  # time_ns then

    def __call__(self, legs: LegCommand) -> None:
        self.perf_s = time.perf_counter()
        self.wall_ns = time.time_ns()
        self.legs = legs
        if self.sender is not None:
            self.sender.send(self.t_s, legs.lengths_m, legs.pose, self.flags)


def run_live(
    receiver: Receiver,
    config: LiveConfig,
    *,
    sender: LegSender | None = None,
    stop: threading.Event | None = None,
    on_tick: TickHook | None = None,
    twin: Any = None,
) -> LiveResult:
    """Run the live loop until ``config.duration_s`` or ``stop``, park, and assemble the result.

    Raises
    ------
    UserError
        No valid packet within ``config.wait_s`` (or before ``stop``).
    """
    stop = stop if stop is not None else threading.Event()
    dt = config.dt_s
    washout = make_live_washout(config.washout, dt, config.mpc_budget_s)
    loop_cfg = LoopConfig(washout_dt_s=dt, park_max_s=config.park_max_s)
    stage = LegStage(dt, safety=SafetyLayer(config.safety, dt_s=dt))
    loop = ClosedLoop(washout, loop_cfg, twin=twin, leg_stage=stage)
    safety: SafetyLayer = stage.safety  # type: ignore[assignment]
    _warm_up(loop)

    first = _wait_first(receiver, config.wait_s, stop)
    loop.reset(CueSample(0.0, first.packet.f_mps2, first.packet.omega_rad_s))
    wall0 = time.perf_counter()
    cap = int(round((config.duration_s or 60.0) / dt)) + 1
    log = TickLog(cap)
    outbox = _Outbox(sender)
    aircraft = np.zeros((cap, 6))
    state = np.zeros(cap, dtype=np.int64)
    seq = np.zeros(cap, dtype=np.int64)
    arrival = np.zeros(cap, dtype=np.int64)
    gain = np.zeros(cap)
    lat: list[float] = []
    age: list[float] = []
    compute: list[float] = []
    late: list[float] = []
    misses = 0
    reengaged = 0
    n_limit = None if config.duration_s is None else int(round(config.duration_s / dt))
    pacer = _Pacer(dt, stop)
    last_cue = np.concatenate([first.packet.f_mps2, first.packet.omega_rad_s])
    prev_state = ENGAGED
    k = 0
    while not stop.is_set() and (n_limit is None or k < n_limit):
        if k == len(state):
            grow = len(state)
            aircraft, state, seq, arrival, gain = (
                np.concatenate([a, np.zeros((grow,) + a.shape[1:], dtype=a.dtype)])
                for a in (aircraft, state, seq, arrival, gain)
            )
        target = pacer.wait()
        if stop.is_set():
            break
        t_start = time.perf_counter()
        late.append(t_start - target)
        got = receiver.poll()
        now_ns = time.time_ns()
        stale = receiver.is_stale(config.stale_s, now_ns)
        last = receiver.last
        sample: CueSample | None = None
        if not stale and last is not None:
            last_cue = np.concatenate([last.packet.f_mps2, last.packet.omega_rad_s])
            sample = CueSample(k * dt, last_cue[:3], last_cue[3:])
            if prev_state == STALE:
                _reset_keeping_stats(washout, sample)
                reengaged += 1
            state[k], seq[k], arrival[k] = ENGAGED, last.seq, last.arrival_ns
        else:
            state[k], seq[k], arrival[k] = STALE, -1, 0
        prev_state = int(state[k])
        aircraft[k] = last_cue
        outbox.t_s, outbox.flags = k * dt, FLAG_ENGAGED if sample is not None else 0
        log.append(loop.step(sample, on_legs=outbox))
        if sample is not None:
            if got is not None:
                lat.append(outbox.perf_s - got.read_s)
            age.append((outbox.wall_ns - last.arrival_ns) * 1e-9)  # type: ignore[union-attr]
        gain[k] = safety.gain
        if on_tick is not None:
            on_tick(k, k * dt, loop.reading, outbox.legs, last_cue, int(state[k]))
        t_end = time.perf_counter()
        compute.append(t_end - t_start)
        if t_end > target + dt:
            misses += 1
        k += 1
        pacer.k = k
    n = k
    if n < 2:
        raise UserError("live run ended before two ticks; nothing written")

    park_pacer = _Pacer(dt, threading.Event())
    n_tail = [0]

    def park_period(legs: LegCommand) -> None:
        park_pacer.wait()
        if sender is not None:
            sender.send((n + n_tail[0]) * dt, legs.lengths_m, legs.pose, FLAG_PARKING)
        n_tail[0] += 1
        park_pacer.k += 1

    park = loop.park(on_legs=park_period)
    result = assemble_result(
        loop,
        log,
        scenario=f"live {receiver.address.url()}",
        washout_name=config.washout,
        t_s=np.arange(n) * dt,
        f_mps2=aircraft[:n, :3].copy(),
        omega_rad_s=aircraft[:n, 3:].copy(),
        park=park,
        wall0=wall0,
    )
    live = live_metrics(
        receiver,
        config,
        latency_s=lat,
        age_s=age,
        compute_s=compute,
        late_s=late,
        deadline_misses=misses,
        ticks=n,
        reengaged=reengaged,
        stale_ticks=int(np.count_nonzero(state[:n] == STALE)),
        resyncs=pacer.resyncs,
        washout=washout,
        sender=sender,
    )
    result.metrics["live"] = live
    return LiveResult(result, state[:n].copy(), seq[:n].copy(), arrival[:n].copy(), gain[:n])


def live_metrics(
    receiver: Receiver,
    config: LiveConfig,
    *,
    latency_s: list[float],
    age_s: list[float],
    compute_s: list[float],
    late_s: list[float],
    deadline_misses: int,
    ticks: int,
    reengaged: int,
    stale_ticks: int,
    resyncs: int,
    washout: Washout,
    sender: LegSender | None,
) -> dict[str, Any]:
    """The ``metrics.json["live"]`` block (see the module docstring for the timing figures)."""
    c = receiver.counters
    stats = getattr(washout, "stats", None)
    overruns = None
    if stats is not None:
        overruns = int(getattr(stats, "fallbacks", {}).get("overrun", 0))
    return {
        "listen": receiver.address.url(),
        "washout": config.washout,
        "rate_hz": 1.0 / config.dt_s,
        "ticks": ticks,
        "packets": {
            "received": c.received,
            "accepted": c.accepted,
            "malformed": c.malformed,
            "out_of_order": c.out_of_order,
            "duplicate": c.duplicate,
            "headers": c.headers,
            "source_restarts": c.restarts,
            "first_errors": list(receiver.errors[:5]),
        },
        "stale": {
            "stale_s": config.stale_s,
            "events": c.stale_events,
            "ticks": stale_ticks,
            "reengaged": reengaged,
        },
        "input_age_ms": _percentiles_ms(age_s),
        "packet_to_leg_ms": _percentiles_ms(latency_s),
        "tick_compute_ms": _percentiles_ms(compute_s),
        "late_start_ms": _percentiles_ms(late_s),
        "deadline_misses": deadline_misses,
        "deadline_miss_fraction": deadline_misses / ticks if ticks else None,
        "clock_resyncs": resyncs,
        "mpc_budget_s": config.mpc_budget_s if config.washout == "mpc" else None,
        "mpc_overruns": overruns,
        "sent": None if sender is None else {"datagrams": sender.sent, "errors": sender.errors},
    }
