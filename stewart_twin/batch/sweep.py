"""The sweep runner: fly every flight once, run it through every washout variant, tabulate.

Each flight of a :class:`~stewart_twin.batch.spec.Plan` is one task (its cues stay on the
cluster and are shared with every run on it); each run is one task depending on it, the same
closed loop as ``stewart-twin run`` (:func:`stewart_twin.loop.run_closed_loop`, the 100 Hz
washout period, cues from :func:`stewart_twin.cues.scenario.scenario_cues`).

Outputs in DIR:

* ``results.csv``: one row per run, :func:`columns` (below). Rows are appended as runs finish
  (flushed and fsynced one by one, header once), so an interrupted sweep loses only the runs in
  flight; at the end the file is rewritten atomically in spec order, so the same spec gives the
  same file for any worker count (apart from ``wall_s``). ``--resume`` keeps the rows whose
  ``run_id`` it finds and runs the rest.
* ``summary.json``: :func:`summarise`.
* ``runs/<scenario>-<washout>-<run_id>/``: the usual run folder of a saved run.

Columns: ``run_id`` (content hash, :func:`stewart_twin.batch.spec.run_id`), ``status`` (``ok``
or ``failed``), ``error`` (one line, empty when ok), ``scenario``, ``washout``, ``variant``
(the washout name, with ``#k`` when its parameters are an axis), ``flight_id``; one column per
axis by its dotted name (flight axes in the scenario's unit; washout axes as JSON); ``score``;
per channel (surge, sway, heave, roll, pitch, yaw) ``<channel>_nrmse``, ``<channel>_corr``,
``<channel>_peak_error`` (max |perceived simulator - perceived aircraft|) and
``<channel>_false_cue_peak`` (largest wrong-sign, above-threshold perceived deviation from rest,
0 when none; both m/s^2 for surge, sway, heave and rad/s for roll, pitch, yaw);
``legs_min_m``, ``legs_max_m`` (commanded and measured leg lengths, m); ``violations_cmd``
(1 kHz set-points outside the rod stroke), ``violations_measured`` (100 Hz samples);
``safety_interventions`` (episodes of all safety-layer kinds, park ramp included),
``safety_active_fraction`` (share of the washout's steps, park ramp excluded, on which any
intervention was active; empty without a safety layer), ``actuator_saturation``
(samples); ``solver_fallbacks``, ``solver_p99_ms``, ``soft_solves`` (steps re-planned by the
soft QP) and ``max_slack`` (its largest slack, in the slackened row's unit: m, m/s, m/s^2 or kN),
``rough_steps`` (MPC steps planned with its rough-air weight set) (empty for washouts without
a solver, without a soft QP or without a gain schedule); ``wall_s`` (the run's own wall
time, s).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from stewart_twin.batch.engine import Engine, ProgressBar
from stewart_twin.batch.spec import Plan, Run, Variant, make_variant_washout
from stewart_twin.core.atomic import write_atomic, write_atomic_set
from stewart_twin.core.errors import UserError

CHANNELS: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""Score channels, in the results' column order."""
ID_COLUMNS: tuple[str, ...] = (
    "run_id",
    "status",
    "error",
    "scenario",
    "washout",
    "variant",
    "flight_id",
)
METRIC_COLUMNS: tuple[str, ...] = (
    ("score",)
    + tuple(f"{c}_{k}" for c in CHANNELS for k in ("nrmse", "corr", "peak_error", "false_cue_peak"))
    + (
        "legs_min_m",
        "legs_max_m",
        "violations_cmd",
        "violations_measured",
        "safety_interventions",
        "safety_active_fraction",
        "actuator_saturation",
        "solver_fallbacks",
        "solver_p99_ms",
        "soft_solves",
        "max_slack",
        "rough_steps",
        "wall_s",
    )
)
RESULTS_CSV: str = "results.csv"
SUMMARY_JSON: str = "summary.json"
SAVE_MODES: tuple[str, ...] = ("none", "worst", "all")
MAX_ERROR_CHARS: int = 300


def columns(plan: Plan) -> list[str]:
    """The results.csv header of a plan."""
    return list(ID_COLUMNS) + list(plan.axis_columns) + list(METRIC_COLUMNS)


def one_line(exc: BaseException) -> str:
    """An exception as one short line: ``Type: message``."""
    text = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {text}"[:MAX_ERROR_CHARS]


