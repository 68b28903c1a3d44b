"""Workspace limits of the motion platform (seed paper, Table 4), in the aircraft convention.

Table 4 gives displacement, velocity and acceleration bounds per degree of freedom. The paper's
heave axis is taken as positive **up** (0.87 m up, 0.76 m down); in the project's aircraft
convention (z down) that becomes ``z in [-0.87, +0.76] m``. The other axes keep their signs
(surge +forward, sway +right, roll +right-wing-down, pitch +nose-up, yaw +nose-right).

For this geometry the rod stroke (1.3-1.9 m, eq 15) binds well inside Table 4's displacement box
(see :mod:`stewart_twin.platform.kinematics` and the README), so both must be respected downstream.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

DOF_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""Order of the six platform degrees of freedom everywhere in the project."""


def _arr(*v: float) -> NDArray[np.float64]:
    return np.array(v, dtype=float)


@dataclass(frozen=True)
class WorkspaceLimits:
    """Per-DOF platform limits (Table 4), order :data:`DOF_NAMES`, aircraft convention.

    Attributes
    ----------
    pos_min, pos_max : ndarray (6,)
        Displacement from neutral (m, m, m, rad, rad, rad).
    vel_max : ndarray (6,)
        Symmetric velocity bound (m/s, rad/s) on the pose's own rates.
    acc_max : ndarray (6,)
        Symmetric acceleration bound (m/s^2, rad/s^2).
    """

    pos_min: NDArray[np.float64] = field(
        default_factory=lambda: _arr(-0.87, -0.92, -0.87, *np.radians([-23.0, -22.0, -26.0]))
    )
    pos_max: NDArray[np.float64] = field(
        default_factory=lambda: _arr(1.17, 0.92, 0.76, *np.radians([23.0, 22.0, 26.0]))
    )
    vel_max: NDArray[np.float64] = field(
        default_factory=lambda: _arr(1.5, 1.5, 1.1, *np.radians([35.0, 30.0, 40.0]))
    )
    acc_max: NDArray[np.float64] = field(
        default_factory=lambda: _arr(8.0, 8.0, 8.0, *np.radians([100.0, 100.0, 100.0]))
    )

    def __post_init__(self) -> None:
        for name in ("pos_min", "pos_max", "vel_max", "acc_max"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (6,) or not np.all(np.isfinite(a)):
                raise ValueError(f"WorkspaceLimits.{name} must be 6 finite numbers, got {a!r}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if not np.all(self.pos_min < 0.0) or not np.all(self.pos_max > 0.0):
            raise ValueError("WorkspaceLimits: neutral must lie strictly inside pos_min..pos_max")
        if not np.all(self.vel_max > 0.0) or not np.all(self.acc_max > 0.0):
            raise ValueError("WorkspaceLimits: vel_max and acc_max must be > 0")

    def pose_rate_bounds(self, margin: float = 0.0) -> tuple[NDArray[np.float64], ...]:
        """Lower and upper bounds (12,) of ``[pose, pose rate]`` (m, rad, m/s, rad/s), each
        ``margin`` inside its face (so a plan resting on a face stays inside it after a solver's
        tolerance)."""
        lo = np.concatenate([self.pos_min, -self.vel_max]) + margin
        hi = np.concatenate([self.pos_max, self.vel_max]) - margin
        return lo, hi


TABLE4 = WorkspaceLimits()
"""The seed paper's Table 4."""
