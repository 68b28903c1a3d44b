"""Sweep specs (TOML): a population of flights times a set of washouts, validated up front.

A spec names scenarios and washouts, the scenario fields to vary (dotted paths into the scenario
schema of :mod:`stewart_twin.cues.scenario`, validated by its own field table and by
:class:`~stewart_twin.cues.scenario.Scenario` itself) and washout parameter overrides (validated by
the washout's frozen parameter dataclass). :func:`load_spec` checks everything and expands the
spec into a :class:`Plan` before any task starts; a bad spec is one
:class:`~stewart_twin.core.errors.UserError` line naming the file, the field and what is allowed.

Schema::

    name = "uprt-population"       # default: the file stem
    description = "..."            # optional
    seed = 7                       # integer >= 0 (default 0): the sampling seed
    samples = 200                  # optional, 1-100000: Latin hypercube samples per scenario
                                   # over its axes; omitted: the full product of list axes
    scenarios = ["nose_low", "my.toml", "cues.csv"]   # bundled names, TOML or CSV paths
                                   # (relative to this file first, then the working directory)
    washouts = ["classical", "mpc"]                   # registered washout names

    [vary]                         # axes of every JSBSim scenario
    "aircraft.type" = ["737", "A320"]                 # a list: these values
    "aircraft.altitude_ft" = { uniform = [8000, 20000] }    # floats in [lo, hi]
    "turbulence.seed" = { integers = [1, 1000] }      # integers in [lo, hi], inclusive
    "aircraft.weight_lb" = { fraction = [0.2, 0.9] }  # fraction of the field's allowed range;
                                   # for aircraft.weight_lb the range of the flight's aircraft
                                   # type (737 and A320 differ), else the schema range

    [scenario_vary.nose_low]       # axes of one scenario only (by its name), same forms
    "entry.nz_g" = { uniform = [0.0, 0.4] }

    [washout.mpc]                  # parameter overrides of one listed washout; a list of
    q = [[3, 24, 0.01, 0.5, 0.5, 4], [3, 12, 0.01, 0.5, 0.5, 4]]   # values is an axis (for a
    horizon_s = 2.0                # tuple field: a list of lists), a single value is fixed

Axes: any scenario field except ``name``, ``description``, ``upset``, ``washout_rate_hz`` and
``[source]`` (runs use the 100 Hz washout period whatever the scenario says). Ranges and
choices come from :data:`stewart_twin.cues.scenario.SCHEMA`; cross-field rules (weight per
aircraft type, bank beyond 45 deg for the bank upsets) are checked on every expanded flight by
``Scenario`` itself.
CSV scenarios take no flight axes: each is one flight. Sampling: ``samples`` points of a
scrambled Latin hypercube (:class:`scipy.stats.qmc.LatinHypercube`, seeded by ``seed`` and the
scenario's position) per JSBSim scenario, one dimension per axis (a list axis takes the value at
``floor(u * n)``); samples that coincide are flown once. Washout axes are always a full product.
Runs: every flight with every washout variant, in spec order (flight-major).

Run identity: ``run_id`` is a content hash of the flight (every scenario field after the
overrides; a CSV scenario by its file's bytes), the washout name, its full parameter set and the
package version, so ``--resume`` recognises finished runs and a changed input is a new run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from stewart_twin import __version__
from stewart_twin.core.errors import UserError

MAX_SAMPLES: int = 100_000
"""Upper bound of ``samples`` (per scenario)."""
MAX_RUNS: int = 1_000_000
"""A spec expanding to more runs than this is refused."""
FORMS: tuple[str, ...] = ("uniform", "integers", "fraction")
"""Table forms of an axis value (besides a plain list)."""
TOP_KEYS: tuple[str, ...] = (
    "name",
    "description",
    "seed",
    "samples",
    "scenarios",
    "washouts",
    "vary",
    "scenario_vary",
    "washout",
)
"""Allowed top-level keys of a sweep spec."""
NOT_AXES: frozenset[str] = frozenset(
    {"name", "description", "upset", "washout_rate_hz", "source.kind", "source.path"}
)
"""Scenario fields that cannot be varied."""
MAX_SPEC_BYTES: int = 1024 * 1024


# --------------------------------------------------------------------------------------------
# Washouts with parameter sets
# --------------------------------------------------------------------------------------------


def _classical_base() -> Any:
    from stewart_twin.washout.classical import ClassicalParams

    return ClassicalParams()


def _tuned_base() -> Any:
    from stewart_twin.registry import load_tuned_params

    return load_tuned_params()


def _mpc_base() -> Any:
    from stewart_twin.washout.mpc import MPCParams

    return MPCParams()


def _mpc_preview_base() -> Any:
    from stewart_twin.washout.mpc import MPCParams

    return MPCParams(reference="preview")


BASE_PARAMS: dict[str, Callable[[], Any]] = {
    "classical": _classical_base,
    "classical-tuned": _tuned_base,
    "mpc": _mpc_base,
    "mpc-preview": _mpc_preview_base,
}
"""The parameter set each registered washout with parameters starts from (what its registry
factory builds without overrides): the overrides of a spec are validated on it, and the full
set goes into the run's content hash. Every name of
:data:`stewart_twin.registry.PARAMS_TYPES` has an entry (checked by the tests)."""


def washout_names() -> list[str]:
    """Registered washout names (the ones ``stewart-twin run`` accepts)."""
    from stewart_twin import registry

    return registry.washout_names()


# --------------------------------------------------------------------------------------------
# The expanded plan
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Axis:
    """One varied quantity.

    Attributes
    ----------
    column : str
        Dotted name, also the results column (``aircraft.altitude_ft``, ``washout.mpc.q``).
    attr : str
        Scenario attribute (flight axes) or parameter field name (washout axes).
    form : str
        ``list``, ``uniform``, ``integers`` or ``fraction``.
    values : tuple
        The list values (``list``), else ``(lo, hi)``.
    """

    column: str
    attr: str
    form: str
    values: tuple[Any, ...]

    def pick(self, u: float) -> Any:
        """The axis value at ``u`` in [0, 1) (the raw fraction for a ``fraction`` axis)."""
        if self.form == "list":
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        lo, hi = self.values
        if self.form == "integers":
            return int(lo + min(int(u * (hi - lo + 1)), hi - lo))
        return float(lo + u * (hi - lo))


@dataclass(frozen=True)
class Flight:
    """One scenario with its axis values applied: flown once, shared by its runs.

    Attributes
    ----------
    index : int
        Position in the plan.
    flight_id : str
        Content hash of the scenario after overrides (16 hex digits).
    scenario : Scenario
        The validated scenario.
    axes : dict
        Column -> value of every flight axis that applies (absolute values; a fraction axis
        is resolved to the field's unit).
    """

    index: int
    flight_id: str
    scenario: Any
    axes: dict[str, Any]


@dataclass(frozen=True)
class Variant:
    """One washout with one parameter set.

    Attributes
    ----------
    washout : str
        Registered name.
    params : object or None
        Full frozen parameter set (None: the registered washout as is, no parameter table).
    overrides : dict
        The parameters the spec sets (passed to :func:`stewart_twin.registry.make_washout`).
    axes : dict
        Column (``washout.NAME.FIELD``) -> value of every washout axis of this variant.
    """

    washout: str
    params: Any
    overrides: dict[str, Any]
    axes: dict[str, Any]


@dataclass(frozen=True)
class Run:
    """One flight through one washout variant."""

    index: int
    run_id: str
    flight: int
    variant: int


@dataclass(frozen=True)
class Plan:
    """A validated, expanded sweep spec.

    Attributes
    ----------
    name, description : str
    path : Path
        The spec file.
    seed : int
    samples : int or None
    washouts : tuple of str
        Washout names in spec order.
    flights, variants, runs : tuple
        In spec order; ``runs`` is flight-major.
    flight_columns, washout_columns : tuple of str
        Axis columns of the results table, in spec order.
    merged : int
        Samples that coincided with an earlier one and were merged.
    spec_sha256 : str
        Hash of the spec file's bytes.
    """

    name: str
    description: str
    path: Path
    seed: int
    samples: int | None
    washouts: tuple[str, ...]
    flights: tuple[Flight, ...]
    variants: tuple[Variant, ...]
    runs: tuple[Run, ...]
    flight_columns: tuple[str, ...]
    washout_columns: tuple[str, ...]
    merged: int
    spec_sha256: str

    @property
    def axis_columns(self) -> tuple[str, ...]:
        """Every axis column, flight axes first."""
        return self.flight_columns + self.washout_columns


# --------------------------------------------------------------------------------------------
# Hashing
# --------------------------------------------------------------------------------------------


def _canon(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else repr(x)
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, dict):
        return {str(k): _canon(v) for k, v in sorted(x.items())}
    if isinstance(x, list | tuple):
        return [_canon(v) for v in x]
    if isinstance(x, np.generic):
        return _canon(x.item())
    return x


def _digest(obj: Any) -> str:
    text = json.dumps(_canon(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


_FILE_HASHES: dict[Path, str] = {}


def _file_sha(path: Path) -> str:
    if path not in _FILE_HASHES:
        _FILE_HASHES[path] = hashlib.sha256(path.read_bytes()).hexdigest()
    return _FILE_HASHES[path]


def scenario_fingerprint(scenario: Any) -> dict[str, Any]:
    """Every field of a scenario that shapes its cues (a CSV by its bytes; not its path)."""
    d = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)}
    d.pop("path", None)
    if d.get("csv_path") is not None:
        d["csv_path"] = "sha256:" + _file_sha(Path(d["csv_path"]))
    return d


def params_dict(params: Any) -> dict[str, Any] | None:
    """A parameter dataclass as a plain mapping (None stays None)."""
    if params is None:
        return None
    return {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}


def run_id(scenario: Any, washout: str, params: Any) -> str:
    """Content hash (16 hex digits) of a run: flight, washout, parameters, package version."""
    return _digest(
        {
            "scenario": scenario_fingerprint(scenario),
            "washout": washout,
            "params": params_dict(params),
            "version": __version__,
        }
    )


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------


def _tname(v: Any) -> str:
    return {bool: "boolean", str: "string", int: "integer", float: "number", list: "array",
            dict: "table"}.get(type(v), type(v).__name__)  # fmt: skip


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


class _Ctx:
    """Error helper: every message starts with the spec file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, msg: str) -> UserError:
        return UserError(f"{self.path}: {msg}")