# --------------------------------------------------------------------------------------------
# Tasks (run on workers)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlightFailure:
    """A flight that could not be flown (its runs become failed rows)."""

    error: str


def fly_task(scenario: Any) -> Any:
    """Cues of one flight at the run command's washout period, or a :class:`FlightFailure`."""
    from stewart_twin.cues.scenario import scenario_cues
    from stewart_twin.registry import DEFAULT_WASHOUT_DT_S

    try:
        return scenario_cues(scenario, dt_s=DEFAULT_WASHOUT_DT_S)
    except Exception as exc:  # a bad flight is a row, not a crashed sweep
        return FlightFailure("flight: " + one_line(exc))


def evenly_spaced(n_total: int, n: int | None) -> list[int]:
    """Indices of ``n`` items spread evenly over ``n_total`` (first and last included; all of
    them when ``n`` is None or at least ``n_total``)."""
    if n is None or n >= n_total:
        return list(range(n_total))
    if n < 1:
        raise ValueError(f"evenly_spaced: n must be >= 1, got {n}")
    return sorted({int(round(i * (n_total - 1) / max(n - 1, 1))) for i in range(n)})


def fly_population(
    spec: str | Path, engine: Engine, flights: int | None = None
) -> tuple[list[Any], list[str]]:
    """The cues of the flights of a sweep spec, flown on ``engine`` (its washouts ignored).

    ``flights`` (optional) keeps an evenly spaced subset of that many of the spec's flights
    (:func:`evenly_spaced` over the spec order, so every upset and aircraft is drawn from).
    Returns the flown flights' cues, named ``<scenario>-<flight_id>`` and in spec order
    (deterministic for any worker count), and one line per flight that could not be flown
    (an entry that never met its FAA criterion; a sweep lists it as a failed row).
    """
    import dataclasses

    from stewart_twin.batch.spec import load_spec

    plan = load_spec(spec)
    chosen = [plan.flights[i] for i in evenly_spaced(len(plan.flights), flights)]
    cues = engine.map(fly_task, [f.scenario for f in chosen])
    flown, failed = [], []
    for f, c in zip(chosen, cues, strict=True):
        name = f"{f.scenario.name}-{f.flight_id}"
        if isinstance(c, FlightFailure):
            failed.append(f"{name}: {c.error}")
        else:
            flown.append(dataclasses.replace(c, name=name))
    return flown, failed


def metric_values(metrics: dict[str, Any]) -> dict[str, Any]:
    """The results-row metric columns of a run's ``metrics.json`` mapping."""
    ch = metrics["channels"]
    legs = metrics["legs"]
    safety = metrics.get("safety") or {}
    solver = metrics.get("solver") or {}
    row: dict[str, Any] = {"score": metrics["score"]}
    for c in CHANNELS:
        row[f"{c}_nrmse"] = ch[c]["nrmse"]
        row[f"{c}_corr"] = ch[c]["corr"]
        row[f"{c}_peak_error"] = ch[c]["peak_error"]
        row[f"{c}_false_cue_peak"] = ch[c]["false_cue_peak"]
    row.update(
        legs_min_m=legs["min_m"],
        legs_max_m=legs["max_m"],
        violations_cmd=legs["violations_cmd"],
        violations_measured=legs["violations_measured"],
        safety_interventions=int(sum(v for k, v in safety.items() if k != "actuator_saturation")),
        safety_active_fraction=(metrics.get("safety_washout_phase") or {}).get("active_fraction"),
        actuator_saturation=int(safety.get("actuator_saturation", 0)),
        solver_fallbacks=solver.get("fallbacks") if solver else None,
        solver_p99_ms=solver.get("p99_ms") if solver else None,
        soft_solves=solver.get("soft_solves") if solver else None,
        max_slack=solver.get("max_slack") if solver else None,
        rough_steps=solver.get("rough_steps") if solver else None,
        wall_s=metrics["wall_s"],
    )
    return row


