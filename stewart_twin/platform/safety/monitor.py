"""Counting the safety layer's interventions: episodes, active steps and onset events."""

from __future__ import annotations

__all__ = ["COUNTER_KINDS", "InterventionLog"]

COUNTER_KINDS: tuple[str, ...] = (
    "none_cmd",  # the washout produced nothing (step(None))
    "nonfinite_cmd",  # NaN/inf in pose, vel or acc
    "bad_authority",  # authority non-finite or outside [0, 1]
    "bad_cue",  # check_cue rejected a sample
    "fault_hold",  # steps spent holding / washing back to park after a fault
    "pose_pos_limit",  # target outside the Table 4 box, or a box braking curve active
    "pose_vel_limit",  # Table 4 velocity bound active
    "pose_acc_limit",  # Table 4 acceleration bound active
    "rod_brake",  # pose slowed down to stop before a rod end stop (pose space)
    "leg_vel_limit",  # pose slowed so no leg exceeds its speed (pose space)
    "leg_acc_limit",  # pose velocity change reduced so no leg exceeds its acceleration
    "leg_backstop",  # leg-space limiting per leg (braking curve, speed, acc): rare backstop
    "rod_clip",  # last-resort position clip (should stay 0: the braking curve prevents it)
    "fk_fail",  # forward kinematics of the limited legs did not converge (pose = IK target)
    "unstick",  # at rest with no admissible step along the request: legs moved to neutral
    "estop",  # emergency stop requested (count of requests)
)
"""Every kind of intervention; all appear in :attr:`InterventionLog.counters` (zero or more)."""


class InterventionLog:
    """Per kind of :data:`COUNTER_KINDS`: episodes (onsets), active steps, onset events.

    Attributes
    ----------
    counters : dict of str -> int
        Episodes: how often the intervention started.
    steps_active : dict of str -> int
        Steps on which it was active.
    events : list of (t_s, kind)
        Onsets, in order (plus non-counted markers such as ``park``).
    steps_any : int
        Steps on which at least one intervention was active.
    before_park : dict or None
        ``steps_any`` and ``steps_active`` as they stood when ``park`` was marked (the washout
        phase of a run, without the layer's own ramp back to park); None before that.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Clear everything."""
        self.counters: dict[str, int] = dict.fromkeys(COUNTER_KINDS, 0)
        self.steps_active: dict[str, int] = dict.fromkeys(COUNTER_KINDS, 0)
        self.events: list[tuple[float, str]] = []
        self.steps_any = 0
        self.before_park: dict[str, object] | None = None
        self._active: set[str] = set()
        self._any_t: float | None = None

    def flag(self, kind: str, on: bool, t_s: float) -> None:
        """Record whether ``kind`` is active on the step ending at ``t_s``."""
        if on:
            self.steps_active[kind] += 1
            if t_s != self._any_t:
                self.steps_any += 1
                self._any_t = t_s
            if kind not in self._active:
                self._active.add(kind)
                self.counters[kind] += 1
                self.events.append((t_s, kind))
        else:
            self._active.discard(kind)

    def flags(self, kinds: tuple[str, ...], on: tuple[bool, ...], t_s: float) -> None:
        """:meth:`flag` for each of ``kinds`` in order; nothing to do when every one is off
        and none was active."""
        if not any(on) and self._active.isdisjoint(kinds):
            return
        for kind, k_on in zip(kinds, on, strict=True):
            self.flag(kind, k_on, t_s)

    def mark(self, t_s: float, kind: str) -> None:
        """Log a non-counted event (e.g. ``park``, which also snapshots :attr:`before_park`)."""
        self.events.append((t_s, kind))
        if kind == "park" and self.before_park is None:
            self.before_park = self.washout_phase()

    def washout_phase(self) -> dict[str, object]:
        """``steps_any`` and a copy of ``steps_active`` of the washout phase: as they stood
        when ``park`` was marked, or as they stand now before that."""
        if self.before_park is not None:
            return self.before_park
        return {"steps_any": self.steps_any, "steps_active": dict(self.steps_active)}
