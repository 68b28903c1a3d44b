"""``--workers`` and ``--address``: the options of every command that runs through the engine.

``sweep``, ``compare``, ``omct`` and ``tune`` dispatch their independent runs through
:class:`stewart_twin.batch.engine.Engine`: an embedded local cluster of ``--workers`` processes
(default: the machine's cores; 0 runs serially in this process), or the Dask scheduler at
``--address`` (default ``$STEWART_TWIN_SCHEDULER``).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from stewart_twin.batch.engine import Engine


def workers_arg(text: str) -> int:
    """An argparse type: an integer >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--address`` and ``--workers`` to a command's parser."""
    parser.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Dask scheduler to use (tcp://host:8786); default $STEWART_TWIN_SCHEDULER, else "
        "an embedded local cluster",
    )
    parser.add_argument(
        "--workers",
        type=workers_arg,
        default=None,
        metavar="N",
        help="worker processes of the embedded cluster (default: the machine's cores; 0: "
        "serial in this process)",
    )


def make_engine(args: argparse.Namespace) -> Engine:
    """The (not yet started) engine of the parsed ``--workers`` and ``--address``."""
    from stewart_twin.batch.engine import Engine

    return Engine(workers=args.workers, address=args.address)