def run_task(
    cues: Any, variant: Variant, saver: Callable[[Any], dict[str, bytes]] | None = None
) -> dict[str, Any]:
    """One closed-loop run of a flight's cues through a washout variant.

    Returns ``{"status", "error", "metrics", "files"}``: ``metrics`` the metric columns,
    ``files`` the run folder's files (name -> bytes) when ``saver`` is given. Never raises for
    a failing run (the failure is the returned status and one-line error).
    """
    from stewart_twin.loop import run_closed_loop
    from stewart_twin.registry import DEFAULT_WASHOUT_DT_S

    if isinstance(cues, FlightFailure):
        return {"status": "failed", "error": cues.error, "metrics": {}, "files": None}
    try:
        washout = make_variant_washout(variant, cues, DEFAULT_WASHOUT_DT_S)
        result = run_closed_loop(cues, washout, washout_name=variant.washout)
        metrics = metric_values(result.metrics)
        files = saver(result) if saver is not None else None
    except Exception as exc:  # diverged, bad cue, solver crash: a failed row
        return {"status": "failed", "error": one_line(exc), "metrics": {}, "files": None}
    if not all(math.isfinite(v) for v in (metrics["score"],)):
        return {"status": "failed", "error": "non-finite score", "metrics": metrics, "files": None}
    return {"status": "ok", "error": "", "metrics": metrics, "files": files}


# --------------------------------------------------------------------------------------------
# The results table
# --------------------------------------------------------------------------------------------


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        return repr(float(v))
    if isinstance(v, tuple | list):
        return json.dumps(list(v))
    return str(v)


def variant_labels(plan: Plan) -> list[str]:
    """Label of each variant: the washout name, ``name#k`` when the washout has several."""
    count: dict[str, int] = {}
    for v in plan.variants:
        count[v.washout] = count.get(v.washout, 0) + 1
    seen: dict[str, int] = {}
    out = []
    for v in plan.variants:
        if count[v.washout] == 1:
            out.append(v.washout)
        else:
            seen[v.washout] = seen.get(v.washout, 0) + 1
            out.append(f"{v.washout}#{seen[v.washout]}")
    return out


def make_row(plan: Plan, run: Run, outcome: dict[str, Any], labels: list[str]) -> dict[str, str]:
    """The results row (text cells) of a run and its task outcome."""
    fl = plan.flights[run.flight]
    var = plan.variants[run.variant]
    row: dict[str, Any] = {c: None for c in columns(plan)}
    row.update(
        run_id=run.run_id,
        status=outcome["status"],
        error=outcome["error"],
        scenario=fl.scenario.name,
        washout=var.washout,
        variant=labels[run.variant],
        flight_id=fl.flight_id,
    )
    row.update(fl.axes)
    row.update(var.axes)
    row.update(outcome.get("metrics") or {})
    return {k: _cell(v) for k, v in row.items()}


class ResultsFile:
    """``results.csv``: append-only while running (one fsync per row), sorted at the end."""

    def __init__(self, path: Path, header: list[str]) -> None:
        self.path = path
        self.header = header
        self._fh: Any = None

    def read_done(self) -> dict[str, dict[str, str]]:
        """Complete rows already in the file, by run_id (first occurrence)."""
        if not self.path.is_file():
            return {}
        with self.path.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            head = next(reader, None)
            if head is None:
                return {}
            if head != self.header:
                raise UserError(
                    f"{self.path}: its columns differ from this spec's; use another --out "
                    "(--resume continues the same sweep)"
                )
            done: dict[str, dict[str, str]] = {}
            for cells in reader:
                if len(cells) != len(head) or cells[1] not in ("ok", "failed"):
                    continue  # a row torn by an interruption
                done.setdefault(cells[0], dict(zip(head, cells, strict=True)))
        return done

    def rewrite(self, rows: list[dict[str, str]]) -> None:
        """Replace the file atomically with ``rows`` (header first)."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.header, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        write_atomic(self.path, buf.getvalue())

    def append(self, row: dict[str, str]) -> None:
        """Append one row and make it durable."""
        if self._fh is None:
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._fh = self.path.open("a", newline="", encoding="utf-8")
            if new:
                csv.writer(self._fh, lineterminator="\n").writerow(self.header)
        csv.DictWriter(self._fh, fieldnames=self.header, lineterminator="\n").writerow(row)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def read_results(path: Path | str) -> list[dict[str, str]]:
    """Rows of a results.csv as text mappings."""
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    rows : list of dict
        The final table (text cells), spec order.
    ran, skipped : int
        Runs executed now, and rows kept from a previous (resumed) sweep.
    wall_s : float
        Wall time of this invocation (s).
    saved : dict
        run_id -> saved run folder (relative to DIR).
    workers : int
        Workers seen at the start.
    """

    rows: list[dict[str, str]]
    ran: int
    skipped: int
    wall_s: float
    saved: dict[str, str] = field(default_factory=dict)
    workers: int = 1


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_") or "run"


