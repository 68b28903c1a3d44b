"""Figure of one flight: attitude, speed and altitude, load factor, body rates, pilot phases.

Only the ``fly`` command imports this module (matplotlib, Agg backend); the core never does.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from stewart_twin.core.atomic import write_atomic  # noqa: E402
from stewart_twin.core.frames import FT_TO_M, GRAVITY_MPS2  # noqa: E402
from stewart_twin.cues import AircraftCues  # noqa: E402

_PHASE_COLOURS = {
    "trim": "#ffffff",
    "entry": "#f4cccc",
    "recognition": "#ea9999",
    "disconnect": "#fce5cd",
    "unload": "#fff2cc",
    "roll_level": "#d9ead3",
    "pull_up": "#cfe2f3",
    "level_off": "#d9d2e9",
    "settled": "#eeeeee",
}


def _shade_phases(ax, cues: AircraftCues) -> None:
    if cues.phase is None:
        return
    ph = cues.phase
    t = cues.t_s
    start = 0
    for k in range(1, len(ph) + 1):
        if k == len(ph) or ph[k] != ph[start]:
            ax.axvspan(t[start], t[min(k, len(t) - 1)], color=_PHASE_COLOURS.get(ph[start], "#eee"),
                       alpha=0.6, lw=0, zorder=0)  # fmt: skip
            start = k


def plot_flight(cues: AircraftCues, path: str | Path, title: str = "") -> None:
    """Write the flight figure to ``path`` (PNG, written atomically)."""
    t = cues.t_s
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    ax = axes[0]
    _shade_phases(ax, cues)
    if cues.euler_rad is not None:
        phi = np.degrees(np.angle(np.exp(1j * cues.euler_rad[:, 0])))
        ax.plot(t, phi, label="bank phi")
        ax.plot(t, np.degrees(cues.euler_rad[:, 1]), label="pitch theta")
    for key, lab in (("alpha_rad", "AoA alpha"), ("gamma_rad", "flight path gamma")):
        if key in cues.extras:
            ax.plot(t, np.degrees(cues.extras[key]), label=lab, lw=1)
    ax.set_ylabel("deg")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title or cues.name)

    ax = axes[1]
    _shade_phases(ax, cues)
    if "airspeed_kts" in cues.extras:
        ax.plot(t, cues.extras["airspeed_kts"], color="C0", label="airspeed (KCAS)")
        ax.set_ylabel("KCAS")
    if "altitude_m" in cues.extras:
        ax2 = ax.twinx()
        ax2.plot(t, cues.extras["altitude_m"] / FT_TO_M, color="C3", label="altitude")
        ax2.set_ylabel("altitude (ft)", color="C3")
    ax.grid(alpha=0.3)

    ax = axes[2]
    _shade_phases(ax, cues)
    ax.plot(t, -cues.f_mps2[:, 2] / GRAVITY_MPS2, label="-f_z/g pilot")
    ax.plot(t, cues.f_mps2[:, 0] / GRAVITY_MPS2, label="f_x/g pilot", lw=1)
    ax.plot(t, cues.f_mps2[:, 1] / GRAVITY_MPS2, label="f_y/g pilot", lw=1)
    if "nz_g" in cues.extras:
        ax.plot(t, cues.extras["nz_g"], label="n_z CG", lw=1, ls="--")
    ax.set_ylabel("load factor (g)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    ax = axes[3]
    _shade_phases(ax, cues)
    for j, lab in enumerate(("p", "q", "r")):
        ax.plot(t, np.degrees(cues.omega_rad_s[:, j]), label=lab)
    ax.set_ylabel("body rate (deg/s)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    if cues.phase is not None:
        seen = list(dict.fromkeys(cues.phase))
        handles = [plt.Rectangle((0, 0), 1, 1, color=_PHASE_COLOURS.get(p, "#eee")) for p in seen]
        fig.legend(handles, seen, loc="lower center", ncol=len(seen), fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=90)
    finally:
        plt.close(fig)
    write_atomic(path, buf.getvalue())
