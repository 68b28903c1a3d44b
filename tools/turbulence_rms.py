"""RMS of the pilot-station cues in level flight for each turbulence model and level.

``python tools/turbulence_rms.py [--seed 12] [--duration 60]`` flies the bundled
``turbulence_<level>`` setup (737, 130 000 lb, 12 000 ft, 250 KCAS, the level-flight pilot) with
each model: JSBSim's ``dryden`` and ``tustin`` at light / moderate / severe, and the home-made
``gusts`` at the FAA scenarios' 3 ft/s and at the standard's RMS gust velocity of each level at
that altitude (MIL-F-8785C Fig. 7). It prints a markdown table of the RMS about the mean of the
specific force (m/s^2) and body rates (deg/s) at the pilot, from 5 s on (after the gusts' fade-in
and the build-up of the Dryden filters).
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from stewart_twin.core.frames import GRAVITY_MPS2
from stewart_twin.cues.aircraft.flight import fly
from stewart_twin.cues.scenario import flight_setup, resolve_scenario

MIL_SIGMA_12000FT_FPS = {"light": 5.44, "moderate": 8.84, "severe": 22.7}
"""MIL-F-8785C Fig. 7 at 12 000 ft (linear between the 7 500 and 15 000 ft points), ft/s."""


def _rms_row(label: str, level: str, setup) -> str:
    c = fly(setup).cues
    m = c.t_s >= 5.0
    f = c.f_mps2[m] - c.f_mps2[m].mean(axis=0)
    w = np.degrees(c.omega_rad_s[m] - c.omega_rad_s[m].mean(axis=0))
    rf = np.sqrt((f**2).mean(axis=0))
    rw = np.sqrt((w**2).mean(axis=0))
    ftot = math.sqrt((f**2).sum(axis=1).mean()) / GRAVITY_MPS2
    cells = [*(f"{v:.3f}" for v in rf), f"{ftot:.3f}", *(f"{v:.2f}" for v in rw)]
    return f"| {label} | {level} | " + " | ".join(cells) + " |"


def main() -> int:
    """Fly every model and level and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    print(
        "| model | level | f_x | f_y | f_z (m/s^2 RMS) | abs(f) (g RMS) | p | q | r (deg/s RMS) |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    base = flight_setup(resolve_scenario("turbulence_light"))
    base = dataclasses.replace(base, duration_s=args.duration, turbulence_seed=args.seed)
    gusts = dataclasses.replace(base, turbulence_model="gusts", turbulence_severity=None)
    print(_rms_row("gusts 3 ft/s", "(FAA four)", gusts))
    for level, sigma in MIL_SIGMA_12000FT_FPS.items():
        setup = dataclasses.replace(gusts, turbulence_sigma_fps=sigma)
        print(_rms_row(f"gusts {sigma:g} ft/s", level, setup))
    for model in ("dryden", "tustin"):
        for level in MIL_SIGMA_12000FT_FPS:
            setup = dataclasses.replace(base, turbulence_model=model, turbulence_severity=level)
            print(_rms_row(model, level, setup))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