def run_folder_name(row: dict[str, str]) -> str:
    """Folder (under DIR/runs) of a saved run."""
    return f"{_slug(row['scenario'])}-{_slug(row['variant'])}-{row['run_id']}"


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    """Write a saved run's folder; the set of files appears complete or not at all."""
    write_atomic_set(folder, files)


def _submit_runs(
    engine: Engine, plan: Plan, runs: list[Run], saver: Any, key_prefix: str
) -> dict[Any, Run]:
    """Submit each needed flight once and every run on it; returns run future -> run."""
    by_flight: dict[int, list[Run]] = {}
    for r in runs:
        by_flight.setdefault(r.flight, []).append(r)
    futures: dict[Any, Run] = {}
    for fi, fruns in by_flight.items():
        fl = plan.flights[fi]
        cues = engine.submit(fly_task, fl.scenario, key=f"{key_prefix}flight-{fl.flight_id}")
        for r in fruns:
            var = plan.variants[r.variant]
            f = engine.submit(run_task, cues, var, saver, key=f"{key_prefix}run-{r.run_id}")
            futures[f] = r
        del cues  # the scheduler keeps the cues while runs on them wait
    return futures


def run_sweep(
    plan: Plan,
    out: Path,
    engine: Engine,
    *,
    resume: bool = False,
    save_runs: str = "none",
    worst_n: int = 5,
    saver: Callable[[Any], dict[str, bytes]] | None = None,
    progress: bool = True,
) -> SweepResult:
    """Run every run of ``plan`` not yet in ``out/results.csv``; write the final table.

    Parameters
    ----------
    plan : Plan
    out : Path
        Output folder (created).
    engine : Engine
        Started engine.
    resume : bool
        Keep finished rows of an earlier sweep into ``out`` (else ``out`` must not hold one).
    save_runs : str
        ``none``, ``worst`` (the ``worst_n`` highest-scoring ok runs per washout variant,
        re-run with outputs at the end) or ``all``.
    saver : callable, optional
        ``saver(RunResult) -> {file name: bytes}`` (a module-level function), needed unless
        ``save_runs`` is ``none``.
    progress : bool
        Progress bar on stderr.

    Returns
    -------
    SweepResult
    """
    if save_runs not in SAVE_MODES:
        raise UserError(f"--save-runs must be one of {', '.join(SAVE_MODES)}, got {save_runs!r}")
    if save_runs != "none" and saver is None:
        raise ValueError("saving runs needs a saver")
    out = Path(out)
    header = columns(plan)
    results = ResultsFile(out / RESULTS_CSV, header)
    if results.path.exists() and not resume:
        raise UserError(f"{results.path} exists: pass --resume to continue it, or another --out")
    done = results.read_done() if resume else {}
    wanted = {r.run_id for r in plan.runs}
    foreign = [rid for rid in done if rid not in wanted]
    if foreign:
        raise UserError(
            f"{results.path}: {len(foreign)} row(s) are not runs of this spec (e.g. run_id "
            f"{foreign[0]}); resume with the same spec, or use another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    if done:
        results.rewrite([done[r.run_id] for r in plan.runs if r.run_id in done])
    todo = [r for r in plan.runs if r.run_id not in done]
    labels = variant_labels(plan)
    t0 = time.perf_counter()
    rows: dict[str, dict[str, str]] = dict(done)
    saved: dict[str, str] = {}
    bar = ProgressBar(len(plan.runs), plan.name, enabled=progress, initial=len(done))
    bar.failed = sum(1 for r in done.values() if r["status"] != "ok")
    run_saver = saver if save_runs == "all" else None
    try:
        futures = _submit_runs(engine, plan, todo, run_saver, "")
        for fut, res, err in engine.as_completed(list(futures)):
            run = futures.pop(fut)
            if err is not None:  # the task itself was lost (worker died every retry)
                res = {"status": "failed", "error": "engine: " + one_line(err), "metrics": {}}
            row = make_row(plan, run, res, labels)
            if res.get("files"):
                name = run_folder_name(row)
                _write_files(out / "runs" / name, res["files"])
                saved[run.run_id] = f"runs/{name}"
            results.append(row)
            rows[run.run_id] = row
            bar.update(failed=row["status"] != "ok")
            fut.release()
    finally:
        bar.close()
        results.close()
    if save_runs == "worst":
        saved.update(_save_worst(engine, plan, rows, out, worst_n, saver))
    elif save_runs == "all":
        for r in plan.runs:  # runs saved by an earlier invocation
            folder = out / "runs" / run_folder_name(rows[r.run_id])
            if r.run_id not in saved and folder.is_dir():
                saved[r.run_id] = f"runs/{folder.name}"
    final = [rows[r.run_id] for r in plan.runs]
    results.rewrite(final)
    return SweepResult(
        rows=final,
        ran=len(todo),
        skipped=len(done),
        wall_s=time.perf_counter() - t0,
        saved=saved,
        workers=engine.n_workers,
    )


def _save_worst(
    engine: Engine,
    plan: Plan,
    rows: dict[str, dict[str, str]],
    out: Path,
    n: int,
    saver: Any,
) -> dict[str, str]:
    """Re-run the ``n`` highest-scoring ok runs of each washout variant (the report's worst
    flights, per variant label) with outputs, and save them."""
    by_id = {r.run_id: r for r in plan.runs}
    pick: list[Run] = []
    for label in variant_labels(plan):
        ok = [row for row in rows.values() if row["variant"] == label and row["status"] == "ok"]
        ok.sort(key=lambda row: (-float(row["score"]), by_id[row["run_id"]].index))
        pick += [by_id[row["run_id"]] for row in ok[:n]]
    todo = [r for r in pick if not (out / "runs" / run_folder_name(rows[r.run_id])).is_dir()]
    saved = {r.run_id: f"runs/{run_folder_name(rows[r.run_id])}" for r in pick if r not in todo}
    futures = _submit_runs(engine, plan, todo, saver, "save-")
    for fut, res, err in engine.as_completed(list(futures)):
        run = futures.pop(fut)
        if err is None and res.get("files"):
            name = run_folder_name(rows[run.run_id])
            _write_files(out / "runs" / name, res["files"])
            saved[run.run_id] = f"runs/{name}"
    return saved


# --------------------------------------------------------------------------------------------
# Summary
# --------------------------------------------------------------------------------------------


def _f(x: str) -> float | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _json_value(v: Any) -> Any:
    """A washout axis value for strict JSON: tuples as lists, non-finite floats as strings
    (``"inf"``, as TOML writes them)."""
    if isinstance(v, (tuple, list)):
        return [_json_value(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def _sum_of(rows: list[dict[str, str]], col: str) -> int | None:
    """Sum of an integer column over the rows where it is filled (None: nowhere)."""
    vals = [int(float(r[col])) for r in rows if r.get(col)]
    return int(sum(vals)) if vals else None


def _count_positive(rows: list[dict[str, str]], col: str) -> int | None:
    """Rows where an integer column is filled and > 0 (None: filled nowhere)."""
    vals = [int(float(r[col])) for r in rows if r.get(col)]
    return sum(v > 0 for v in vals) if vals else None


def _max_of(rows: list[dict[str, str]], col: str) -> float | None:
    """Largest value of a float column over the rows where it is filled (None: nowhere)."""
    vals = [float(r[col]) for r in rows if r.get(col)]
    return max(vals) if vals else None


def _quantiles(x: np.ndarray) -> dict[str, float | None]:
    if x.size == 0:
        return {"n": 0, "mean": None, "p10": None, "median": None, "p90": None}
    q = np.quantile(x, [0.1, 0.5, 0.9])
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)),
        "p10": float(q[0]),
        "median": float(q[1]),
        "p90": float(q[2]),
    }


