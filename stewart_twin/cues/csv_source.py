"""The CSV cue file: flight data from any simulator in, flown scenarios out.

Schema (one header line, then one row per sample, comma separated)::

    t_s,fx_mps2,fy_mps2,fz_mps2,p_rad_s,q_rad_s,r_rad_s[,phi_rad,theta_rad,psi_rad][,extras...]

* ``t_s``: strictly increasing time (s); it need not start at 0 nor be uniform.
* ``f*_mps2``: specific force at the pilot station, body axes x forward, y right, z down
  (m/s^2); level flight reads about ``(0, 0, -9.81)``.
* ``p/q/r_rad_s``: body rates (rad/s), right-wing-down / nose-up / nose-right positive.
* ``phi/theta/psi_rad``: optional Z-Y-X Euler angles (all three or none).
* Any further column is an extra channel: numeric, except ``phase`` (a text label per row).

Every number is finite. :func:`write_cues_csv` writes floats with ``repr`` (shortest exact
round trip) so reading a written file gives bit-identical arrays. Files larger than
:data:`MAX_CSV_BYTES` are refused rather than loaded blindly.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from stewart_twin.core.atomic import write_atomic
from stewart_twin.core.errors import UserError
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.validation import CueProblem, first_problem

REQUIRED_COLUMNS: tuple[str, ...] = (
    "t_s",
    "fx_mps2",
    "fy_mps2",
    "fz_mps2",
    "p_rad_s",
    "q_rad_s",
    "r_rad_s",
)
"""Columns every cue CSV must have."""
EULER_COLUMNS: tuple[str, ...] = ("phi_rad", "theta_rad", "psi_rad")
"""Optional attitude columns (all three or none)."""
PHASE_COLUMN: str = "phase"
"""The one non-numeric column: the recovery-pilot phase label."""

MAX_CSV_BYTES: int = 256 * 1024 * 1024
"""Largest cue CSV read (bytes): 256 MiB, about 2 h of 100 Hz data with extras."""


def read_cues_csv(path: str | Path, *, max_bytes: int = MAX_CSV_BYTES) -> AircraftCues:
    """Read a cue CSV (schema in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    max_bytes : int
        Refuse files larger than this (bytes).

    Returns
    -------
    AircraftCues
        Named after the file stem; extras hold every further numeric column.

    Raises
    ------
    UserError
        Missing file or column, too large a file, a non-numeric / NaN / infinite cell, a short
        row, or a non-increasing time; the message names the file, line and column.
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{p}: no such CSV file")
    size = p.stat().st_size
    if size > max_bytes:
        raise UserError(
            f"{p}: file is {size / 2**20:.1f} MiB, above the {max_bytes / 2**20:.0f} MiB limit "
            "for cue CSVs (split it or decimate it)"
        )
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise UserError(f"{p}: empty file (expected a header {','.join(REQUIRED_COLUMNS)})")
            header = [h.strip() for h in header]
            _check_header(p, header)
            numeric = [i for i, h in enumerate(header) if h != PHASE_COLUMN]
            phase_idx = header.index(PHASE_COLUMN) if PHASE_COLUMN in header else None
            rows: list[list[float]] = []
            lines: list[int] = []
            phases: list[str] = []
            ncol = len(header)
            for row in reader:
                line = reader.line_num
                if not row or all(not c.strip() for c in row):
                    continue  # blank line
                if len(row) != ncol:
                    raise UserError(f"{p}: line {line} has {len(row)} cells, the header has {ncol}")
                vals = []
                for i in numeric:
                    cell = row[i].strip()
                    try:
                        vals.append(float(cell))
                    except ValueError:
                        raise UserError(
                            f"{p}: line {line}, column '{header[i]}': {cell!r} is not a number"
                        ) from None
                rows.append(vals)
                lines.append(line)
                if phase_idx is not None:
                    phases.append(row[phase_idx].strip())
    except UnicodeDecodeError as exc:
        raise UserError(f"{p}: not a UTF-8 text CSV ({exc.reason})") from None
    if len(rows) < 2:
        raise UserError(f"{p}: needs at least 2 data rows, found {len(rows)}")
    data = np.array(rows, dtype=np.float64)
    col = {header[i]: data[:, k] for k, i in enumerate(numeric)}
    euler = np.column_stack([col[c] for c in EULER_COLUMNS]) if EULER_COLUMNS[0] in col else None
    known = set(REQUIRED_COLUMNS) | set(EULER_COLUMNS)
    extras = {h: np.ascontiguousarray(col[h]) for h in header if h not in known and h in col}
    f = np.column_stack([col["fx_mps2"], col["fy_mps2"], col["fz_mps2"]])
    w = np.column_stack([col["p_rad_s"], col["q_rad_s"], col["r_rad_s"]])
    problem = first_problem(col["t_s"], f, w, euler, bounds=None, extras=extras)
    if problem is not None:
        raise UserError(_problem_text(p, problem, lines, col["t_s"]))
    return AircraftCues(
        name=p.stem,
        t_s=np.ascontiguousarray(col["t_s"]),
        f_mps2=f,
        omega_rad_s=w,
        euler_rad=euler,
        extras=extras,
        phase=tuple(phases) if phase_idx is not None else None,
    )


_COLUMNS = {
    "t_s": ("t_s",),
    "f_mps2": REQUIRED_COLUMNS[1:4],
    "omega_rad_s": REQUIRED_COLUMNS[4:7],
    "euler_rad": EULER_COLUMNS,
}


def _problem_text(p: Path, problem: CueProblem, lines: list[int], t: np.ndarray) -> str:
    """A :class:`CueProblem` in the reader's words: file, line, column."""
    k = problem.index
    column = _COLUMNS.get(problem.quantity, (problem.quantity,))[problem.axis]
    where = f"{p}: line {lines[k]}, column '{column}'"
    if not math.isfinite(problem.value):
        return f"{where}: {str(problem.value)!r} is not finite (NaN and inf are not allowed)"
    return (
        f"{where}: time {float(t[k])!r} is not greater than the previous {float(t[k - 1])!r} "
        "(time must be strictly increasing)"
    )


def _check_header(p: Path, header: list[str]) -> None:
    expected = ",".join(REQUIRED_COLUMNS)
    for c in REQUIRED_COLUMNS:
        if c not in header:
            raise UserError(f"{p}: missing column '{c}' (the header must contain {expected})")
    present = [c for c in EULER_COLUMNS if c in header]
    if present and len(present) != 3:
        missing = [c for c in EULER_COLUMNS if c not in header]
        raise UserError(
            f"{p}: Euler columns must be all of {','.join(EULER_COLUMNS)} or none; "
            f"missing {','.join(missing)}"
        )
    seen: set[str] = set()
    for h in header:
        if not h:
            raise UserError(f"{p}: empty column name in the header")
        if h in seen:
            raise UserError(f"{p}: duplicate column '{h}' in the header")
        seen.add(h)


def write_cues_csv(cues: AircraftCues, path: str | Path) -> None:
    """Write cues in the CSV schema, atomically (:func:`~stewart_twin.core.atomic.write_atomic`).

    Column order: the required columns, the Euler angles (if present), the extras in their
    insertion order, then ``phase`` (if present). Floats are written with ``repr`` so that
    :func:`read_cues_csv` returns bit-identical arrays.

    Parameters
    ----------
    cues : AircraftCues
        The time series.
    path : str or Path
        Destination (its directory is created if missing).
    """
    p = Path(path)
    for name in cues.extras:
        if name in REQUIRED_COLUMNS or name in EULER_COLUMNS or name == PHASE_COLUMN:
            raise ValueError(f"extra channel name {name!r} clashes with a schema column")
        if "," in name or not name.strip():
            raise ValueError(f"extra channel name {name!r} is not a valid CSV column name")
    header = list(REQUIRED_COLUMNS)
    cols = [cues.t_s, *cues.f_mps2.T, *cues.omega_rad_s.T]
    if cues.euler_rad is not None:
        header += list(EULER_COLUMNS)
        cols += list(cues.euler_rad.T)
    header += list(cues.extras)
    cols += [np.asarray(v, dtype=np.float64) for v in cues.extras.values()]
    n = len(cues)
    for name, c in zip(header, cols, strict=True):
        if c.shape != (n,):
            raise ValueError(f"column {name} has shape {c.shape}, expected ({n},)")
    problem = first_problem(
        cues.t_s, cues.f_mps2, cues.omega_rad_s, cues.euler_rad, bounds=None, extras=cues.extras
    )
    if problem is not None:
        column = _COLUMNS.get(problem.quantity, (problem.quantity,))[problem.axis]
        raise ValueError(f"column {column} has non-finite values (sample {problem.index})")
    phase = cues.phase
    if phase is not None:
        if len(phase) != n:
            raise ValueError(f"phase has {len(phase)} labels, expected {n}")
        if any(("," in s or "\n" in s or '"' in s) for s in phase):
            raise ValueError("phase labels must not contain commas, quotes or newlines")
        header.append(PHASE_COLUMN)
    table = np.column_stack(cols).tolist()  # Python floats: repr is the exact shortest form
    lines = [",".join(header) + "\n"]
    if phase is None:
        lines += [",".join(map(repr, row)) + "\n" for row in table]
    else:
        lines += [
            ",".join(map(repr, row)) + "," + ph + "\n" for row, ph in zip(table, phase, strict=True)
        ]
    write_atomic(p, "".join(lines))