def _schema_fields() -> dict[str, Any]:
    """Dotted path -> scenario schema field, for every field that may be varied."""
    from stewart_twin.cues.scenario import SCHEMA

    out = {}
    for sec, keys in SCHEMA.items():
        for key, f in keys.items():
            dotted = f"{sec}.{key}" if sec else key
            if dotted not in NOT_AXES:
                out[dotted] = f
    return out


def _range_text(f: Any) -> str:
    if f.choices is not None:
        return "one of " + ", ".join(f.choices)
    return f"[{f.lo:g}, {f.hi:g}]"


def _check_value(ctx: _Ctx, where: str, f: Any, v: Any) -> Any:
    """One axis value checked against the schema field; returns it in the field's type."""
    if f.kind is str:
        if not isinstance(v, str):
            raise ctx.fail(f"{where} = {v!r}: must be a string ({_range_text(f)})")
        if f.choices is not None and v not in f.choices:
            raise ctx.fail(f"{where} = {v!r} is not {_range_text(f)}")
        return v
    if f.kind is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ctx.fail(f"{where} = {v!r}: must be an integer in {_range_text(f)}")
    elif not _is_num(v):
        raise ctx.fail(f"{where} = {v!r}: must be a number in {_range_text(f)}")
    if f.lo is not None and not (math.isfinite(v) and f.lo <= v <= f.hi):
        raise ctx.fail(f"{where} = {v!r} is out of range {_range_text(f)}")
    return int(v) if f.kind is int else float(v)


