"""``stewart-twin live --listen URL --washout NAME --out DIR``: the twin beside a running simulator.

Listens for cue packets (``fgnetfdm://``, ``xplane11://``, ``xplane12://`` or ``line://``
HOST:PORT, bound to 127.0.0.1 unless HOST is given; formats in
:mod:`stewart_twin.live.protocols`), runs the washout, the safety layer and the MuJoCo twin in
real time (:mod:`stewart_twin.live.realtime`), optionally sends the leg lengths and pose each
tick (``--send udp://HOST:PORT``, formats in :mod:`stewart_twin.live.sender`) and streams to
rerun (``--rerun serve`` on 127.0.0.1, or ``spawn``). The run starts with the first valid
packet and ends after ``--duration-s`` or on Ctrl-C / SIGTERM: the platform parks through the
safety layer (in real time, at least the safety layer's park ramp), then ``timeseries.csv``,
``metrics.json`` (with ``live``), ``run.rrd`` and ``cues.png`` are written atomically, as by
``stewart-twin run``.

BLAS runs on one thread (:func:`stewart_twin.core.threads.single_threaded_blas`): the loop's
matrices are small, and a multi-threaded BLAS competing for the cores makes ticks late.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

from stewart_twin.cli.run import PHYSICS_ERRORS, _positive, add_common, check_out_dir
from stewart_twin.core.threads import single_threaded_blas
from stewart_twin.live.realtime import LIVE_WASHOUTS, LiveConfig, LiveResult, run_live
from stewart_twin.platform.safety import SafetyParams
from stewart_twin.viz.live_stream import RERUN_MODES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``stewart-twin live``."""
    parser.add_argument(
        "--listen",
        required=True,
        metavar="URL",
        help="cue input, e.g. fgnetfdm://127.0.0.1:5550 (also xplane11://, xplane12://, line://)",
    )
    parser.add_argument("--washout", default="classical", choices=LIVE_WASHOUTS)
    parser.add_argument("--out", required=True, type=Path, help="output folder")
    parser.add_argument("--send", metavar="udp://HOST:PORT", help="send legs and pose each tick")
    parser.add_argument(
        "--send-format",
        default="binary",
        metavar="FMT",
        help="binary (default) or template:BITS:TEXT, e.g. 'template:16:<255><255><Axis1a>"
        "<Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>'",
    )
    parser.add_argument("--rerun", default="off", choices=RERUN_MODES, help="live view")
    parser.add_argument("--rerun-port", type=int, default=9876, metavar="PORT")
    parser.add_argument(
        "--stale-s",
        type=_positive,
        default=0.5,
        metavar="S",
        help="no valid packet for S seconds: hold, then wash out to park (default 0.5)",
    )
    parser.add_argument(
        "--wait-s",
        type=_positive,
        default=None,
        metavar="S",
        help="give up if no valid packet arrives within S seconds (default: wait)",
    )
    parser.add_argument(
        "--mpc-budget-s",
        type=_positive,
        default=0.004,
        metavar="S",
        help="wall-clock budget of one MPC solve; longer solves fall back (default 0.004)",
    )
    parser.add_argument(
        "--park-ramp-s",
        type=_positive,
        default=SafetyParams().park_ramp_s,
        metavar="S",
        help="shortest wash-out to park (default: the safety layer's, "
        f"{SafetyParams().park_ramp_s:g} s; lengthened to stay below perception)",
    )
    add_common(parser)


@contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """SIGINT / SIGTERM set ``stop`` (main thread only) instead of raising."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        if not stop.is_set():
            print(
                f"\nstewart-twin live: {signal.Signals(signum).name}: parking, then writing",
                file=sys.stderr,
            )
        stop.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def run(args: argparse.Namespace, stop: threading.Event | None = None) -> LiveResult:
    """Run ``live`` with parsed ``args`` and write the outputs; returns the result."""
    from stewart_twin.live.receiver import Receiver
    from stewart_twin.live.sender import LegSender, parse_send_format
    from stewart_twin.viz.outputs import write_run_outputs

    check_out_dir(args.out)
    safety = dataclasses.replace(SafetyParams(), park_ramp_s=args.park_ramp_s)
    config = LiveConfig(
        washout=args.washout,
        duration_s=args.duration_s,
        stale_s=args.stale_s,
        wait_s=args.wait_s,
        mpc_budget_s=args.mpc_budget_s,
        safety=safety,
    )
    fmt = parse_send_format(args.send_format)
    stop = stop if stop is not None else threading.Event()
    with (
        _stop_on_signals(stop),
        single_threaded_blas(),
        Receiver(args.listen) as receiver,
    ):
        sender = LegSender(args.send, fmt) if args.send else None
        stream = None
        try:
            if args.rerun != "off":
                from stewart_twin.viz.live_stream import LiveStream

                stream = LiveStream(args.rerun, port=args.rerun_port)
                if not args.quiet:
                    print(f"rerun: {args.rerun} at {stream.url}", file=sys.stderr)
            if not args.quiet:
                print(
                    f"listening on {receiver.address.url()}, waiting for the first packet",
                    file=sys.stderr,
                )
            result = run_live(receiver, config, sender=sender, stop=stop, on_tick=stream)
            write_run_outputs(result.run, args.out, rrd=not args.no_rrd, png=not args.no_png)
        finally:
            if sender is not None:
                sender.close()
            if stream is not None:
                stream.close()
    return result


def _fmt(block: dict) -> str:
    v = block.get("p99")
    return "n/a" if v is None or not math.isfinite(v) else f"p50 {block['p50']:.2f} p99 {v:.2f}"


def main(args: argparse.Namespace) -> int:
    """Entry point of ``stewart-twin live``."""
    try:
        result = run(args)
    except PHYSICS_ERRORS as exc:
        print(f"stewart-twin live: simulation failed: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        m, live = result.run.metrics, result.live
        pk, legs = live["packets"], m["legs"]
        print(
            f"live {live['listen']} / {live['washout']}: {live['ticks']} ticks, packets "
            f"{pk['received']} received, {pk['malformed']} malformed, {pk['out_of_order']} out "
            f"of order, {live['stale']['events']} stale events; packet-to-leg ms "
            f"{_fmt(live['packet_to_leg_ms'])}; deadline misses {live['deadline_misses']}; "
            f"legs {legs['min_m']:.3f}..{legs['max_m']:.3f} m -> {args.out}"
        )
    return 0
