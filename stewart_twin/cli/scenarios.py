"""``stewart-twin scenarios``: list the bundled scenarios."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options: one line per bundled scenario."""
    parser.add_argument(
        "--paths", action="store_true", help="print the TOML paths instead of the summary"
    )


def main(args: argparse.Namespace) -> int:
    """Print name, upset, source, entry, duration and description of every bundled scenario."""
    from stewart_twin.cues.scenario import list_scenarios, load_scenario

    paths = list_scenarios()
    if args.paths:
        for p in paths:
            print(p)
        return 0
    scenarios = [load_scenario(p) for p in paths]
    w = max([16, *(len(s.name) for s in scenarios)])
    print(f"{'name':<{w}} {'upset':<15} {'source':<7} {'entry':<7} {'duration':>8}  description")
    for s in scenarios:
        dur = s.effective_duration_s
        dur_txt = f"{dur:g} s" if dur is not None else "file"
        entry = s.entry_mode if s.source == "jsbsim" else "-"
        print(
            f"{s.name:<{w}} {s.upset or '-':<15} {s.source:<7} {entry:<7} {dur_txt:>8}  "
            f"{s.description}"
        )
    return 0