def _parse_axis(ctx: _Ctx, table: str, dotted: str, value: Any, fields: dict[str, Any]) -> Axis:
    where = f'{table}."{dotted}"'
    if dotted not in fields:
        raise ctx.fail(f"{where}: unknown scenario field (allowed: {', '.join(sorted(fields))})")
    f = fields[dotted]
    if isinstance(value, list):
        if not value:
            raise ctx.fail(f"{where} = []: an axis needs at least one value (empty population)")
        vals = tuple(_check_value(ctx, f"{where}[{i}]", f, v) for i, v in enumerate(value))
        return Axis(dotted, f.attr, "list", vals)
    if not isinstance(value, dict):
        raise ctx.fail(
            f"{where} = {value!r}: expected a list or one of "
            + ", ".join(f"{{{k} = [lo, hi]}}" for k in FORMS)
        )
    if len(value) != 1 or next(iter(value)) not in FORMS:
        raise ctx.fail(
            f"{where}: expected exactly one of {', '.join(FORMS)}, got {', '.join(value) or '{}'}"
        )
    form, bounds = next(iter(value.items()))
    if not (isinstance(bounds, list) and len(bounds) == 2 and all(map(_is_num, bounds))):
        raise ctx.fail(f"{where}.{form} = {bounds!r}: expected [lo, hi] (two numbers)")
    lo, hi = bounds
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ctx.fail(f"{where}.{form} = {bounds!r}: expected finite lo <= hi")
    if f.kind is str:
        raise ctx.fail(f"{where}: a text field takes a list ({_range_text(f)}), not {form}")
    if form == "fraction":
        if not (0.0 <= lo and hi <= 1.0):
            raise ctx.fail(f"{where}.fraction = {bounds!r}: fractions must be in [0, 1]")
        return Axis(dotted, f.attr, form, (float(lo), float(hi)))
    if form == "integers":
        if not (isinstance(lo, int) and isinstance(hi, int)):
            raise ctx.fail(f"{where}.integers = {bounds!r}: expected two integers")
    elif f.kind is int:
        raise ctx.fail(f"{where}: an integer field takes a list or {{integers = [lo, hi]}}")
    for b in (lo, hi):
        if f.lo is not None and not (f.lo <= b <= f.hi):
            raise ctx.fail(f"{where}.{form} = {bounds!r} is out of range {_range_text(f)}")
    if form == "integers":
        return Axis(dotted, f.attr, form, (int(lo), int(hi)))
    return Axis(dotted, f.attr, form, (float(lo), float(hi)))


