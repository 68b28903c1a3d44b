"""Report and figures of a sweep (``DIR/report.md``, ``DIR/sweep_*.png``), and saved run files.

Figures (matplotlib, Agg): ``sweep_scores.png`` (score distribution per washout variant),
``sweep_paired.png`` (per-flight score ratio of each variant over the first, with its median and
the line at 1), ``sweep_axes.png`` (score against each varied flight axis). The report lists
the per-variant quantiles, the paired ratios with their quantiles and the share of flights
below 1, the peak errors against the tuned classical washout's (:func:`jolt_summary`), the worst
flights with their parameters and links to saved runs, and the failures.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stewart_twin.perception.vestibular import TABLE1

FIGURES: tuple[str, ...] = ("sweep_scores.png", "sweep_paired.png", "sweep_axes.png")
PEAK_BASELINE: str = "classical-tuned"
"""Washout whose per-flight peak errors the others are compared with."""
JOLT_CHANNELS: tuple[tuple[str, str], ...] = (
    ("surge", "m/s^2"),
    ("sway", "m/s^2"),
    ("heave", "m/s^2"),
    ("roll", "rad/s"),
    ("pitch", "rad/s"),
    ("yaw", "rad/s"),
)
"""Channels of the results table and their units."""
PEAK_THRESHOLDS: tuple[float, ...] = tuple(
    float(v) for v in np.concatenate([TABLE1.f_mps2, TABLE1.omega_rad_s])
)
"""Table 1 perception thresholds of :data:`JOLT_CHANNELS` (m/s^2, rad/s)."""


def run_files(result: Any) -> dict[str, bytes]:
    """The files of a normal run folder (``stewart-twin run``'s outputs) as bytes.

    Written on the worker into a temporary folder and shipped back, so saving runs needs no
    file system shared with the workers.
    """
    from stewart_twin.viz.outputs import write_run_outputs

    with tempfile.TemporaryDirectory(prefix="stewart-run-") as tmp:
        paths = write_run_outputs(result, tmp)
        return {p.name: p.read_bytes() for p in paths}


def _fmt(x: Any, nd: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{nd}f}" if math.isfinite(x) else "-"
    return str(x)


def _short(cell: str) -> str:
    """A results cell for reading: 4 significant digits, whole units above 1000."""
    try:
        v = float(cell)
    except ValueError:
        return cell
    if v.is_integer() or abs(v) >= 1000.0:
        return f"{v:.0f}"
    return f"{v:.4g}"


def _num(cell: Any) -> float | None:
    try:
        v = float(cell)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _baseline_label(labels: list[str], rows: list[dict[str, str]]) -> str | None:
    """The variant of :data:`PEAK_BASELINE`: its own name, else its first parametrised one."""
    if PEAK_BASELINE in labels:
        return PEAK_BASELINE
    washout = {r["variant"]: r["washout"] for r in rows}
    return next((lab for lab in labels if washout.get(lab) == PEAK_BASELINE), None)


def jolt_summary(rows: list[dict[str, str]], labels: list[str]) -> dict[str, Any]:
    """Peak errors against the tuned classical washout's, and false-cue peak quantiles.

    Parameters
    ----------
    rows : list of dict
        results.csv rows (text cells); only ``ok`` rows count.
    labels : list of str
        Variant labels, in report order.

    Returns
    -------
    dict
        ``baseline`` (the baseline variant's label, or ``None`` when it is not in the sweep);
        ``peak_share`` (per other variant: ``n`` flights flown by both, and per channel plus
        ``all`` the share of those flights where the variant's ``<channel>_peak_error`` is
        ``<=`` the baseline's on the same flight; ``None`` when ``n`` is 0);
        ``peak_share_within_threshold`` (the same shares, counting a flight also when the
        variant's peak exceeds the baseline's by less than the channel's Table 1 perception
        threshold, :data:`PEAK_THRESHOLDS`: a difference the pilot cannot feel);
        ``peak_p50`` (per variant and channel: the median ``<channel>_peak_error``);
        ``false_cue_peak`` (per variant and channel: ``n, p50, p90, max`` of
        ``<channel>_false_cue_peak`` over its flights, in the channel's unit).
    """
    ok = [r for r in rows if r["status"] == "ok"]
    chans = [c for c, _ in JOLT_CHANNELS]

    def peaks(r: dict[str, str]) -> list[float | None]:
        return [_num(r.get(f"{c}_peak_error")) for c in chans]

    base = _baseline_label(labels, ok)
    peak_share: dict[str, Any] = {}
    within: dict[str, Any] = {}
    if base is not None:
        ref = {r["flight_id"]: peaks(r) for r in ok if r["variant"] == base}
        for lab in labels:
            if lab == base:
                continue
            pairs = []  # per flight flown by both: (variant peaks, baseline peaks)
            for r in ok:
                if r["variant"] != lab or r["flight_id"] not in ref:
                    continue
                mine, theirs = peaks(r), ref[r["flight_id"]]
                if None not in mine and None not in theirs:
                    pairs.append((mine, theirs))
            a = np.array([m for m, _ in pairs], dtype=float).reshape(-1, len(chans))
            b = np.array([t for _, t in pairs], dtype=float).reshape(-1, len(chans))
            peak_share[lab] = _shares(a <= b, chans)
            within[lab] = _shares(a <= b + np.array(PEAK_THRESHOLDS), chans)
    peak_p50: dict[str, Any] = {}
    for lab in labels:
        x = np.array([peaks(r) for r in ok if r["variant"] == lab], dtype=float)
        x = x.reshape(-1, len(chans))
        peak_p50[lab] = {
            c: (float(np.nanmedian(x[:, k])) if np.any(np.isfinite(x[:, k])) else None)
            for k, c in enumerate(chans)
        }
    false_cue: dict[str, Any] = {}
    for lab in labels:
        per: dict[str, Any] = {}
        for c in chans:
            x = [_num(r.get(f"{c}_false_cue_peak")) for r in ok if r["variant"] == lab]
            v = np.array([a for a in x if a is not None])
            if v.size:
                p50, p90 = np.quantile(v, [0.5, 0.9])
                per[c] = {"n": int(v.size), "p50": float(p50), "p90": float(p90)}
                per[c]["max"] = float(v.max())
            else:
                per[c] = {"n": 0, "p50": None, "p90": None, "max": None}
        false_cue[lab] = per
    return {
        "baseline": base,
        "peak_share": peak_share,
        "peak_share_within_threshold": within,
        "peak_p50": peak_p50,
        "false_cue_peak": false_cue,
    }


def _shares(le: NDArray[np.bool_], chans: list[str]) -> dict[str, Any]:
    """``n`` and the share of rows of ``le`` (flights, channels) that hold, per channel and
    in all channels at once (``None`` when there are no rows)."""
    n = le.shape[0]
    entry: dict[str, Any] = {"n": n}
    for k, c in enumerate(chans):
        entry[c] = float(np.mean(le[:, k])) if n else None
    entry["all"] = float(np.mean(np.all(le, axis=1))) if n else None
    return entry


def _share_table(title: str, shares: dict[str, Any]) -> list[str]:
    """A paragraph and table of per-channel shares (:func:`_shares` per variant)."""
    lines = [
        title,
        "",
        "| variant | flights | " + " | ".join(c for c, _ in JOLT_CHANNELS) + " | all |",
        "|---" * (len(JOLT_CHANNELS) + 3) + "|",
    ]
    for lab, e in shares.items():
        cells = " | ".join(_fmt(e[c], 2) for c, _ in JOLT_CHANNELS)
        lines.append(f"| {lab} | {e['n']} | {cells} | {_fmt(e['all'], 2)} |")
    return [*lines, ""]


def jolt_markdown(jolts: dict[str, Any]) -> list[str]:
    """Report lines (a section) of :func:`jolt_summary`."""
    heads = " | ".join(f"{c} ({u})" for c, u in JOLT_CHANNELS)
    n = len(JOLT_CHANNELS)
    lines = ["## Peak error and false cues", ""]
    base = jolts["baseline"]
    if base is None:
        lines += [f"No `{PEAK_BASELINE}` variant in this sweep: no peak-error comparison.", ""]
    elif jolts["peak_share"]:
        thr = ", ".join(
            f"{c} {t:.3g}" for (c, _), t in zip(JOLT_CHANNELS, PEAK_THRESHOLDS, strict=True)
        )
        lines += _share_table(
            f"Share of the flights flown by both where the variant's peak error "
            f"(max |perceived simulator - perceived aircraft|) is <= `{base}`'s, per channel "
            "and in all six at once.",
            jolts["peak_share"],
        )
        lines += _share_table(
            f"The same, counting a flight also when the variant's peak error exceeds `{base}`'s "
            f"by less than the channel's Table 1 perception threshold ({thr}; m/s^2, rad/s): "
            "a difference the pilot cannot feel.",
            jolts["peak_share_within_threshold"],
        )
    lines += [
        "Median peak error per flight (max |perceived simulator - perceived aircraft|).",
        "",
        f"| variant | {heads} |",
        "|---" * (n + 1) + "|",
    ]
    for lab, per in jolts["peak_p50"].items():
        lines.append(f"| {lab} | " + " | ".join(_fmt(per[c], 3) for c, _ in JOLT_CHANNELS) + " |")
    lines.append("")
    lines += [
        "Largest false cue per flight (wrong-sign perceived cue above threshold, 0 = none): "
        "p50 / p90 / max over the flights.",
        "",
        f"| variant | {heads} |",
        "|---" * (n + 1) + "|",
    ]
    for lab, per in jolts["false_cue_peak"].items():
        cells = " | ".join(
            " / ".join(_fmt(per[c][k], 3) for k in ("p50", "p90", "max")) for c, _ in JOLT_CHANNELS
        )
        lines.append(f"| {lab} | {cells} |")
    lines.append("")
    return lines


def _figures(out: Path, plan: Any, result: Any, summary: dict[str, Any]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in result.rows if r["status"] == "ok"]
    labels = list(summary["variants"])
    written: list[str] = []
    by = {lab: np.array([float(r["score"]) for r in rows if r["variant"] == lab]) for lab in labels}
    present = [lab for lab in labels if by[lab].size]
    if present:
        fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(present), 4.0))
        ax.boxplot([by[lab] for lab in present], showfliers=False)
        for i, lab in enumerate(present, start=1):
            jitter = np.random.default_rng(i).uniform(-0.15, 0.15, by[lab].size)
            ax.plot(i + jitter, by[lab], ".", alpha=0.5, ms=4)
        ax.set_xticks(range(1, len(present) + 1), present, rotation=20)
        ax.set_ylabel("score (lower is better)")
        ax.set_title(f"{plan.name}: score per washout ({len(rows)} ok runs)")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / FIGURES[0], dpi=110)
        plt.close(fig)
        written.append(FIGURES[0])
    paired = [p for p in summary["paired"] if p["n"] and p["denominator"] == labels[0]]
    if paired:
        fig, ax = plt.subplots(figsize=(6.5, 4.0))
        for p in paired:
            a, b = p["denominator"], p["numerator"]
            sa = {r["flight_id"]: float(r["score"]) for r in rows if r["variant"] == a}
            ratio = [
                float(r["score"]) / sa[r["flight_id"]]
                for r in rows
                if r["variant"] == b and sa.get(r["flight_id"], 0) > 0
            ]
            _, _, patches = ax.hist(ratio, bins=30, histtype="step", lw=1.5, label=f"{b} / {a}")
            ax.axvline(p["median"], ls=":", color=patches[0].get_edgecolor())  # its median
        ax.axvline(1.0, color="k", lw=1)
        ax.set_xlabel("per-flight score ratio (< 1: better than the baseline)")
        ax.set_ylabel("flights")
        ax.legend()
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / FIGURES[1], dpi=110)
        plt.close(fig)
        written.append(FIGURES[1])
    cols = list(plan.flight_columns)
    if cols and present:
        ncol = min(3, len(cols))
        nrow = math.ceil(len(cols) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        for k, col in enumerate(cols):
            ax = axes[k // ncol][k % ncol]
            for lab in present:
                pts = [(r[col], float(r["score"])) for r in rows if r["variant"] == lab and r[col]]
                if not pts:
                    continue
                try:
                    xs = [float(v) for v, _ in pts]
                except ValueError:
                    cats = sorted({v for v, _ in pts})
                    xs = [cats.index(v) + 0.1 * present.index(lab) for v, _ in pts]
                    ax.set_xticks(range(len(cats)), cats)
                ax.plot(xs, [s for _, s in pts], ".", alpha=0.6, ms=4, label=lab)
            ax.set_xlabel(col)
            ax.set_ylabel("score")
            ax.grid(alpha=0.3)
        for k in range(len(cols), nrow * ncol):
            axes[k // ncol][k % ncol].set_visible(False)
        if axes[0][0].get_legend_handles_labels()[0]:
            axes[0][0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / FIGURES[2], dpi=110)
        plt.close(fig)
        written.append(FIGURES[2])
    return written


def report_markdown(plan: Any, result: Any, summary: dict[str, Any], figures: list[str]) -> str:
    """The text of ``report.md``."""
    s = summary
    lines = [
        f"# Sweep `{s['name']}`",
        "",
        s["description"] or "",
        "",
        f"{s['runs']} runs ({s['flights']} flights x {len(plan.variants)} washout variants), "
        f"{s['ok']} ok, {s['failed']} failed; {s['ran_now']} run now, {s['resumed']} resumed; "
        f"{s['wall_s']:.1f} s on {s['engine']}. Seed {s['seed']}, samples {s['samples']}. "
        "Score: lower is better. Table: `results.csv`; numbers: `summary.json`.",
        "",
        "## Score per washout",
        "",
        "| variant | n | failed | median | p10 | p90 | mean | runs with safety interventions "
        "| largest safety-active share | rod violations (cmd / measured) | solver fallbacks "
        "| soft solves (max slack) | rough-air steps (runs) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for lab, v in s["variants"].items():
        q = v["score"]
        soft = v.get("soft_solves")
        soft_txt = "-" if soft is None else f"{soft} ({_fmt(v.get('max_slack'), 4)})"
        fb = v.get("solver_fallbacks")
        rough = v.get("rough_steps")
        rough_txt = "-" if rough is None else f"{rough} ({v.get('runs_in_rough_air')})"
        lines.append(
            f"| {lab} | {q['n']} | {v['failed']} | {_fmt(q['median'])} | {_fmt(q['p10'])} | "
            f"{_fmt(q['p90'])} | {_fmt(q['mean'])} | {v['runs_with_safety_interventions']} | "
            f"{_fmt(v.get('safety_active_fraction_max'), 4)} | "
            f"{v['violations_cmd']} / {v['violations_measured']} | "
            f"{'-' if fb is None else fb} | {soft_txt} | {rough_txt} |"
        )
    axes_of = {lab: v["axes"] for lab, v in s["variants"].items() if v["axes"]}
    if axes_of:
        lines += ["", "Washout parameters of the variants:", ""]
        lines += [f"- `{lab}`: {ax}" for lab, ax in axes_of.items()]
    if s["paired"]:
        lines += [
            "",
            "## Paired per-flight ratios",
            "",
            "Per flight flown by both (score of the first / score of the second); share < 1: "
            "flights where the first is better.",
            "",
            "| ratio | flights | p10 | median | p90 | share < 1 |",
            "|---|---|---|---|---|---|",
        ]
        for p in s["paired"]:
            lines.append(
                f"| {p['ratio']} | {p['n']} | {_fmt(p['p10'])} | {_fmt(p['median'])} | "
                f"{_fmt(p['p90'])} | {_fmt(p['share_below_1'], 2)} |"
            )
    lines += ["", *jolt_markdown(jolt_summary(result.rows, list(s["variants"])))]
    lines += ["## Worst flights", ""]
    for lab, worst in s["worst"].items():
        if not worst:
            continue
        lines += [f"### {lab}", "", "| score | scenario | parameters | run |", "|---|---|---|---|"]
        for w in worst:
            params = ", ".join(f"{k} = {_short(v)}" for k, v in w["axes"].items()) or "-"
            link = (
                f"[{w['run_folder']}]({w['run_folder']}/metrics.json)"
                if w["run_folder"]
                else (f"`{w['run_id']}` (not saved; `--save-runs worst`)")
            )
            lines.append(f"| {w['score']:.3f} | {w['scenario']} | {params} | {link} |")
        lines.append("")
    if s["axes"]:
        lines += [
            "## Score against each axis",
            "",
            "Spearman rank correlation of score with a "
            "numeric axis (or median score per value of a text axis).",
            "",
        ]
        for col, per in s["axes"].items():
            cells = []
            for lab, d in per.items():
                if "spearman" in d:
                    cells.append(f"{lab} {_fmt(d['spearman'], 2)}")
                else:
                    med = ", ".join(f"{k}: {v:.3f}" for k, v in d["median_by_value"].items())
                    cells.append(f"{lab} ({med})")
            lines.append(f"- `{col}`: " + ("; ".join(cells) or "-"))
        lines.append("")
    if s["failures"]:
        lines += ["## Failures", "", "| run_id | variant | error |", "|---|---|---|"]
        lines += [
            f"| `{f['run_id']}` | {f['variant']} | {f['error'].replace('|', '/')} |"
            for f in s["failures"]
        ]
        lines.append("")
    if figures:
        lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(lines)


def write_report(out: Path, plan: Any, result: Any, summary: dict[str, Any]) -> Path:
    """Write the figures and ``report.md`` into ``out``; returns the report path."""
    from stewart_twin.core.atomic import write_atomic

    out = Path(out)
    figures = _figures(out, plan, result, summary)
    path = out / "report.md"
    write_atomic(path, report_markdown(plan, result, summary, figures))
    return path
