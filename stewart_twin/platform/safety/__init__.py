"""The safety layer: every washout's pose command passes through here on its way to the legs.

Whatever comes in (steps, spikes, absurd or non-finite values, a washout that fails), the leg
commands that come out stay inside the rod stroke minus a margin, with leg velocity and leg
acceleration bounded at every step, and the commanded pose stays inside Table 4 (except for a
few steps when the rare leg backstop acts).

One concern per module, composed by :class:`SafetyLayer` (:mod:`.layer`):

* :mod:`.params`: :class:`SafetyParams`;
* :mod:`.park`: the engage / fault-hold / park gain (:class:`~.park.ParkScheduler`) and its
  raised-cosine profiles;
* :mod:`.pose_stage`: Table 4 tracking of the target pose;
* :mod:`.leg_stage`: the pose-space leg planner and the per-leg backstop;
* :mod:`.braking`: the braking curve both stages use;
* :mod:`.monitor`: counting interventions (:data:`COUNTER_KINDS`).

Everything is deterministic and allocation-light (numpy over six legs).
"""

from stewart_twin.platform.safety.braking import braking_speed
from stewart_twin.platform.safety.layer import LegCommand, SafetyLayer
from stewart_twin.platform.safety.monitor import COUNTER_KINDS
from stewart_twin.platform.safety.params import SafetyParams
from stewart_twin.platform.safety.park import engage_profile, park_profile, park_ramp_s_for

__all__ = [
    "COUNTER_KINDS",
    "LegCommand",
    "SafetyLayer",
    "SafetyParams",
    "braking_speed",
    "engage_profile",
    "park_profile",
    "park_ramp_s_for",
]