def _parse_axes(ctx: _Ctx, table: str, doc: Any, fields: dict[str, Any]) -> list[Axis]:
    if not isinstance(doc, dict):
        raise ctx.fail(f"[{table}] must be a table, got {_tname(doc)}")
    return [_parse_axis(ctx, table, k, v, fields) for k, v in doc.items()]


def _resolve_scenario_arg(ctx: _Ctx, i: int, arg: Any) -> Any:
    from stewart_twin.cues.scenario import load_scenario, resolve_scenario

    if not isinstance(arg, str) or not arg:
        raise ctx.fail(f"scenarios[{i}] = {arg!r}: expected a bundled name or a file path")
    rel = ctx.path.parent / arg
    try:
        if rel.is_file():
            return load_scenario(rel)
        return resolve_scenario(arg)
    except UserError as exc:
        raise ctx.fail(f"scenarios[{i}]: {exc}") from None


def _fraction_range(attr: str, values: dict[str, Any], fields_by_attr: dict[str, Any]) -> tuple:
    """The range a fraction axis spans: per aircraft type for the weight, else the schema's."""
    if attr == "weight_lb":
        from stewart_twin.cues.aircraft.jsbsim_source import AIRCRAFT

        info = AIRCRAFT[values["aircraft"]]
        return info.min_weight_lb, info.max_weight_lb
    f = fields_by_attr[attr]
    return f.lo, f.hi


def _lhs(n: int, d: int, seed: int, stream: int) -> np.ndarray:
    from scipy.stats import qmc

    rng = np.random.default_rng(np.random.SeedSequence([seed, stream]))
    try:
        sampler = qmc.LatinHypercube(d=d, rng=rng)
    except TypeError:  # SciPy < 1.15 calls it seed
        sampler = qmc.LatinHypercube(d=d, seed=rng)
    return sampler.random(n)


def _points(axes: list[Axis], samples: int | None, seed: int, stream: int) -> list[tuple]:
    """Axis values of every sample point (raw fractions for fraction axes)."""
    if not axes:
        return [()]
    if samples is None:
        return list(itertools.product(*(a.values for a in axes)))
    u = _lhs(samples, len(axes), seed, stream)
    return [tuple(a.pick(float(x)) for a, x in zip(axes, row, strict=True)) for row in u]


