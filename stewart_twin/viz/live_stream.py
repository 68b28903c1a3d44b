"""Live rerun view of a running live loop (``--rerun serve`` or ``spawn``).

``serve`` starts rerun's gRPC server in this process, bound to 127.0.0.1 (a viewer connects
with ``rerun --connect rerun+http://127.0.0.1:PORT/proxy``; late viewers catch up);
``spawn`` starts the native viewer (needs a display) and streams to it. The view uses the
layout and static scene of ``run.rrd`` (:mod:`stewart_twin.viz.rrd`); per tick (decimated to
``rate_hz``) it logs the measured platform pose and legs, the aircraft cue and the raw head
IMU per channel (``signals/<channel>/{aircraft,sim}``: perception is computed at the end, in
``run.rrd``), the leg commands and the input state (``live/state``).
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import rerun as rr

from stewart_twin.core.errors import UserError
from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.platform import kinematics
from stewart_twin.platform.safety import LegCommand
from stewart_twin.viz.rrd import APP_ID, COLORS, LEG_COLORS, TIMELINE, blueprint, log_scene

__all__ = ["LiveStream", "RERUN_MODES"]

RERUN_MODES: tuple[str, ...] = ("off", "serve", "spawn")


class LiveStream:
    """A rerun recording fed from the live loop's tick hook.

    Parameters
    ----------
    mode : str
        ``"serve"`` or ``"spawn"``.
    port : int
        gRPC port of the server (serve) or of the spawned viewer.
    rate_hz : float
        Logging rate (Hz), at most the tick rate.
    tick_hz : float
        The loop's tick rate (Hz).
    """

    def __init__(
        self, mode: str, port: int = 9876, rate_hz: float = 25.0, tick_hz: float = 100.0
    ) -> None:
        if mode not in ("serve", "spawn"):
            raise UserError(f"--rerun {mode!r}; allowed: {', '.join(RERUN_MODES)}")
        self.mode = mode
        self.every = max(1, int(round(tick_hz / rate_hz)))
        rec = rr.RecordingStream(APP_ID, recording_id=str(uuid.uuid4()))
        try:
            if mode == "serve":
                rec.set_sinks(
                    rr.GrpcServerSink(bind_ip="127.0.0.1", port=port),
                    default_blueprint=blueprint(),
                )
                self.url = f"rerun+http://127.0.0.1:{port}/proxy"
            else:
                rec.spawn(port=port, default_blueprint=blueprint())
                self.url = f"rerun+http://127.0.0.1:{port}/proxy"
        except Exception as exc:
            raise UserError(f"--rerun {mode}: {exc}") from None
        rec.send_recording_name("live")
        log_scene(rec)
        geom = kinematics.GEOMETRY
        for i in range(6):
            rec.log(
                f"world/base/leg_{i + 1}",
                rr.LineStrips3D.from_fields(radii=0.025, colors=LEG_COLORS[i]),
                static=True,
            )
            rec.log(
                f"legs/leg_{i + 1}/cmd",
                rr.SeriesLines(colors=LEG_COLORS[i], names=f"leg {i + 1} cmd", widths=1.0),
                static=True,
            )
        for key in ("min", "max"):
            rec.log(
                f"legs/limits/{key}",
                rr.SeriesLines(colors=COLORS["limit"], names=f"rod {key}", widths=2.0),
                static=True,
            )
        for chan in DOF_NAMES:
            rec.log(
                f"signals/{chan}/aircraft",
                rr.SeriesLines(colors=COLORS["aircraft"], names="aircraft"),
                static=True,
            )
            rec.log(
                f"signals/{chan}/sim",
                rr.SeriesLines(colors=COLORS["measured"], names="head IMU"),
                static=True,
            )
        self._rec = rec
        self._geom = geom

    def __call__(
        self, k: int, t_s: float, reading: Any, legs: LegCommand, cue: np.ndarray, state: int
    ) -> None:
        """Tick hook of :func:`stewart_twin.live.realtime.run_live`."""
        if k % self.every:
            return
        rec, geom = self._rec, self._geom
        rec.set_time(TIMELINE, duration=t_s)
        t_w, r_w = kinematics.pose_to_world(np.asarray(reading.pose, dtype=float), geom)
        rec.log("world/base/platform", rr.Transform3D(translation=t_w, mat3x3=r_w))
        tops = t_w + geom.platform_joints_m @ r_w.T
        for i in range(6):
            rec.log(
                f"world/base/leg_{i + 1}",
                rr.LineStrips3D([[geom.base_joints_m[i], tops[i]]]),
            )
            rec.log(f"legs/leg_{i + 1}/cmd", rr.Scalars(float(legs.lengths_m[i])))
        rec.log("legs/limits/min", rr.Scalars(geom.rod_min_m))
        rec.log("legs/limits/max", rr.Scalars(geom.rod_max_m))
        sim = np.concatenate([reading.head_f_mps2, reading.head_omega_rad_s])
        for c, chan in enumerate(DOF_NAMES):
            rec.log(f"signals/{chan}/aircraft", rr.Scalars(float(cue[c])))
            rec.log(f"signals/{chan}/sim", rr.Scalars(float(sim[c])))
        rec.log("live/state", rr.Scalars(float(state)))

    def close(self) -> None:
        """Flush and disconnect (the server stops when the process ends)."""
        self._rec.flush(timeout_sec=2.0)
        self._rec.disconnect()
