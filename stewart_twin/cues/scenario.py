"""Scenario files (``scenarios/*.toml``): schema, validation, and the cues they produce.

A scenario is either flown in JSBSim (``[source] kind = "jsbsim"``, the default) or read from a
cue CSV (``kind = "csv"``, ``path`` relative to the TOML). Wherever a scenario is expected, a
bare ``.csv`` file is accepted too (a CSV-source scenario with default settings).

Schema (every key optional unless noted; units in the key names)::

    name = "nose_low"              # default: the file stem
    description = "..."
    upset = "nose_low"             # jsbsim: required; nose_low | nose_high | bank_nose_low |
                                   #   bank_nose_high (the FAA four) | level (hold level flight
                                   #   after the lead-in) | wake (level, then a [wake] encounter)
    duration_s = 45.0              # jsbsim: 5-600 (default 60); csv: optional crop
    washout_rate_hz = 100.0        # 10-1000

    [source]
    kind = "jsbsim"                # jsbsim | csv
    path = "flight.csv"            # csv only, relative to this file

    [aircraft]
    type = "737"                   # 737 | A320
    weight_lb = 130000.0           # 737: 107000-139000, A320: 141000-172000
    altitude_ft = 12000.0          # 1000-41000; 3000-41000 for the FAA upsets
    speed_kcas = 250.0             # 150-340
    heading_deg = 90.0             # 0-360

    [entry]
    mode = "fly-in"                # fly-in | direct (direct: FAA upsets only)
    lead_in_s = 2.0                # trimmed level flight before a fly-in entry
    nz_g = 0.2                     # load factor of the pitch entry
    bank_deg = 0.0                 # bank of the roll entry (sign: direction); |.| > 45 for bank_*
    pitch_deg = 26.0               # bank_nose_high: pitch at which the roll-in starts
    roll_nz_g = 1.0                # load factor while rolling in
    roll_rate_deg_s = 10.0
    timeout_s = 30.0
    direct_theta_deg = -20.0       # attitude of the direct entry
    direct_phi_deg = 0.0

    [recovery]
    recognition_delay_s = 1.5
    max_pull_g = 2.0               # 1.2-2.5
    unload_g = 0.5
    max_bank_nose_high_deg = 60.0
    roll_rate_deg_s = 15.0
    alpha_max_deg = 11.0
    target_speed_kcas = 250.0      # default: aircraft.speed_kcas

    [turbulence]
    model = "gusts"                # gusts (own smooth gusts) | dryden | tustin (JSBSim's
                                   #   MIL-F-8785C models; see cues.aircraft.disturbances)
    seed = 1                       # gusts: 0-2**63-1; dryden / tustin: 1-2147483646
    sigma_fps = 3.0                # gusts only: 0-20 (default 3), 0 switches them off
    tau_s = 1.5                    # gusts only: 0.1-20 (default 1.5)
    severity = "moderate"          # dryden / tustin, required: light | moderate | severe
                                   #   (probability of exceedance 1e-2 | 1e-3 | 1e-5)
    wind_20ft_kt = 30.0            # dryden / tustin: 0-60, wind 20 ft above ground that sets
                                   #   the intensity below 2000 ft AGL (default 15 | 30 | 45)

    [wake]                         # upset = "wake" only; every key optional
    t_s = 10.0                     # start of the encounter: 0-600 (default 10)
    duration_s = 2.0               # length of the sin^2 pulse: 0.5-10 (default 2)
    roll_moment_ftlb = 1.0e6       # peak rolling moment (ft lbf), > 0 rolls right: |.| <= 5e6
    downwash_fps = 10.0            # peak vertical wind (ft/s), > 0 down: -40 to 40
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stewart_twin.core.errors import ConvergenceError, SimulationError, UserError
from stewart_twin.core.resources import SCENARIOS_DIR
from stewart_twin.cues import AircraftCues
from stewart_twin.cues.aircraft.disturbances import (
    DEFAULT_WAKE,
    JSBSIM_SEED_RANGE,
    SEVERITY_INDEX,
    TURBULENCE_MODELS,
)
from stewart_twin.cues.aircraft.jsbsim_source import AIRCRAFT
from stewart_twin.cues.aircraft.pilot import (
    ENTRY_MODES,
    FAA_BANK_DEG,
    FLIGHT_KINDS,
    UPSET_KINDS,
    PilotConfig,
)
from stewart_twin.cues.validation import check_sample_interval

FAA_SCENARIOS: tuple[str, ...] = ("nose_low", "nose_high", "bank_nose_low", "bank_nose_high")
"""The four FAA upset scenarios bundled in ``scenarios/``."""
SOURCE_KINDS: tuple[str, ...] = ("jsbsim", "csv")


@dataclass(frozen=True)
class _Field:
    attr: str
    kind: type  # float, int or str
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None


_F = _Field
# The pilot's defaults live in PilotConfig only; the schema and Scenario read them from there.
_MISSING = dataclasses.MISSING
_PILOT = {f.name: f.default for f in dataclasses.fields(PilotConfig) if f.default is not _MISSING}
SCHEMA: dict[str, dict[str, _Field]] = {
    "": {
        "name": _F("name", str, ""),
        "description": _F("description", str, ""),
        "upset": _F("upset", str, None, choices=FLIGHT_KINDS),
        "duration_s": _F("duration_s", float, None, 5.0, 600.0),
        "washout_rate_hz": _F("washout_rate_hz", float, 100.0, 10.0, 1000.0),
    },
    "source": {
        "kind": _F("source", str, "jsbsim", choices=SOURCE_KINDS),
        "path": _F("csv_path", str, None),
    },
    "aircraft": {
        "type": _F("aircraft", str, "737", choices=tuple(AIRCRAFT)),
        "weight_lb": _F("weight_lb", float, 130_000.0, 107_000.0, 172_000.0),
        "altitude_ft": _F("altitude_ft", float, 12_000.0, 1_000.0, 41_000.0),
        "speed_kcas": _F("speed_kcas", float, 250.0, 150.0, 340.0),
        "heading_deg": _F("heading_deg", float, 90.0, 0.0, 360.0),
    },
    "entry": {
        "mode": _F("entry_mode", str, _PILOT["entry_mode"], choices=ENTRY_MODES),
        "lead_in_s": _F("lead_in_s", float, _PILOT["lead_in_s"], 0.0, 60.0),
        "nz_g": _F("entry_nz_g", float, _PILOT["entry_nz_g"], -0.5, 2.5),
        "bank_deg": _F("entry_bank_deg", float, _PILOT["entry_bank_deg"], -90.0, 90.0),
        "pitch_deg": _F("entry_pitch_deg", float, _PILOT["entry_pitch_deg"], 0.0, 60.0),
        "roll_nz_g": _F("entry_roll_nz_g", float, _PILOT["entry_roll_nz_g"], 0.0, 2.5),
        "roll_rate_deg_s": _F(
            "entry_roll_rate_deg_s", float, _PILOT["entry_roll_rate_deg_s"], 1.0, 40.0
        ),
        "timeout_s": _F("entry_timeout_s", float, _PILOT["entry_timeout_s"], 1.0, 120.0),
        "direct_theta_deg": _F("direct_theta_deg", float, 0.0, -60.0, 60.0),
        "direct_phi_deg": _F("direct_phi_deg", float, 0.0, -90.0, 90.0),
    },
    "recovery": {
        "recognition_delay_s": _F(
            "recognition_delay_s", float, _PILOT["recognition_delay_s"], 0.0, 10.0
        ),
        "max_pull_g": _F("max_pull_g", float, _PILOT["max_pull_g"], 1.2, 2.5),
        "unload_g": _F("unload_g", float, _PILOT["unload_g"], 0.0, 1.0),
        "max_bank_nose_high_deg": _F(
            "max_bank_nose_high_deg", float, _PILOT["max_bank_nose_high_deg"], 0.0, 90.0
        ),
        "roll_rate_deg_s": _F(
            "recovery_roll_rate_deg_s", float, _PILOT["recovery_roll_rate_deg_s"], 1.0, 40.0
        ),
        "alpha_max_deg": _F("alpha_max_deg", float, _PILOT["alpha_max_deg"], 2.0, 20.0),
        "target_speed_kcas": _F("target_speed_kcas", float, None, 150.0, 340.0),
    },
    "turbulence": {
        "model": _F("turbulence_model", str, "gusts", choices=TURBULENCE_MODELS),
        "seed": _F("turbulence_seed", int, 0, 0, 2**63 - 1),
        "sigma_fps": _F("turbulence_sigma_fps", float, None, 0.0, 20.0),
        "tau_s": _F("turbulence_tau_s", float, None, 0.1, 20.0),
        "severity": _F("turbulence_severity", str, None, choices=tuple(SEVERITY_INDEX)),
        "wind_20ft_kt": _F("turbulence_wind_20ft_kt", float, None, 0.0, 60.0),
    },
    "wake": {
        "t_s": _F("wake_t_s", float, None, 0.0, 600.0),
        "duration_s": _F("wake_duration_s", float, None, 0.5, 10.0),
        "roll_moment_ftlb": _F("wake_roll_moment_ftlb", float, None, -5.0e6, 5.0e6),
        "downwash_fps": _F("wake_downwash_fps", float, None, -40.0, 40.0),
    },
}
"""TOML section -> key -> field spec; ``""`` is the top level."""

FAA_MIN_ALTITUDE_FT: float = 3_000.0
"""Lowest start altitude of an FAA upset (ft): the recoveries lose up to about 2000 ft."""
_WAKE_KEYS: tuple[str, ...] = ("t_s", "duration_s", "roll_moment_ftlb", "downwash_fps")

_BY_ATTR: dict[str, tuple[str, _Field]] = {
    f.attr: (f"{sec}.{key}" if sec else key, f) for sec, keys in SCHEMA.items()
    for key, f in keys.items()
}  # fmt: skip


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the TOML schema and ranges).

    Field names are the TOML keys with their section where ambiguous (``entry_nz_g``,
    ``recovery_roll_rate_deg_s``, ``turbulence_seed``, ``wake_t_s`` ...); ``source`` is the
    source kind; ``csv_path`` is absolute; ``path`` is the TOML (or CSV) the scenario came from.
    None means "not given": ``target_speed_kcas`` defaults to ``speed_kcas``, the gusts to
    ``sigma_fps = 3``, ``tau_s = 1.5``, a wake to
    :data:`~stewart_twin.cues.aircraft.disturbances.DEFAULT_WAKE`; ``duration_s`` of a CSV
    scenario may be None (the whole file). Bad values raise ValueError naming the TOML field
    and its range.
    """

    name: str
    description: str = ""
    upset: str | None = None
    duration_s: float | None = None
    washout_rate_hz: float = 100.0
    source: str = "jsbsim"
    csv_path: Path | None = None
    aircraft: str = "737"
    weight_lb: float = 130_000.0
    altitude_ft: float = 12_000.0
    speed_kcas: float = 250.0
    heading_deg: float = 90.0
    entry_mode: str = _PILOT["entry_mode"]
    lead_in_s: float = _PILOT["lead_in_s"]
    entry_nz_g: float = _PILOT["entry_nz_g"]
    entry_bank_deg: float = _PILOT["entry_bank_deg"]
    entry_pitch_deg: float = _PILOT["entry_pitch_deg"]
    entry_roll_nz_g: float = _PILOT["entry_roll_nz_g"]
    entry_roll_rate_deg_s: float = _PILOT["entry_roll_rate_deg_s"]
    entry_timeout_s: float = _PILOT["entry_timeout_s"]
    direct_theta_deg: float = 0.0
    direct_phi_deg: float = 0.0
    recognition_delay_s: float = _PILOT["recognition_delay_s"]
    max_pull_g: float = _PILOT["max_pull_g"]
    unload_g: float = _PILOT["unload_g"]
    max_bank_nose_high_deg: float = _PILOT["max_bank_nose_high_deg"]
    recovery_roll_rate_deg_s: float = _PILOT["recovery_roll_rate_deg_s"]
    alpha_max_deg: float = _PILOT["alpha_max_deg"]
    target_speed_kcas: float | None = None
    turbulence_model: str = "gusts"
    turbulence_seed: int = 0
    turbulence_sigma_fps: float | None = None
    turbulence_tau_s: float | None = None
    turbulence_severity: str | None = None
    turbulence_wind_20ft_kt: float | None = None
    wake_t_s: float | None = None
    wake_duration_s: float | None = None
    wake_roll_moment_ftlb: float | None = None
    wake_downwash_fps: float | None = None
    path: Path | None = None

    def __post_init__(self) -> None:
        for attr, (key, f) in _BY_ATTR.items():
            v = getattr(self, attr)
            if v is None:
                continue
            if f.choices is not None and v not in f.choices:
                raise ValueError(f"{key} = {v!r} is not one of {', '.join(f.choices)}")
            if f.lo is not None and f.kind in (float, int):
                if isinstance(v, bool) or not isinstance(v, int | float):
                    raise ValueError(f"{key} must be a number, got {type(v).__name__}")
                if not (math.isfinite(v) and f.lo <= v <= f.hi):
                    raise ValueError(f"{key} = {v!r} is out of range [{f.lo:g}, {f.hi:g}]")
        if self.source == "csv":
            if self.csv_path is None:
                raise ValueError("source.path is required when source.kind = 'csv'")
            return
        if self.csv_path is not None:
            raise ValueError("source.path is only allowed with source.kind = 'csv'")
        if self.upset is None:
            raise ValueError(f"upset is required for a jsbsim scenario ({', '.join(FLIGHT_KINDS)})")
        faa = self.upset in UPSET_KINDS
        if faa and self.altitude_ft < FAA_MIN_ALTITUDE_FT:
            raise ValueError(
                f"aircraft.altitude_ft = {self.altitude_ft:g} is out of range "
                f"[{FAA_MIN_ALTITUDE_FT:g}, 41000] for an FAA upset"
            )
        if not faa and self.entry_mode == "direct":
            raise ValueError(
                f"entry.mode = 'direct' needs an FAA upset, not upset = {self.upset!r}"
            )
        self._check_turbulence()
        self._check_wake()
        info = AIRCRAFT[self.aircraft]
        if not info.min_weight_lb <= self.weight_lb <= info.max_weight_lb:
            raise ValueError(
                f"aircraft.weight_lb = {self.weight_lb:g} is out of range "
                f"[{info.min_weight_lb:g}, {info.max_weight_lb:g}] for the {self.aircraft}"
            )
        if self.upset.startswith("bank") and abs(self.entry_bank_deg) <= FAA_BANK_DEG:
            raise ValueError(
                f"entry.bank_deg = {self.entry_bank_deg:g} must exceed {FAA_BANK_DEG:g} deg in "
                f"magnitude for a {self.upset} scenario"
            )

    def _check_turbulence(self) -> None:
        model = self.turbulence_model
        if model == "gusts":
            for key in ("severity", "wind_20ft_kt"):
                if getattr(self, f"turbulence_{key}") is not None:
                    raise ValueError(
                        f"turbulence.{key} applies only to model = 'dryden' or 'tustin', "
                        f"not {model!r}"
                    )
            return
        for key in ("sigma_fps", "tau_s"):
            if getattr(self, f"turbulence_{key}") is not None:
                raise ValueError(f"turbulence.{key} applies only to model = 'gusts', not {model!r}")
        if self.turbulence_severity is None:
            raise ValueError(
                f"turbulence.severity is required for model = {model!r} "
                f"({', '.join(SEVERITY_INDEX)})"
            )
        lo, hi = JSBSIM_SEED_RANGE
        if not lo <= self.turbulence_seed <= hi:
            raise ValueError(
                f"turbulence.seed = {self.turbulence_seed} is out of range [{lo}, {hi}] for "
                f"model = {model!r}"
            )

    def _check_wake(self) -> None:
        given = [k for k in _WAKE_KEYS if getattr(self, f"wake_{k}") is not None]
        if self.upset != "wake":
            if given:
                raise ValueError(f"wake.{given[0]} applies only to upset = 'wake'")
            return
        start = self.wake.t_s + self.recognition_delay_s
        if start >= self.effective_duration_s:
            raise ValueError(
                f"wake.t_s + recovery.recognition_delay_s = {start:g} s must be before the end "
                f"of the flight (duration_s = {self.effective_duration_s:g})"
            )

    @property
    def wake(self):  # -> WakeEncounter | None
        """The encounter of ``upset = "wake"`` (a ``disturbances.WakeEncounter``), else None."""
        if self.upset != "wake":
            return None
        return dataclasses.replace(
            DEFAULT_WAKE,
            **{k: getattr(self, f"wake_{k}") for k in _WAKE_KEYS
               if getattr(self, f"wake_{k}") is not None},
        )  # fmt: skip

    @property
    def effective_duration_s(self) -> float | None:
        """Duration of a flown scenario (default 60 s), or the CSV crop (None: whole file)."""
        if self.duration_s is None and self.source == "jsbsim":
            return 60.0
        return self.duration_s

    @property
    def dt_s(self) -> float:
        """Washout step ``1 / washout_rate_hz`` (s)."""
        return 1.0 / self.washout_rate_hz


