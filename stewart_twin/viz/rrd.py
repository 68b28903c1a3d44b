"""A rerun recording (``run.rrd``) of a closed-loop run; only reads a :class:`RunResult`.

Entity tree (mirrors the frames; MuJoCo world axes x fwd, y left, z up, declared with
``ViewCoordinates.RIGHT_HAND_Z_UP`` on ``world``):

* ``world/base``: the fixed base, its six joints and outline (static).
* ``world/base/platform``: the platform frame, animated from the *measured* pose
  (:func:`stewart_twin.platform.kinematics.pose_to_world`); its joints and outline are static
  children.
* ``world/base/platform/head``: the pilot's head / IMU frame (static offset from the platform).
* ``world/base/leg_1`` ... ``leg_6``: line from base joint to platform joint, animated.
* ``signals/<channel>/{aircraft,reference,perceived}``: per channel surge ... yaw.
* ``legs/leg_<i>/{cmd,measured}`` and ``legs/limits/{min,max}``: leg lengths against the stroke.
* ``safety/interventions``: the safety layer's counters (text, static), and
  ``safety/events``: a text log entry at the onset of each intervention (when there are any).

Styling (colours, names, widths) is logged once as static data; the bulk time series go through
``send_columns`` on the ``time`` timeline (seconds). The blueprint is built in code
(:func:`blueprint`).
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stewart_twin.core.constants import HEAD_OFFSET_AIRCRAFT_M
from stewart_twin.core.frames import vec_aircraft_to_world
from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.loop import RunResult
from stewart_twin.platform import kinematics

APP_ID = "stewart-twin"
TIMELINE = "time"

COLORS = {
    "aircraft": (150, 150, 150),
    "reference": (31, 119, 180),
    "perceived": (214, 39, 40),
    "cmd": (44, 160, 44),
    "measured": (255, 127, 14),
    "limit": (0, 0, 0),
}

LEG_COLORS = [
    (228, 26, 28),
    (55, 126, 184),
    (77, 175, 74),
    (152, 78, 163),
    (255, 127, 0),
    (166, 86, 40),
]

SIGNAL_LABELS = {
    "surge": "surge specific force (m/s^2)",
    "sway": "sway specific force (m/s^2)",
    "heave": "heave specific force (m/s^2)",
    "roll": "roll rate (rad/s)",
    "pitch": "pitch rate (rad/s)",
    "yaw": "yaw rate (rad/s)",
}


def head_offset_world_m() -> np.ndarray:
    """Head / IMU position in the platform frame, world axes (m)."""
    return vec_aircraft_to_world(HEAD_OFFSET_AIRCRAFT_M)


def entity_paths() -> list[str]:
    """The entity paths :func:`write_rrd` logs (without the leading slash)."""
    paths = ["world", "world/base", "world/base/platform", "world/base/platform/head"]
    paths += [f"world/base/leg_{i}" for i in range(1, 7)]
    paths += [f"signals/{c}/{s}" for c in DOF_NAMES for s in ("aircraft", "reference", "perceived")]
    paths += [f"legs/leg_{i}/{s}" for i in range(1, 7) for s in ("cmd", "measured")]
    paths += ["legs/limits/min", "legs/limits/max", "safety/interventions"]
    return paths


def blueprint() -> rrb.Blueprint:
    """Layout: the 3D twin beside a grid of the six perceived channels, the legs below."""
    channel_views = [
        rrb.TimeSeriesView(origin=f"signals/{c}", name=SIGNAL_LABELS[c]) for c in DOF_NAMES
    ]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="world", name="twin (world, z up)"),
                rrb.Grid(*channel_views, grid_columns=2, name="perceived motion"),
                column_shares=[2, 3],
            ),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="legs", name="leg lengths vs stroke (m)"),
                rrb.TextLogView(origin="safety", name="safety interventions"),
                column_shares=[3, 1],
            ),
            row_shares=[3, 1],
        ),
        collapse_panels=True,
    )


INFO_EVENTS = frozenset({"park"})
"""Safety events that are routine (logged at INFO); every other kind is a WARN."""


def safety_markdown(metrics: dict) -> str:
    """Markdown table of every intervention kind: episodes and active steps, plus the park."""
    safety = metrics.get("safety") or {}
    steps = metrics.get("safety_steps_active") or {}
    lines = ["## Safety interventions", ""]
    if safety:
        lines += ["| kind | episodes | steps active |", "|---|---|---|"]
        lines += [f"| {k} | {v} | {steps.get(k, '-')} |" for k, v in sorted(safety.items())]
    else:
        lines.append("no safety layer")
    park = metrics.get("park")
    if park:
        lines += [
            "",
            f"Park: {'parked' if park.get('parked') else 'NOT parked'} after "
            f"{park.get('duration_s', 0.0):.2f} s",
        ]
    return "\n".join(lines) + "\n"


def _outline(points: np.ndarray) -> list[np.ndarray]:
    return [np.vstack([points, points[:1]])]


def log_scene(rec: rr.RecordingStream) -> None:
    """Log the static scene: world axes, base and platform joints and outlines, head frame."""
    geom = kinematics.GEOMETRY
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/base", rr.Transform3D(translation=(0.0, 0.0, 0.0)), static=True)
    rec.log(
        "world/base/joints",
        rr.Points3D(geom.base_joints_m, radii=0.03, colors=(80, 80, 80)),
        static=True,
    )
    rec.log(
        "world/base/outline",
        rr.LineStrips3D(_outline(geom.base_joints_m), radii=0.015, colors=(80, 80, 80)),
        static=True,
    )
    rec.log(
        "world/base/platform/joints",
        rr.Points3D(geom.platform_joints_m, radii=0.03, colors=(40, 40, 160)),
        static=True,
    )
    rec.log(
        "world/base/platform/outline",
        rr.LineStrips3D(_outline(geom.platform_joints_m), radii=0.015, colors=(40, 40, 160)),
        static=True,
    )
    rec.log(
        "world/base/platform/head",
        rr.Transform3D(translation=head_offset_world_m()),
        rr.TransformAxes3D(0.3),
        static=True,
    )


def write_rrd(result: RunResult, path: Path | str) -> None:
    """Write the rerun recording of ``result`` to ``path`` (a complete file on return)."""
    geom = kinematics.GEOMETRY
    rec = rr.RecordingStream(
        APP_ID, recording_id=uuid.uuid5(uuid.NAMESPACE_URL, f"{result.scenario}/{result.washout}")
    )
    rec.save(str(path), default_blueprint=blueprint())
    rec.send_recording_name(f"{result.scenario} / {result.washout}")
    times = [rr.TimeColumn(TIMELINE, duration=result.t_s)]
    n = result.t_s.shape[0]

    log_scene(rec)

    # -- animated platform and legs ---------------------------------------------------------
    t_w, r_w = kinematics.pose_to_world(result.pose_m, geom)
    rec.send_columns(
        "world/base/platform",
        indexes=times,
        columns=rr.Transform3D.columns(translation=t_w, mat3x3=r_w),
    )
    tops = t_w[:, None, :] + np.einsum("nij,kj->nki", r_w, geom.platform_joints_m)
    for i in range(6):
        ent = f"world/base/leg_{i + 1}"
        rec.log(
            ent,
            rr.LineStrips3D.from_fields(radii=0.025, colors=LEG_COLORS[i]),
            static=True,
        )
        strips = np.empty((n, 2, 3))
        strips[:, 0] = geom.base_joints_m[i]
        strips[:, 1] = tops[:, i]
        rec.send_columns(ent, indexes=times, columns=rr.LineStrips3D.columns(strips=list(strips)))

    # -- per-channel signals ----------------------------------------------------------------
    series = {"aircraft": result.aircraft, "reference": result.reference}
    series["perceived"] = result.perceived
    names = {
        "aircraft": "aircraft",
        "reference": "perceived aircraft",
        "perceived": "perceived sim",
    }
    for c, chan in enumerate(DOF_NAMES):
        for key, data in series.items():
            ent = f"signals/{chan}/{key}"
            rec.log(ent, rr.SeriesLines(colors=COLORS[key], names=names[key]), static=True)
            rec.send_columns(ent, indexes=times, columns=rr.Scalars.columns(scalars=data[:, c]))

    # -- legs against the stroke ------------------------------------------------------------
    for i in range(6):
        for key, data in (("cmd", result.leg_cmd_m), ("measured", result.leg_m)):
            ent = f"legs/leg_{i + 1}/{key}"
            rec.log(
                ent,
                rr.SeriesLines(colors=LEG_COLORS[i], names=f"leg {i + 1} {key}", widths=1.0),
                static=True,
            )
            rec.send_columns(ent, indexes=times, columns=rr.Scalars.columns(scalars=data[:, i]))
    for key, value in (("min", geom.rod_min_m), ("max", geom.rod_max_m)):
        ent = f"legs/limits/{key}"
        rec.log(
            ent, rr.SeriesLines(colors=COLORS["limit"], names=f"rod {key}", widths=2.0), static=True
        )
        rec.send_columns(ent, indexes=times, columns=rr.Scalars.columns(scalars=np.full(n, value)))

    # -- safety counters --------------------------------------------------------------------
    rec.log(
        "safety/interventions",
        rr.TextDocument(safety_markdown(result.metrics), media_type="text/markdown"),
        static=True,
    )
    events = list(result.safety_events)
    if events:
        rec.send_columns(
            "safety/events",
            indexes=[rr.TimeColumn(TIMELINE, duration=[float(t) for t, _ in events])],
            columns=rr.TextLog.columns(
                text=[f"safety: {kind}" for _, kind in events],
                level=["INFO" if kind in INFO_EVENTS else "WARN" for _, kind in events],
            ),
        )
    rec.flush()
    rec.disconnect()


def read_entity_paths(path: Path | str) -> set[str]:
    """Entity paths present in an ``.rrd`` file, read back with rerun's own reader."""
    from rerun.chunk import RrdReader

    store = RrdReader(str(path)).store()
    return {str(ch.entity_path).lstrip("/") for ch in store.stream().to_chunks()}