def _parse_washouts(ctx: _Ctx, names: list[str], doc: Any) -> tuple[list[Variant], list[str]]:
    if not isinstance(doc, dict):
        raise ctx.fail(f"[washout] must be a table of [washout.NAME] tables, got {_tname(doc)}")
    for name in doc:
        if name not in names:
            raise ctx.fail(f"[washout.{name}]: '{name}' is not in washouts ({', '.join(names)})")
    variants: list[Variant] = []
    columns: list[str] = []
    for name in names:
        over = doc.get(name, {})
        if not isinstance(over, dict):
            raise ctx.fail(f"washout.{name} must be a table, got {_tname(over)}")
        base_fn = BASE_PARAMS.get(name)
        if base_fn is None:
            if over:
                raise ctx.fail(
                    f"[washout.{name}]: this washout has no parameter overrides (washouts "
                    f"with parameters: {', '.join(BASE_PARAMS)})"
                )
            variants.append(Variant(name, None, {}, {}))
            continue
        try:
            base = base_fn()
        except FileNotFoundError as exc:
            raise ctx.fail(f"washout {name!r} is not available: {exc}") from None
        fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
        fixed: dict[str, Any] = {}
        axes: list[tuple[str, list[Any]]] = []
        for key, value in over.items():
            where = f"washout.{name}.{key}"
            if key not in fields:
                raise ctx.fail(
                    f"{where}: unknown parameter of {type(base).__name__} (valid: "
                    f"{', '.join(fields)})"
                )
            is_tuple = isinstance(fields[key], tuple)
            if isinstance(value, list) and (
                not is_tuple or (value and all(isinstance(v, list) for v in value))
            ):
                if not value:
                    raise ctx.fail(f"{where} = []: an axis needs at least one value")
                axes.append((key, [tuple(v) if is_tuple else v for v in value]))
            else:
                fixed[key] = tuple(value) if is_tuple and isinstance(value, list) else value
        combos = list(itertools.product(*(vals for _, vals in axes))) if axes else [()]
        for combo in combos:
            over_all = dict(fixed)
            over_all.update({k: v for (k, _), v in zip(axes, combo, strict=True)})
            try:
                params = dataclasses.replace(base, **over_all)
            except (ValueError, TypeError) as exc:
                bad = ", ".join(f"{k} = {v!r}" for k, v in over_all.items())
                raise ctx.fail(f"[washout.{name}] {bad}: {exc}") from None
            vaxes = {f"washout.{name}.{k}": v for (k, _), v in zip(axes, combo, strict=True)}
            variants.append(Variant(name, params, over_all, vaxes))
        columns += [f"washout.{name}.{k}" for k, _ in axes]
    return variants, columns


