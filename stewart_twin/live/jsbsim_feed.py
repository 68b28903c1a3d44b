"""A real JSBSim flight, paced to the wall clock, sending FGNetFDM packets over UDP.

A source for live runs without a flight simulator (tests, benchmarks, demos): the project's
socket-free 737 (:class:`~stewart_twin.cues.aircraft.jsbsim_source.FlightModel`), trimmed at
12 000 ft / 280 KCAS, flown with smooth aileron and elevator sines so that every cue channel
moves, with JSBSim's own output directive ``type="FLIGHTGEAR" protocol="UDP"`` to
``HOST:PORT`` at the integration rate. JSBSim has no real-time pacing: :meth:`JSBSimFeed.run`
sleeps to the wall clock between steps. Every sent frame is recorded with JSBSim's property
values (:class:`FeedRecord`) so a receiver's decoding can be checked against the source.

``python -m stewart_twin.live.jsbsim_feed --port 5550 --duration-s 60`` feeds a live run.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from stewart_twin.cues.aircraft.jsbsim_source import Controls, FlightModel

__all__ = ["FEED_PROPERTIES", "FeedRecord", "JSBSimFeed"]

FEED_PROPERTIES: tuple[str, ...] = (
    "simulation/sim-time-sec",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "accelerations/a-pilot-x-ft_sec2",
    "accelerations/a-pilot-y-ft_sec2",
    "accelerations/a-pilot-z-ft_sec2",
)
"""JSBSim properties recorded for every sent frame."""


@dataclass(frozen=True)
class FeedRecord:
    """One sent frame.

    Attributes
    ----------
    before_ns : int
        ``time.time_ns()`` just before the step that sent the frame (CLOCK_REALTIME).
    values : dict of str -> float
        :data:`FEED_PROPERTIES` after that step.
    """

    before_ns: int
    values: dict[str, float]


def _directive(host: str, port: int, rate_hz: float) -> str:
    return (
        '<?xml version="1.0"?>\n'
        f'<output name="{host}" type="FLIGHTGEAR" protocol="UDP" port="{port}" '
        f'rate="{rate_hz:g}"/>\n'
    )


class JSBSimFeed:
    """A trimmed JSBSim 737 sending FGNetFDM v24 to ``host:port``.

    Parameters
    ----------
    port : int
        Destination UDP port.
    host : str
        Destination address (127.0.0.1).
    dt_s : float
        Integration step and frame period (s).
    aileron_amp, elevator_amp : float
        Amplitudes of the control sines (normalised); 0 flies straight and level.
    """

    def __init__(
        self,
        port: int,
        host: str = "127.0.0.1",
        dt_s: float = 0.01,
        aileron_amp: float = 0.15,
        elevator_amp: float = 0.05,
    ) -> None:
        self.dt_s = float(dt_s)
        self.records: list[FeedRecord] = []
        self.aileron_amp = float(aileron_amp)
        self.elevator_amp = float(elevator_amp)
        self._tmp = tempfile.TemporaryDirectory(prefix="stewart-feed-")
        path = Path(self._tmp.name) / "fgnetfdm_out.xml"
        path.write_text(_directive(host, int(port), 1.0 / self.dt_s), encoding="utf-8")
        self.model = FlightModel("737", dt_s=self.dt_s)
        fdm = self.model._fdm
        if not fdm.set_output_directive(str(path)):
            raise RuntimeError(f"JSBSim rejected the output directive {path}")
        self.trim = self.model.trim(
            altitude_ft=12_000.0, speed_kcas=280.0, heading_deg=90.0, weight_lb=130_000.0
        )
        self._nodes = [fdm.get_property_manager().get_node(n) for n in FEED_PROPERTIES]
        self._k = 0

    def controls_at(self, t_s: float) -> Controls:
        """The scripted controls at flight time ``t_s`` (s)."""
        c = self.trim.controls
        return Controls(
            elevator=c.elevator + self.elevator_amp * math.sin(2.0 * math.pi * 0.13 * t_s),
            aileron=self.aileron_amp * math.sin(2.0 * math.pi * 0.2 * t_s),
            rudder=c.rudder,
            throttle=c.throttle,
        )

    def step(self) -> FeedRecord:
        """Advance one frame (sends one packet) and record it."""
        self.model.set_controls(self.controls_at(self._k * self.dt_s))
        before = time.time_ns()
        self.model.step()
        self._k += 1
        rec = FeedRecord(
            before,
            {
                n: node.get_double_value()
                for n, node in zip(FEED_PROPERTIES, self._nodes, strict=True)
            },
        )
        self.records.append(rec)
        return rec

    def run(
        self,
        duration_s: float,
        stop: threading.Event | None = None,
        gap: tuple[float, float] | None = None,
    ) -> None:
        """Fly for ``duration_s`` paced to the wall clock (until ``stop`` is set).

        ``gap = (start_s, length_s)`` pauses the flight and its packets for ``length_s``.
        """
        t0 = time.perf_counter()
        n = int(round(duration_s / self.dt_s))
        paused = 0.0
        for k in range(n):
            if stop is not None and stop.is_set():
                return
            if gap is not None and paused == 0.0 and k * self.dt_s >= gap[0]:
                paused = gap[1]
            wait = t0 + paused + k * self.dt_s - time.perf_counter()
            if wait > 0.0:
                time.sleep(wait)
            self.step()

    def close(self) -> None:
        """Remove the directive file."""
        self._tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    """Command line: feed ``127.0.0.1:PORT`` for ``--duration-s`` seconds."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=5550)
    ap.add_argument("--duration-s", type=float, default=60.0)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    args = ap.parse_args(argv)
    feed = JSBSimFeed(args.port, args.host, dt_s=1.0 / args.rate_hz)
    try:
        feed.run(args.duration_s)
    except KeyboardInterrupt:
        pass
    finally:
        feed.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
