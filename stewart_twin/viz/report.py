"""The ``compare`` report: ``report.md``, ``summary.json`` and ``comparison.png``.

Reads only the per-run metrics (the ``metrics.json`` mappings) and where each run was written.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from stewart_twin.core.atomic import write_atomic_set
from stewart_twin.core.limits import DOF_NAMES
from stewart_twin.viz.outputs import dumps_json

REPORT_FILES: tuple[str, ...] = ("report.md", "summary.json", "comparison.png")

CHANNEL_UNITS: dict[str, str] = {
    "surge": "m/s^2",
    "sway": "m/s^2",
    "heave": "m/s^2",
    "roll": "rad/s",
    "pitch": "rad/s",
    "yaw": "rad/s",
}
"""Unit of each perceived channel (specific force, angular rate)."""

SHARE_REFERENCE: str = "classical"
"""Washout the achievable-improvement share is measured from."""
SHARE_BOUND: str = "optimal"
"""Washout whose score is the bound of the achievable-improvement share."""


def _fmt(v: Any, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def summary_dict(
    runs: Sequence[tuple[Mapping[str, Any], str]],
    washouts: Sequence[str],
    wall_s: float,
    failed: Sequence[Mapping[str, str]] = (),
) -> dict[str, Any]:
    """The ``summary.json`` mapping.

    Parameters
    ----------
    runs : sequence of (metrics, folder)
        Each run's metrics.json mapping and its folder relative to the report.
    washouts : sequence of str
        Washout order.
    wall_s : float
        Wall time of the whole compare (s).
    failed : sequence of mappings
        Runs that failed in simulation (``scenario``, ``washout``, ``error``).

    Returns
    -------
    dict
        ``washouts``, ``scenarios``, ``runs`` (per run: scores, per channel ``nrmse``,
        ``corr``, ``peak_error`` and ``false_cue_peak`` in the channel's unit, legs, solver
        figures including ``solver_soft_solves`` and ``solver_max_slack``, safety, timing),
        ``score_ratios`` (:data:`RATIO_PAIRS`), ``improvement_share``
        (:func:`improvement_share`), ``failed``, ``wall_s``.
    """
    rows = []
    for m, folder in runs:
        legs = m["legs"]
        solver = m.get("solver")
        rows.append(
            {
                "scenario": m["scenario"],
                "washout": m["washout"],
                "folder": folder,
                "score": m["score"],
                "score_null": m.get("score_null"),
                "score_thresholds": m.get("score_thresholds"),
                "score_ideal_command": (m.get("ideal_platform") or {}).get("score_command"),
                "score_ideal_limited": (m.get("ideal_platform") or {}).get("score_limited"),
                "channels": {
                    c: {
                        k: m["channels"][c].get(k)
                        for k in ("nrmse", "corr", "peak_error", "false_cue_peak")
                    }
                    for c in DOF_NAMES
                },
                "legs": {
                    "min_m": legs["min_m"],
                    "max_m": legs["max_m"],
                    "margin_min_m": legs["min_m"] - legs.get("rod_min_m", 1.3),
                    "margin_max_m": legs.get("rod_max_m", 1.9) - legs["max_m"],
                    "violations_cmd": legs["violations_cmd"],
                    "violations_measured": legs["violations_measured"],
                },
                "solver_p99_ms": None if solver is None else solver.get("p99_ms"),
                "solver_fallbacks": None if solver is None else solver.get("fallbacks"),
                "solver_soft_solves": None if solver is None else solver.get("soft_solves"),
                "solver_max_slack": None if solver is None else solver.get("max_slack"),
                "safety": m.get("safety", {}),
                "wall_s": m["wall_s"],
                "realtime_factor": m["realtime_factor"],
            }
        )
    scenarios = list(dict.fromkeys([r["scenario"] for r in rows] + [f["scenario"] for f in failed]))
    score = {(r["scenario"], r["washout"]): r["score"] for r in rows}
    pairs: dict[str, dict[str, float | None]] = {}
    for num, den in RATIO_PAIRS:
        if num in washouts and den in washouts:
            pairs[f"{num}/{den}"] = {
                s: _ratio(score.get((s, num)), score.get((s, den))) for s in scenarios
            }
    return {
        "washouts": list(washouts),
        "scenarios": scenarios,
        "runs": rows,
        "score_ratio_mpc_over_classical": pairs.get("mpc/classical", {}),
        "score_ratios": pairs,
        "improvement_share": improvement_share(score, washouts, scenarios),
        "failed": [dict(f) for f in failed],
        "wall_s": wall_s,
    }


RATIO_PAIRS: tuple[tuple[str, str], ...] = (
    ("mpc", "classical"),
    ("mpc", "classical-tuned"),
    ("mpc", "optimal"),
    ("mpc-preview", "optimal"),
    ("classical-tuned", "classical"),
)
"""Score ratios reported when both washouts ran (numerator / denominator)."""


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or not b else a / b


def share_of_improvement(
    reference: float | None, washout: float | None, bound: float | None
) -> float | None:
    """``(reference - washout) / (reference - bound)``: the share of the achievable improvement.

    0 = no better than the reference washout, 1 = as good as the bound, < 0 = worse than the
    reference. ``None`` when a score is missing or the bound is not below the reference (no
    improvement to share).
    """
    if reference is None or washout is None or bound is None or not reference > bound:
        return None
    return (reference - washout) / (reference - bound)


def improvement_share(
    score: Mapping[tuple[str, str], float],
    washouts: Sequence[str],
    scenarios: Sequence[str],
) -> dict[str, Any]:
    """The ``improvement_share`` block of ``summary.json``.

    Per washout (other than the reference and the bound) and scenario,
    :func:`share_of_improvement` of its score, from :data:`SHARE_REFERENCE` towards the
    :data:`SHARE_BOUND` score. ``bound`` is ``None`` (and ``shares`` empty) when the bound's
    washout is not in the compare.
    """
    has_bound = SHARE_BOUND in washouts and SHARE_REFERENCE in washouts
    shares: dict[str, dict[str, float | None]] = {}
    if has_bound:
        for w in washouts:
            if w in (SHARE_REFERENCE, SHARE_BOUND):
                continue
            shares[w] = {
                s: share_of_improvement(
                    score.get((s, SHARE_REFERENCE)), score.get((s, w)), score.get((s, SHARE_BOUND))
                )
                for s in scenarios
            }
    return {
        "reference": SHARE_REFERENCE,
        "bound": SHARE_BOUND if has_bound else None,
        "bound_score": {s: score.get((s, SHARE_BOUND)) for s in scenarios} if has_bound else {},
        "shares": shares,
    }


def report_markdown(summary: Mapping[str, Any]) -> str:
    """``report.md`` text from :func:`summary_dict`."""
    lines = [
        "# stewart-twin compare",
        "",
        "Closed loop: aircraft cues -> washout (100 Hz) -> safety/IK -> MuJoCo twin (1 kHz) -> "
        "head IMU -> vestibular model, scored against the perceived aircraft motion.",
        "",
        "`score` = mean over the six channels of RMS perceived error / max(RMS of the "
        "reference's deviation from rest, Table 1 threshold): lower is better, 0 = perfect, a "
        "parked platform scores at most 1 per channel. `nrmse` = RMS error / RMS of the "
        "reference's deviation from rest; `corr` = Pearson correlation. Leg margins are the "
        "closest approach of any leg (commanded or measured) to the rod stroke 1.3-1.9 m; "
        "violations count samples with a leg outside it (commanded: 1 kHz set-points; "
        "measured: 100 Hz samples). `safety` lists the safety layer's interventions.",
        "",
        "![comparison](comparison.png)",
        "",
        "## Scores",
        "",
    ]
    washouts = summary["washouts"]
    by = {(r["scenario"], r["washout"]): r for r in summary["runs"]}
    ratios = summary.get("score_ratios") or {}
    share = summary.get("improvement_share") or {}
    shares = share.get("shares") or {}
    head = (
        "| scenario | "
        + " | ".join(washouts)
        + "".join(f" | {k}" for k in ratios)
        + "".join(f" | share {w}" for w in shares)
    )
    lines.append(head + " |")
    lines.append("|---" * (1 + len(washouts) + len(ratios) + len(shares)) + "|")
    for s in summary["scenarios"]:
        cells = [_fmt(by[(s, w)]["score"]) if (s, w) in by else "-" for w in washouts]
        cells += [_fmt(r.get(s)) for r in ratios.values()]
        cells += [_fmt(v.get(s), ".2f") for v in shares.values()]
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    ref = share.get("reference", SHARE_REFERENCE)
    lines.append("")
    if share.get("bound"):
        lines.append(
            f"`share <washout>` = ({ref} - washout) / ({ref} - bound): the share of the "
            f"achievable improvement over `{ref}` the washout captures, with the bound the "
            f"`{share['bound']}` washout's score (the MPC's problem solved with the whole future "
            "known, replayed in the same loop; it minimises the MPC's cost, not the score, so a "
            "share above 1 is possible): 0 = no better than the reference, 1 = as good as the "
            "bound, < 0 = worse than the reference; `-` where a score is missing or the bound is "
            "not below the reference."
        )
    else:
        lines.append(
            f"No bound: the `{SHARE_BOUND}` washout (or `{ref}`) is not in this compare, so the "
            "share of the achievable improvement is not given (add it to `--washouts`)."
        )
    lines += [
        "",
        "## Where the score goes: washout, safety limits, twin physics",
        "",
        "`platform parked`: the score of a platform that does not move (for context); "
        "`ideal (command)`: the score if a perfect platform followed the washout's pose command "
        "exactly (rigid-body kinematics, no dynamics); `ideal (limited)`: the same for the pose "
        "the safety layer let through; `twin`: the measured closed loop. `limited - command` is "
        "what the safety limits cost, `twin - limited` what servo lag, the closed chain and its "
        "modes cost.",
        "",
        "| scenario | washout | platform parked | ideal (command) | ideal (limited) | twin "
        "| safety cost | twin cost |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in summary["runs"]:
        a, b, c = r.get("score_ideal_command"), r.get("score_ideal_limited"), r["score"]
        lines.append(
            f"| {r['scenario']} | {r['washout']} | {_fmt(r.get('score_null'))} | "
            f"{_fmt(a)} | {_fmt(b)} | {_fmt(c)} | "
            f"{_fmt(None if a is None or b is None else b - a)} | "
            f"{_fmt(None if b is None else c - b)} |"
        )
    lines += [
        "",
        "## Per channel (nrmse / corr), legs and solver",
        "",
        "| scenario | washout | score | "
        + " | ".join(DOF_NAMES)
        + " | leg min margin (m) | leg max margin (m) | violations cmd/meas | solver p99 (ms) "
        "| safety | run |",
        "|---" * (3 + len(DOF_NAMES) + 6) + "|",
    ]
    for r in summary["runs"]:
        ch = " | ".join(
            f"{_fmt(r['channels'][c]['nrmse'], '.2f')} / {_fmt(r['channels'][c]['corr'], '.2f')}"
            for c in DOF_NAMES
        )
        legs = r["legs"]
        safety = r.get("safety") or {}
        saf = ", ".join(f"{k} {v}" for k, v in sorted(safety.items()) if v) or "-"
        folder = r["folder"]
        lines.append(
            f"| {r['scenario']} | {r['washout']} | {_fmt(r['score'])} | {ch} | "
            f"{_fmt(legs['margin_min_m'])} | {_fmt(legs['margin_max_m'])} | "
            f"{legs['violations_cmd']}/{legs['violations_measured']} | "
            f"{_fmt(r['solver_p99_ms'], '.2f')} | {saf} | [{folder}]({folder}/) |"
        )
    lines += _peak_section(summary)
    soft = [r for r in summary["runs"] if r.get("solver_soft_solves") is not None]
    if soft:
        lines += [
            "",
            "Soft QP (steps whose hard QP was infeasible or failed and were re-planned with "
            "slack; largest slack in the row's own unit, m, m/s, m/s^2 or kN): "
            + "; ".join(
                f"{r['scenario']} / {r['washout']} {r['solver_soft_solves']} soft solves, "
                f"max slack {_fmt(r.get('solver_max_slack'), '.3g')}"
                for r in soft
            )
            + ".",
        ]
    if summary.get("failed"):
        lines += ["", "## Failed runs", ""]
        lines += [f"- {f['scenario']} / {f['washout']}: {f['error']}" for f in summary["failed"]]
    lines += ["", f"Total wall time: {summary['wall_s']:.1f} s.", ""]
    return "\n".join(lines)


def _peak_section(summary: Mapping[str, Any]) -> list[str]:
    """Per scenario: per-channel peak error and largest false cue of each washout."""
    lines = [
        "",
        "## Jolts: peak error and largest false cue",
        "",
        "Per channel `peak / false cue`: `peak` = max |perceived simulator - perceived "
        "aircraft|, `false cue` = the largest perceived deviation from rest with the wrong sign "
        "above the Table 1 threshold (0 = none).",
    ]
    head = [
        "| washout | " + " | ".join(f"{c} ({CHANNEL_UNITS[c]})" for c in DOF_NAMES) + " |",
        "|---" * (1 + len(DOF_NAMES)) + "|",
    ]
    for s in summary["scenarios"]:
        runs = [r for r in summary["runs"] if r["scenario"] == s]
        if not runs:
            continue
        lines += ["", f"### {s}", "", *head]
        for r in runs:
            ch = r["channels"]
            cells = " | ".join(
                _fmt(ch[c].get("peak_error"), ".3g")
                + " / "
                + _fmt(ch[c].get("false_cue_peak"), ".3g")
                for c in DOF_NAMES
            )
            lines.append(f"| {r['washout']} | {cells} |")
    return lines


def write_report(
    out_dir: Path | str,
    runs: Sequence[tuple[Mapping[str, Any], Path]],
    washouts: Sequence[str],
    wall_s: float,
    failed: Sequence[Mapping[str, str]] = (),
) -> list[Path]:
    """Write ``report.md``, ``summary.json`` and ``comparison.png`` atomically into ``out_dir``.

    ``runs`` holds each run's metrics mapping and its folder (absolute or relative to cwd);
    links in the report are relative to ``out_dir``.
    """
    from stewart_twin.viz.plotting import plot_comparison

    out = Path(out_dir)
    rel = [(m, Path(os.path.relpath(Path(f), out)).as_posix()) for m, f in runs]
    summary = summary_dict(rel, washouts, wall_s, failed)
    md = report_markdown(summary)
    metrics = [m for m, _ in runs]
    return write_atomic_set(
        out,
        {
            "report.md": md,
            "summary.json": dumps_json(summary),
            "comparison.png": lambda p: plot_comparison(metrics, washouts, p),
        },
    )