def load_spec(path: str | Path) -> Plan:
    """Parse, validate and expand a sweep spec.

    Parameters
    ----------
    path : str or Path
        The spec TOML (schema in the module docstring).

    Returns
    -------
    Plan
        Flights, washout variants and runs in spec order.

    Raises
    ------
    UserError
        Missing or malformed file, unknown key, axis, washout or parameter, an out-of-range
        value, an empty population; one line naming the file and the field.
    """
    p = Path(path)
    ctx = _Ctx(p)
    if not p.is_file():
        raise UserError(f"{p}: no such sweep spec file")
    raw = p.read_bytes()
    if len(raw) > MAX_SPEC_BYTES:
        raise ctx.fail(f"file is larger than {MAX_SPEC_BYTES // 2**20} MiB")
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ctx.fail("not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ctx.fail(f"invalid TOML: {exc}") from None
    for key in doc:
        if key not in TOP_KEYS:
            raise ctx.fail(f"unknown key '{key}' (allowed: {', '.join(TOP_KEYS)})")
    name = doc.get("name", p.stem)
    description = doc.get("description", "")
    for key, v in (("name", name), ("description", description)):
        if not isinstance(v, str):
            raise ctx.fail(f"{key} must be a string, got {_tname(v)}")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ctx.fail(f"seed = {seed!r}: must be an integer in [0, 2^63)")
    samples = doc.get("samples")
    if samples is not None and (
        isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES
    ):
        raise ctx.fail(f"samples = {samples!r}: must be an integer in [1, {MAX_SAMPLES}]")

    scen_args = doc.get("scenarios")
    if not isinstance(scen_args, list) or not scen_args:
        raise ctx.fail("scenarios: required, a non-empty list of scenario names or files")
    scenarios = [_resolve_scenario_arg(ctx, i, a) for i, a in enumerate(scen_args)]
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise ctx.fail(f"scenarios: names must be distinct, got {names}")

    w_names = doc.get("washouts")
    if not isinstance(w_names, list) or not w_names:
        raise ctx.fail("washouts: required, a non-empty list of washout names")
    known = washout_names()
    for i, w in enumerate(w_names):
        if w not in known:
            raise ctx.fail(
                f"washouts[{i}] = {w!r}: unknown washout (choose from {', '.join(known)})"
            )
    if len(set(w_names)) != len(w_names):
        raise ctx.fail(f"washouts: names must be distinct, got {w_names}")

    fields = _schema_fields()
    by_attr = {f.attr: f for f in fields.values()}
    common = _parse_axes(ctx, "vary", doc.get("vary", {}), fields)
    per_doc = doc.get("scenario_vary", {})
    if not isinstance(per_doc, dict):
        raise ctx.fail(f"[scenario_vary] must be a table, got {_tname(per_doc)}")
    per: dict[str, list[Axis]] = {}
    for sname, table in per_doc.items():
        if sname not in names:
            raise ctx.fail(f"[scenario_vary.{sname}]: no scenario named '{sname}' in scenarios")
        per[sname] = _parse_axes(ctx, f"scenario_vary.{sname}", table, fields)
    for sname, axes in per.items():
        dup = {a.column for a in axes} & {a.column for a in common}
        if dup:
            raise ctx.fail(f"[scenario_vary.{sname}]: {', '.join(dup)} is already in [vary]")
        csv_s = next(s for s in scenarios if s.name == sname)
        if csv_s.source == "csv" and axes:
            raise ctx.fail(f"[scenario_vary.{sname}]: a CSV scenario takes no flight axes")
    if (common or per) and all(s.source == "csv" for s in scenarios):
        raise ctx.fail("[vary]: CSV scenarios take no flight axes and there is no JSBSim scenario")
    if samples is None:
        for a in common + [a for axes in per.values() for a in axes]:
            if a.form != "list":
                raise ctx.fail(
                    f"axis \"{a.column}\" is {{{a.form} = ...}}, which needs 'samples' "
                    "(without samples the sweep is the full product of list axes)"
                )
    elif not common and not per:
        raise ctx.fail(f"samples = {samples}: there is nothing to sample ([vary] is empty)")

    flights: list[Flight] = []
    seen: set[str] = set()
    merged = 0
    for si, base in enumerate(scenarios):
        axes = [] if base.source == "csv" else common + per.get(base.name, [])
        pts = _points(axes, samples, seed, si) if base.source != "csv" else [()]
        for pi, point in enumerate(pts):
            values = {a.attr: v for a, v in zip(axes, point, strict=True)}
            for a in axes:  # an integers axis on a float field: the field's type (same hash)
                if a.form == "integers" and by_attr[a.attr].kind is float:
                    values[a.attr] = float(values[a.attr])
            direct = {k: v for k, v in values.items() if not any(
                a.attr == k and a.form == "fraction" for a in axes)}  # fmt: skip
            cur = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
            cur.update(direct)
            for a in axes:
                if a.form == "fraction":
                    lo, hi = _fraction_range(a.attr, cur, by_attr)
                    v = lo + values[a.attr] * (hi - lo)
                    cur[a.attr] = int(round(v)) if by_attr[a.attr].kind is int else float(v)
            try:
                scen = dataclasses.replace(base, **{k: cur[k] for k in values})
            except ValueError as exc:
                shown = ", ".join(f"{a.column} = {cur[a.attr]!r}" for a in axes)
                raise ctx.fail(f"scenario {base.name!r}, sample {pi} ({shown}): {exc}") from None
            fid = _digest(scenario_fingerprint(scen))
            if fid in seen:
                merged += 1
                continue
            seen.add(fid)
            flights.append(Flight(len(flights), fid, scen, {a.column: cur[a.attr] for a in axes}))
    variants, w_columns = _parse_washouts(ctx, list(w_names), doc.get("washout", {}))
    n_runs = len(flights) * len(variants)
    if n_runs == 0:
        raise ctx.fail("the spec expands to no runs (empty population)")
    if n_runs > MAX_RUNS:
        raise ctx.fail(f"the spec expands to {n_runs} runs, more than {MAX_RUNS}")
    runs = []
    for fl in flights:
        for vi, var in enumerate(variants):
            rid = run_id(fl.scenario, var.washout, var.params)
            runs.append(Run(len(runs), rid, fl.index, vi))
    if len({r.run_id for r in runs}) != len(runs):
        raise ctx.fail("two runs of the spec are identical (repeated washout parameter values?)")
    f_columns = list(dict.fromkeys(a.column for a in common))
    for sname in names:
        f_columns += [a.column for a in per.get(sname, []) if a.column not in f_columns]
    return Plan(
        name=name,
        description=description,
        path=p.resolve(),
        seed=seed,
        samples=samples,
        washouts=tuple(w_names),
        flights=tuple(flights),
        variants=tuple(variants),
        runs=tuple(runs),
        flight_columns=tuple(f_columns),
        washout_columns=tuple(w_columns),
        merged=merged,
        spec_sha256=hashlib.sha256(raw).hexdigest(),
    )


def make_variant_washout(variant: Variant, cues: Any, dt_s: float) -> Any:
    """The washout of a variant: the registered one with the variant's parameter overrides."""
    from stewart_twin import registry

    return registry.make_washout(variant.washout, cues, dt_s, **variant.overrides)
