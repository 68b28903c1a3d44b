"""Command-line entry point ``stewart-twin``.

Each subcommand is one module of this package providing ``add_arguments(parser)`` and
``main(args) -> int``; a command imports what it needs when it runs, with BLAS on one thread
(:func:`~stewart_twin.core.threads.single_threaded_blas`). User errors
(:class:`~stewart_twin.core.errors.UserError`) become one line
on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from stewart_twin.core.errors import UserError
from stewart_twin.core.threads import single_threaded_blas

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "scenarios": ("stewart_twin.cli.scenarios", "list the bundled scenarios"),
    "fly": ("stewart_twin.cli.fly", "fly a scenario in JSBSim and write its cues"),
    "run": ("stewart_twin.cli.run", "run one scenario through one washout and the twin"),
    "compare": ("stewart_twin.cli.compare", "run scenarios with every washout; report"),
    "sweep": ("stewart_twin.cli.sweep", "run a population of flights through washouts"),
    "omct": ("stewart_twin.cli.omct", "ICAO objective motion cueing test of a washout"),
    "tune": (
        "stewart_twin.cli.tune",
        "tune the classical washout on the FAA scenarios or a population",
    ),
    "live": ("stewart_twin.cli.live", "run the twin live beside a flight simulator (UDP)"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every subcommand.

    Parameters
    ----------
    only : str, optional
        Import and fill in only this command's module (the one being run); the others get
        their one-line help and no arguments, so ``stewart-twin --help`` imports no command.
    """
    parser = argparse.ArgumentParser(prog="stewart-twin", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is None or name == only:
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_main=module.main)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (the first argument that is a command), if any."""
    for a in argv:
        if a in COMMANDS:
            return a
        if not a.startswith("-"):
            return None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = _command_of(argv)
    args = build_parser(only=command or "").parse_args(argv)
    try:
        with single_threaded_blas():
            return int(args._main(args) or 0)
    except UserError as exc:
        print(f"stewart-twin {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"stewart-twin {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
