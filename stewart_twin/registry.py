"""The named washouts the command line, the batch engine and the studies know.

One explicit table: a name maps to a factory ``factory(cues, dt_s) -> Washout`` that gets the
whole cue record (for the preview MPC and the offline optimal bound). Factories import their
washout when called, so naming a washout costs nothing until it runs; nothing registers itself by
being imported. :func:`register_washout` is for callers (tests, studies) that add their own.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from stewart_twin.core.errors import UserError

if TYPE_CHECKING:
    from stewart_twin.cues.base import AircraftCues
    from stewart_twin.washout.base import Washout
    from stewart_twin.washout.classical import ClassicalParams

DEFAULT_WASHOUT_DT_S: float = 0.01
"""Washout rate (s): 100 Hz."""

TUNED_PATH: Path = Path(__file__).resolve().parent / "washout" / "data" / "classical_tuned.json"
"""The shipped ``classical-tuned`` parameter set (written by ``stewart-twin tune``)."""

WashoutFactory = Callable[["AircraftCues", float], "Washout"]
"""``factory(cues, dt_s) -> Washout``."""


def load_tuned_params(path: Path | None = None) -> ClassicalParams:
    """The ``classical-tuned`` parameter set stored at ``path`` (default :data:`TUNED_PATH`).

    Raises
    ------
    FileNotFoundError
        If the file is missing (run ``stewart-twin tune``).
    """
    from stewart_twin.washout.classical import ClassicalParams

    doc = json.loads(Path(path or TUNED_PATH).read_text())
    return ClassicalParams.from_dict(doc["params"])


def _classical(cues: AircraftCues, dt_s: float, **params: Any) -> Washout:
    from stewart_twin.washout.classical import ClassicalParams, ClassicalWashout

    return ClassicalWashout(ClassicalParams(**params), dt_s=dt_s)


def _classical_tuned(cues: AircraftCues, dt_s: float, **params: Any) -> Washout:
    import dataclasses

    from stewart_twin.washout.classical import ClassicalWashout

    return ClassicalWashout(dataclasses.replace(load_tuned_params(), **params), dt_s=dt_s)


def _mpc(cues: AircraftCues, dt_s: float, **params: Any) -> Washout:
    from stewart_twin.washout.mpc import MPCParams, MPCWashout

    return MPCWashout(MPCParams(**params), dt_s=dt_s)


def _mpc_preview(cues: AircraftCues, dt_s: float, **params: Any) -> Washout:
    from stewart_twin.washout.mpc import MPCParams, MPCWashout

    return MPCWashout(MPCParams(reference="preview", **params), dt_s=dt_s, preview=cues)


def _optimal(cues: AircraftCues, dt_s: float, **params: Any) -> Washout:
    from stewart_twin.analysis.optimal import OptimalWashout

    return OptimalWashout(cues, dt_s=dt_s, **params)


WASHOUTS: dict[str, WashoutFactory] = {
    "classical": _classical,
    "classical-tuned": _classical_tuned,
    "mpc": _mpc,
    "mpc-preview": _mpc_preview,
    "optimal": _optimal,
}
"""Named washouts. ``mpc-preview`` is the MPC with the recorded future as its reference, and
``optimal`` the whole-scenario optimum with the future known: bounds for a causal washout, not
real-time washouts."""

COMPARE_WASHOUTS: list[str] = ["classical", "classical-tuned", "mpc", "mpc-preview", "optimal"]
"""What ``stewart-twin compare`` runs by default, in report order."""

PARAMS_TYPES: dict[str, str] = {
    "classical": "ClassicalParams",
    "classical-tuned": "ClassicalParams",
    "mpc": "MPCParams",
    "mpc-preview": "MPCParams",
}
"""The frozen parameter dataclass a washout's overrides are validated against."""


def washout_names() -> list[str]:
    """All registered washout names, sorted."""
    return sorted(WASHOUTS)


def compare_washouts() -> list[str]:
    """The default ``compare`` washouts, in report order."""
    return list(COMPARE_WASHOUTS)


def register_washout(name: str, factory: WashoutFactory, compare: bool = False) -> None:
    """Make a washout available by ``name`` (and, with ``compare``, in the default compare)."""
    WASHOUTS[name] = factory
    if compare and name not in COMPARE_WASHOUTS:
        COMPARE_WASHOUTS.append(name)


def make_washout(
    name: str, cues: AircraftCues, dt_s: float = DEFAULT_WASHOUT_DT_S, **params: Any
) -> Washout:
    """Instantiate the washout registered as ``name``, with parameter overrides ``params``.

    Raises
    ------
    UserError
        Unknown name.
    """
    try:
        factory = WASHOUTS[name]
    except KeyError:
        raise UserError(
            f"unknown washout {name!r}; choose one of {', '.join(sorted(WASHOUTS))}"
        ) from None
    return factory(cues, dt_s, **params)
