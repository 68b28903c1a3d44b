"""OMCT files: ``omct.json`` (write and read back) and fidelity-boundary files (read).

The published OMCT fidelity boundaries (Hosman & Advani 2016, ICAO Doc 9625 Ed. 4) are not
built in (see :mod:`stewart_twin.analysis.omct` and docs/design-notes.md). A boundary file can be
supplied::

    {"source": "where the numbers come from",
     "tests": {"1": {"frequencies_rad_s": [...], "gain_min": [...], "gain_max": [...],
                     "phase_min_deg": [...], "phase_max_deg": [...]}}}

Any of the four bound lists may be omitted for a test.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.analysis.omct import OmctResult
from stewart_twin.core.atomic import write_atomic
from stewart_twin.core.errors import UserError

F64 = NDArray[np.float64]

__all__ = [
    "Boundaries",
    "FidelityBoundary",
    "load_boundaries",
    "load_omct_json",
    "write_omct_json",
]


def write_omct_json(result: OmctResult, path: str | os.PathLike[str]) -> Path:
    """Write ``result.to_dict()`` to ``path`` atomically; returns the path."""
    return write_atomic(path, json.dumps(result.to_dict(), indent=1) + "\n")


def load_omct_json(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read an ``omct.json`` back as a mapping (UserError when unreadable)."""
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{p}: not a readable omct.json ({exc})") from None
    if not isinstance(data, dict) or "tests" not in data or "frequencies_rad_s" not in data:
        raise UserError(f"{p}: not an omct.json (missing 'tests' or 'frequencies_rad_s')")
    return data


@dataclass(frozen=True)
class FidelityBoundary:
    """Gain and phase band of one test (each bound optional, same length as the frequencies)."""

    frequencies_rad_s: F64
    gain_min: F64 | None
    gain_max: F64 | None
    phase_min_deg: F64 | None
    phase_max_deg: F64 | None


@dataclass(frozen=True)
class Boundaries:
    """Fidelity boundaries per test number, with their documented source."""

    source: str
    tests: dict[int, FidelityBoundary]


def load_boundaries(path: str | os.PathLike[str]) -> Boundaries:
    """Read a boundary file (format in the module docstring).

    Raises
    ------
    UserError
        Missing file, bad JSON, or a malformed entry (message names the test and field).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{p}: no such boundary file") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{p}: not a readable JSON file ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("tests"), dict):
        raise UserError(f"{p}: needs an object with 'source' and 'tests'")
    source = str(data.get("source", "unspecified"))
    tests: dict[int, FidelityBoundary] = {}
    for key, entry in data["tests"].items():
        try:
            number = int(key)
        except ValueError:
            raise UserError(f"{p}: test key {key!r} is not a test number 1-10") from None
        if not 1 <= number <= 10 or not isinstance(entry, dict):
            raise UserError(f"{p}: test {key!r}: need a number 1-10 mapping to an object")
        try:
            freq = np.asarray(entry["frequencies_rad_s"], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise UserError(
                f"{p}: test {number}: 'frequencies_rad_s' missing or not numbers"
            ) from None
        if freq.ndim != 1 or freq.size < 2 or np.any(freq <= 0.0):
            raise UserError(f"{p}: test {number}: 'frequencies_rad_s' needs >= 2 values > 0")
        bounds: dict[str, F64 | None] = {}
        for name in ("gain_min", "gain_max", "phase_min_deg", "phase_max_deg"):
            if name not in entry:
                bounds[name] = None
                continue
            try:
                arr = np.asarray(entry[name], dtype=float)
            except (TypeError, ValueError):
                raise UserError(f"{p}: test {number}: {name!r} is not a list of numbers") from None
            if arr.shape != freq.shape:
                raise UserError(
                    f"{p}: test {number}: {name!r} has {arr.size} values, "
                    f"'frequencies_rad_s' has {freq.size}"
                )
            bounds[name] = arr
        tests[number] = FidelityBoundary(freq, **bounds)
    return Boundaries(source, tests)
