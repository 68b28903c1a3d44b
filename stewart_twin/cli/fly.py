"""``stewart-twin fly SCENARIO --out DIR``: fly a scenario, write its cues and a figure.

Writes ``DIR/cues.csv`` in the cue-CSV schema (Euler angles included, then the extras and the
pilot phase), so the file can be fed back as a CSV-source scenario and round-trips
bit-identically, and ``DIR/flight.png`` (attitude, speed, load factor, phases).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from stewart_twin.core.errors import UserError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """SCENARIO, --out, --entry, --rate-hz, --no-plot."""
    from stewart_twin.cues.aircraft.pilot import ENTRY_MODES

    parser.add_argument("scenario", help="bundled scenario name, or a .toml / .csv path")
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument(
        "--entry", choices=ENTRY_MODES, default=None, help="override the scenario's entry mode"
    )
    parser.add_argument(
        "--rate-hz",
        type=float,
        default=None,
        help="sample rate of cues.csv (default: the scenario's washout_rate_hz)",
    )
    parser.add_argument("--no-plot", action="store_true", help="do not write flight.png")


def main(args: argparse.Namespace) -> int:
    """Fly (or read) the scenario, write ``cues.csv`` and ``flight.png``, print its numbers."""
    from stewart_twin.cues.csv_source import write_cues_csv
    from stewart_twin.cues.scenario import resolve_scenario, scenario_cues, with_entry_mode

    scenario = resolve_scenario(args.scenario)
    if args.entry is not None:
        if scenario.source != "jsbsim":
            raise UserError(f"{args.scenario}: --entry applies to JSBSim scenarios only")
        scenario = with_entry_mode(scenario, args.entry)
    dt = None
    if args.rate_hz is not None:
        if not (math.isfinite(args.rate_hz) and 10.0 <= args.rate_hz <= 1000.0):
            raise UserError(f"--rate-hz = {args.rate_hz:g} is out of range [10, 1000]")
        dt = 1.0 / args.rate_hz
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    cues = scenario_cues(scenario, dt)
    csv_path = out / "cues.csv"
    write_cues_csv(cues, csv_path)
    print(f"wrote {csv_path} ({len(cues)} samples, {cues.duration_s:g} s)")
    metrics = None
    if scenario.upset is not None and cues.phase is not None and "gamma_rad" in cues.extras:
        from stewart_twin.cues.aircraft.metrics import flight_metrics

        try:
            metrics = flight_metrics(cues, scenario.upset)
        except ValueError:
            metrics = None
    if metrics is not None:
        m = metrics
        rec = "not recovered" if m.recovered_time_s is None else f"{m.recovered_time_s:.2f} s"
        met = "met" if m.upset_criterion_met else "NOT met"
        print(
            f"upset at {m.upset_time_s:.2f} s: bank {m.upset_phi_deg:.1f} deg, pitch "
            f"{m.upset_theta_deg:.1f} deg (FAA criterion {met})"
        )
        print(
            f"load factor {m.min_nz_g:.2f} .. {m.peak_nz_g:.2f} g (CG), pilot station "
            f"{m.min_pilot_nz_g:.2f} .. {m.peak_pilot_nz_g:.2f} g; lowest "
            f"{m.min_altitude_agl_ft:.0f} ft AGL (lost {m.altitude_loss_ft:.0f} ft); "
            f"recovered at {rec}"
        )
    if not args.no_plot:
        from stewart_twin.viz.flightplot import plot_flight

        png = out / "flight.png"
        plot_flight(cues, png, title=f"{scenario.name} ({scenario.entry_mode})")
        print(f"wrote {png}")
    return 0