# --- loading ---------------------------------------------------------------------------------


def list_scenarios() -> list[Path]:
    """The bundled ``scenarios/*.toml``, sorted by name."""
    return sorted(SCENARIOS_DIR.glob("*.toml"))


MAX_TOML_BYTES: int = 1024 * 1024
"""Scenario TOMLs larger than this (1 MiB; real ones are under 2 KiB) are refused unread."""


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario TOML, or wrap a bare ``.csv`` as a CSV-source scenario.

    Raises
    ------
    UserError
        Missing file, TOML syntax error, unknown section or key, wrong type or out-of-range
        value; the message names the file and the field.
    """
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{p}: no such scenario file")
    if p.suffix.lower() == ".csv":
        return Scenario(name=p.stem, source="csv", csv_path=p.resolve(), path=p.resolve())
    size = p.stat().st_size
    if size > MAX_TOML_BYTES:
        raise UserError(
            f"{p}: file is {size / 2**20:.1f} MiB, above the {MAX_TOML_BYTES // 2**20} MiB "
            "limit for scenario TOMLs (is it really a scenario file?)"
        )
    try:
        with p.open("rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{p}: invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise UserError(f"{p}: not a UTF-8 text file") from None
    kwargs: dict[str, Any] = {}
    for sec_key, value in doc.items():
        if isinstance(value, dict):
            if sec_key not in SCHEMA or not sec_key:
                raise UserError(
                    f"{p}: unknown section [{sec_key}] (allowed: "
                    f"{', '.join('[' + s + ']' for s in SCHEMA if s)})"
                )
            for key, v in value.items():
                kwargs.update(_convert(p, sec_key, key, v))
        else:
            kwargs.update(_convert(p, "", sec_key, value))
    kwargs.setdefault("name", p.stem)
    if not kwargs["name"]:
        kwargs["name"] = p.stem
    if "csv_path" in kwargs:
        csv_path = Path(kwargs["csv_path"])
        kwargs["csv_path"] = (
            (p.parent / csv_path).resolve() if not csv_path.is_absolute() else csv_path
        )
        if kwargs.get("source") == "csv" and not kwargs["csv_path"].is_file():
            raise UserError(f"{p}: source.path = {csv_path} -> {kwargs['csv_path']}: no such file")
    try:
        return Scenario(path=p.resolve(), **kwargs)
    except ValueError as exc:
        raise UserError(f"{p}: {exc}") from None


def _convert(p: Path, section: str, key: str, value: Any) -> dict[str, Any]:
    fields = SCHEMA[section]
    where = f"{section}.{key}" if section else key
    if key not in fields:
        scope = f"[{section}]" if section else "the top level"
        raise UserError(f"{p}: unknown key '{where}' (allowed in {scope}: {', '.join(fields)})")
    f = fields[key]
    if f.kind is str:
        if not isinstance(value, str):
            raise UserError(f"{p}: {where} must be a string, got {_tname(value)} {value!r}")
        return {f.attr: value}
    if f.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{p}: {where} must be an integer, got {_tname(value)} {value!r}")
        return {f.attr: value}
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UserError(f"{p}: {where} must be a number, got {_tname(value)} {value!r}")
    return {f.attr: float(value)}


def _tname(v: Any) -> str:
    return {bool: "boolean", str: "string", int: "integer", float: "number", list: "array",
            dict: "table"}.get(type(v), type(v).__name__)  # fmt: skip


def resolve_scenario(arg: str | Path) -> Scenario:
    """A scenario from a command-line argument: a ``.toml`` / ``.csv`` path or a bundled name.

    A file wins over a bundled name; a folder that happens to carry a bundled name (an output folder
    named after the scenario) does not hide the bundled scenario.

    Raises
    ------
    UserError
        If ``arg`` is neither an existing file nor a bundled scenario name.
    """
    p = Path(arg)
    if p.is_file():
        return load_scenario(p)
    bundled = SCENARIOS_DIR / f"{arg}.toml"
    if bundled.is_file():
        return load_scenario(bundled)
    if p.is_dir():
        raise UserError(f"scenario {str(arg)!r} is a folder, expected a .toml or .csv file")
    names = ", ".join(q.stem for q in list_scenarios())
    raise UserError(f"{arg}: no such scenario file or bundled scenario (bundled: {names})")


# --- producing cues --------------------------------------------------------------------------


def flight_setup(scenario: Scenario):  # -> FlightSetup (import kept local)
    """The :class:`~stewart_twin.cues.aircraft.flight.FlightSetup` of a JSBSim scenario."""
    from stewart_twin.cues.aircraft.flight import FlightSetup
    from stewart_twin.cues.aircraft.pilot import PilotConfig

    if scenario.source != "jsbsim":
        raise ValueError(f"{scenario.name}: not a JSBSim scenario")
    s = scenario
    pilot = PilotConfig(
        upset=s.upset,
        entry_mode=s.entry_mode,
        target_speed_kcas=s.target_speed_kcas if s.target_speed_kcas is not None else s.speed_kcas,
        lead_in_s=s.lead_in_s,
        entry_nz_g=s.entry_nz_g,
        entry_bank_deg=s.entry_bank_deg,
        entry_pitch_deg=s.entry_pitch_deg,
        entry_roll_nz_g=s.entry_roll_nz_g,
        entry_roll_rate_deg_s=s.entry_roll_rate_deg_s,
        entry_timeout_s=s.entry_timeout_s,
        recognition_delay_s=s.recognition_delay_s,
        max_pull_g=s.max_pull_g,
        unload_g=s.unload_g,
        max_bank_nose_high_deg=s.max_bank_nose_high_deg,
        recovery_roll_rate_deg_s=s.recovery_roll_rate_deg_s,
        alpha_max_deg=s.alpha_max_deg,
        wake_onset_s=s.wake.t_s if s.wake is not None else 0.0,
    )
    return FlightSetup(
        name=s.name,
        aircraft=s.aircraft,
        weight_lb=s.weight_lb,
        altitude_ft=s.altitude_ft,
        speed_kcas=s.speed_kcas,
        heading_deg=s.heading_deg,
        duration_s=s.effective_duration_s,
        pilot=pilot,
        direct_theta_deg=s.direct_theta_deg,
        direct_phi_deg=s.direct_phi_deg,
        turbulence_seed=s.turbulence_seed,
        turbulence_sigma_fps=3.0 if s.turbulence_sigma_fps is None else s.turbulence_sigma_fps,
        turbulence_tau_s=1.5 if s.turbulence_tau_s is None else s.turbulence_tau_s,
        turbulence_model=s.turbulence_model,
        turbulence_severity=s.turbulence_severity,
        turbulence_wind_20ft_kt=s.turbulence_wind_20ft_kt,
        wake=s.wake,
    )


def fly_scenario(scenario: Scenario):  # -> FlightResult
    """Fly a JSBSim scenario at the flight-model rate (memoised; arrays are read-only).

    Raises
    ------
    UserError
        If the trim fails, or the entry never reaches the upset, naming the scenario fields.
    """
    return _fly_cached(scenario)


@functools.lru_cache(maxsize=32)
def _fly_cached(scenario: Scenario):
    from stewart_twin.cues.aircraft.flight import fly

    where = scenario.path or scenario.name
    try:
        result = fly(flight_setup(scenario))
    except ConvergenceError as exc:
        raise UserError(
            f"{where}: {exc}; choose another aircraft.weight_lb / altitude_ft / speed_kcas "
            "(the clean 737 at 130000 lb trims from about 210 KCAS)"
        ) from None
    except SimulationError as exc:
        raise UserError(f"{where}: {exc} (see the [entry] and [recovery] sections)") from None
    c = result.cues
    for arr in (c.t_s, c.f_mps2, c.omega_rad_s, c.euler_rad, *c.extras.values()):
        arr.flags.writeable = False
    return result


def scenario_cues(scenario: Scenario, dt_s: float | None = None) -> AircraftCues:
    """The scenario's pilot-station cues on a uniform grid, ``t_s`` from 0, zero phase lag.

    Parameters
    ----------
    scenario : Scenario
        A JSBSim scenario (flown, memoised) or a CSV one (read on every call).
    dt_s : float, optional
        Sample interval (s); default ``1 / scenario.washout_rate_hz``.

    Returns
    -------
    AircraftCues
        Fresh (writable) arrays, named after the scenario.
    """
    from stewart_twin.cues.csv_source import read_cues_csv
    from stewart_twin.cues.resample import resample_cues

    dt = check_sample_interval(scenario.dt_s if dt_s is None else dt_s)
    if scenario.source == "csv":
        raw = read_cues_csv(scenario.csv_path)
        try:
            cues = resample_cues(raw, dt, duration_s=scenario.duration_s)
        except ValueError as exc:
            raise UserError(f"{scenario.csv_path}: {exc}") from None
    else:
        cues = resample_cues(fly_scenario(scenario).cues, dt)
    return dataclasses.replace(cues, name=scenario.name)


def with_entry_mode(scenario: Scenario, mode: str) -> Scenario:
    """A copy of ``scenario`` entering its upset in ``mode`` (``fly-in`` or ``direct``).

    Raises
    ------
    UserError
        If the mode does not apply to the scenario (``direct`` for level flight or a wake).
    """
    try:
        return dataclasses.replace(scenario, entry_mode=mode)
    except ValueError as exc:
        raise UserError(f"{scenario.path or scenario.name}: {exc}") from None