def summarise(
    plan: Plan, result: SweepResult, n_worst: int = 5, engine_info: str = ""
) -> dict[str, Any]:
    """The ``summary.json`` mapping of a finished sweep.

    Keys: ``name, spec, spec_sha256, runs, ok, failed, flights, merged_samples, wall_s,
    engine``; ``variants`` (per variant label: washout, axes, score quantiles ``n, mean, p10,
    median, p90``, failed count, rod violations and safety interventions summed);
    ``paired`` (for each later variant over each earlier one, per flight where both are ok:
    ``score_b / score_a`` quantiles and ``share_below_1``); ``worst`` (per variant, the
    ``n_worst`` highest scores with scenario, axes and saved run folder); ``axes`` (per axis and
    variant: Spearman rank correlation of score with a numeric axis, or the median score per
    value of a text axis); ``failures`` (run_id, variant, error of each failed run).
    """
    labels = variant_labels(plan)
    rows = result.rows
    ok_rows = [r for r in rows if r["status"] == "ok"]
    variants: dict[str, Any] = {}
    scores: dict[str, dict[str, float]] = {lab: {} for lab in labels}
    for r in ok_rows:
        scores[r["variant"]][r["flight_id"]] = float(r["score"])
    for lab, var in zip(labels, plan.variants, strict=True):
        mine = [r for r in rows if r["variant"] == lab]
        okm = [r for r in mine if r["status"] == "ok"]
        variants[lab] = {
            "washout": var.washout,
            "axes": {k: _json_value(v) for k, v in var.axes.items()},
            "score": _quantiles(np.array([float(r["score"]) for r in okm])),
            "failed": len(mine) - len(okm),
            "violations_cmd": int(sum(int(r["violations_cmd"]) for r in okm)),
            "violations_measured": int(sum(int(r["violations_measured"]) for r in okm)),
            "safety_interventions": int(sum(int(r["safety_interventions"]) for r in okm)),
            "runs_with_safety_interventions": int(
                sum(int(r["safety_interventions"]) > 0 for r in okm)
            ),
            "safety_active_fraction_max": _max_of(okm, "safety_active_fraction"),
            "solver_fallbacks": _sum_of(okm, "solver_fallbacks"),
            "soft_solves": _sum_of(okm, "soft_solves"),
            "max_slack": _max_of(okm, "max_slack"),
            "rough_steps": _sum_of(okm, "rough_steps"),
            "runs_in_rough_air": _count_positive(okm, "rough_steps"),
        }
    paired = []
    for j, b in enumerate(labels):
        for a in labels[:j]:
            common = [fid for fid in scores[b] if fid in scores[a] and scores[a][fid] > 0]
            ratio = np.array([scores[b][fid] / scores[a][fid] for fid in common])
            entry = {"ratio": f"{b} / {a}", "numerator": b, "denominator": a}
            entry.update(_quantiles(ratio))
            entry["share_below_1"] = float(np.mean(ratio < 1.0)) if ratio.size else None
            paired.append(entry)
    worst: dict[str, list[dict[str, Any]]] = {}
    for lab in labels:
        okm = sorted((r for r in ok_rows if r["variant"] == lab), key=lambda r: -float(r["score"]))
        worst[lab] = [
            {
                "run_id": r["run_id"],
                "scenario": r["scenario"],
                "score": float(r["score"]),
                "axes": {c: r[c] for c in plan.flight_columns if r[c] != ""},
                "run_folder": result.saved.get(r["run_id"]),
            }
            for r in okm[:n_worst]
        ]
    axes: dict[str, Any] = {}
    for col in plan.axis_columns:
        per: dict[str, Any] = {}
        for lab in labels:
            pts = [(r[col], float(r["score"])) for r in ok_rows if r["variant"] == lab and r[col]]
            if len(pts) < 2:
                continue
            nums = [_f(v) for v, _ in pts]
            if all(v is not None for v in nums) and len(set(nums)) > 1:
                from scipy.stats import spearmanr

                rho = spearmanr(nums, [s for _, s in pts]).statistic
                per[lab] = {"spearman": float(rho) if math.isfinite(rho) else None}
            else:
                groups: dict[str, list[float]] = {}
                for v, s in pts:
                    groups.setdefault(v, []).append(s)
                per[lab] = {"median_by_value": {v: float(np.median(s)) for v, s in groups.items()}}
        axes[col] = per
    return {
        "name": plan.name,
        "description": plan.description,
        "spec": str(plan.path),
        "spec_sha256": plan.spec_sha256,
        "seed": plan.seed,
        "samples": plan.samples,
        "runs": len(rows),
        "ok": len(ok_rows),
        "failed": len(rows) - len(ok_rows),
        "flights": len(plan.flights),
        "merged_samples": plan.merged,
        "ran_now": result.ran,
        "resumed": result.skipped,
        "wall_s": result.wall_s,
        "engine": engine_info,
        "variants": variants,
        "paired": paired,
        "worst": worst,
        "axes": axes,
        "failures": [
            {"run_id": r["run_id"], "variant": r["variant"], "error": r["error"]}
            for r in rows
            if r["status"] != "ok"
        ],
    }


def write_summary(out: Path, summary: dict[str, Any]) -> Path:
    """Write ``summary.json`` atomically."""
    path = Path(out) / SUMMARY_JSON
    write_atomic(path, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return path
