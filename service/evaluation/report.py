"""The Markdown report of a run (``--report FILE.md``) and its PNG figures beside it."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from service.evaluation.metrics import (
    CONFIDENT,
    N_BINS,
    VERDICTS,
    CalibrationMetrics,
    Evaluation,
    group_metrics,
    size_metrics,
)
from service.evaluation.runner import RecordResult

# (title, key of group_metrics) of the per-group tables.
GROUPS = (
    ("label", "label"),
    ("fault size (mm)", "fault_size_mm"),
    ("load (hp)", "load_hp"),
    ("load (N)", "load_n"),
    ("sampling rate (Hz)", "fs_hz"),
    ("bearing", "bearing_model"),
    ("outer-race position", "or_position"),
)
MAX_EVIDENCE_LINES = 6


def write_report(evaluation: Evaluation, path: Path) -> list[Path]:
    """Write ``path`` (Markdown) and its figures beside it: ``<stem>_confusion.png``,
    ``<stem>_size.png``, ``<stem>_reliability.png`` and, per ``--group-by`` column,
    ``<stem>_reliability_<column>.png``; returns the files written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figures = {
        "confusion": path.with_name(f"{path.stem}_confusion.png"),
        "size": path.with_name(f"{path.stem}_size.png"),
        "reliability": path.with_name(f"{path.stem}_reliability.png"),
    }
    plot_confusion(evaluation, figures["confusion"])
    plot_sizes(evaluation.scored, figures["size"])
    plot_reliability({"all calls": evaluation.calibration}, figures["reliability"])
    for column, groups in evaluation.groups.items():
        png = path.with_name(f"{path.stem}_reliability_{_file_part(column)}.png")
        curves = {value: group.calibration for value, group in groups.items()}
        plot_reliability(curves, png, title=f"reliability by {column}")
        figures[f"reliability {column}"] = png
    path.write_text(
        render_report(evaluation, figures={name: png.name for name, png in figures.items()})
    )
    return [path, *figures.values()]


def render_report(evaluation: Evaluation, *, figures: Mapping[str, str] | None = None) -> str:
    """The report as Markdown text; ``figures`` names the PNGs of ``write_report``."""
    figures = figures or {}
    summary = evaluation.summary()
    run = summary["run"]
    lines = ["# bearing-cm evaluation", ""]
    lines += [
        f"* dataset: `{run.get('dataset', '')}`",
        f"* executor: {run.get('executor', '')}",
        f"* model matching: {'on' if run.get('model_matching', True) else 'off (ablation)'}",
        f"* algorithm version: {', '.join(run.get('algorithm_version', [])) or '-'}",
        f"* records scored: {summary['n_records']}, not scored: {summary['n_errors']}",
        f"* run time: {summary['elapsed_s']:.1f} s",
        "",
        "## Summary",
        "",
        "| metric | value |",
        "|---|---|",
    ]
    lines += [f"| {name} | {value} |" for name, value in figure_rows(summary).items()]
    lines += ["", "## Confusion matrix", "", "Rows: label; columns: prediction.", ""]
    lines += _confusion_table(summary["confusion"])
    if "confusion" in figures:
        lines += ["", f"![confusion matrix]({figures['confusion']})", ""]
    lines += ["", "## Calibration", ""]
    lines += _calibration_text(evaluation.calibration, figures.get("reliability"))
    order = list(figure_rows(summary))
    for column, groups in evaluation.groups.items():
        lines += _group_section(column, groups, figures.get(f"reliability {column}"), order)
    lines += ["", "## Metrics per group", ""]
    scored = evaluation.scored
    for title, key in GROUPS:
        rows = group_metrics(scored, key)
        if all(row["value"] is None for row in rows):
            continue
        lines += [f"### {title}", "", "| value | n | accuracy | no call |", "|---|---|---|---|"]
        lines += [
            f"| {_fmt(row['value'])} | {row['n']} | {_fmt(row['accuracy'])} | "
            f"{_fmt(row['no_call'])} |"
            for row in rows
        ]
        lines.append("")
    size = summary["size"]
    lines += ["## Size estimates", ""]
    if "size" in figures:
        lines += [f"![estimated vs true size]({figures['size']})", ""]
    lines += [
        f"{size['n']} correctly classified defects with a known size and a point estimate, "
        f'{size["n_below_resolution"]} reported below resolution ("smaller than X").',
        "",
        *size_lines(scored),
        "",
        "## Misclassified records",
        "",
    ]
    wrong = [r for r in scored if r.predicted != r.label]
    if not wrong:
        lines.append("None.")
    for r in wrong:
        lines += _misclassified(r)
    if evaluation.errors:
        lines += ["", "## Rows not scored", "", "| line | file | error |", "|---|---|---|"]
        lines += [
            f"| {e.get('row') or '-'} | {_escape(e.get('file') or '')} | "
            f"{_escape(e.get('error') or '')} |"
            for e in evaluation.errors
        ]
    return "\n".join(lines).rstrip() + "\n"


def figure_rows(figures: Mapping[str, Any]) -> dict[str, str]:
    """Metric name -> formatted value, for the whole run or one group (``figures()``).

    The summary table and every per-group table are built from these rows, so a figure
    added here is reported overall and per group alike.
    """
    rows = {
        "records": str(figures["n_records"]),
        "accuracy (healthy/outer/inner)": _fmt(figures["accuracy_race_healthy"]),
        "false-alarm rate": _fmt(figures["false_alarm_rate"]),
    }
    rows.update({f"recall {label}": _fmt(v) for label, v in figures["recall"].items()})
    size = figures["size"]
    rows.update(
        {
            "size: n": str(size["n"]),
            "size: MAE (mm)": _fmt(size["mae_mm"]),
            "size: Spearman": _fmt(size["spearman"]),
            "size: 80 % interval coverage": _fmt(size["coverage_80"]),
            "size: coverage incl. bounds": _fmt(size.get("coverage_80_all")),
            "size: below resolution": str(size.get("n_below_resolution", 0)),
        }
    )
    cal = figures["calibration"]
    at = f">= {cal['confident_threshold']}"
    rows.update(
        {
            "calls": str(cal["n_calls"]),
            "no_call (rate)": f"{cal['no_call']} ({_fmt(cal['no_call_rate'])})",
            f"ECE ({N_BINS} bins)": _fmt(cal["ece"]),
            "Brier score": _fmt(cal["brier"]),
            f"calls at confidence {at}": str(cal["n_confident"]),
            f"wrong calls at {at} (share of calls)": (
                f"{cal['confident_wrong']} ({_fmt(cal['confident_wrong_share'])})"
            ),
            f"right among calls at {at}": _fmt(cal["confident_accuracy"]),
        }
    )
    ball = figures["ball"]
    if ball["n"]:
        misses = ", ".join(f"{k} {v}" for k, v in ball["misses"].items() if v) or "none"
        rows["ball: misses called"] = misses
        rows[f"ball: called outer/inner at {at}"] = str(ball["confident_race_calls"])
    quality = figures["quality"]
    if quality["n_checked"]:
        rows["quality: failed / checked"] = f"{quality['n_failed']} / {quality['n_checked']}"
        rows.update({f"quality flag {k}": str(v) for k, v in quality["flags"].items()})
    return rows


def _group_section(
    column: str, groups: Mapping[str, Evaluation], png: str | None, order: list[str]
) -> list[str]:
    """Every figure per value of ``column``: one table, one column per group; the rows
    in the summary's ``order``."""
    values = list(groups)
    rows = {value: figure_rows(group.figures()) for value, group in groups.items()}
    names = list(dict.fromkeys([*order, *(name for table in rows.values() for name in table)]))
    lines = [
        "",
        f"## By {_escape(column)}",
        "",
        "| metric | " + " | ".join(_escape(v) for v in values) + " |",
        "|---" * (len(values) + 1) + "|",
    ]
    lines += [
        f"| {name} | " + " | ".join(rows[v].get(name, "-") for v in values) + " |" for name in names
    ]
    if png is not None:
        lines += ["", f"![reliability by {_escape(column)}]({png})"]
    for value, group in groups.items():
        lines += ["", f"### {_escape(column)} = {_escape(value)}: confusion", ""]
        lines += _confusion_table(group.confusion)
    return lines


def _calibration_text(cal: CalibrationMetrics, png: str | None) -> list[str]:
    lines = [
        f"Over the {cal.n_calls} calls (a no_call is not a call): confidence bin, mean "
        "confidence, share right.",
        "",
    ]
    if png is not None:
        lines += [f"![reliability diagram]({png})", ""]
    lines += ["| bin | n | mean confidence | share right |", "|---|---|---|---|"]
    lines += [
        f"| {b.lower:.1f}-{b.upper:.1f} | {b.n} | {_fmt(b.confidence)} | {_fmt(b.accuracy)} |"
        for b in cal.bins
        if b.n
    ]
    return lines


def plot_confusion(evaluation: Evaluation, path: Path) -> None:
    """Counts heat map, labels down, predictions across."""
    plt = _pyplot()
    confusion = evaluation.confusion
    labels = list(confusion) or ["(none)"]
    counts = [[confusion.get(label, {}).get(v, 0) for v in VERDICTS] for label in labels]
    fig, ax = plt.subplots(figsize=(6.0, 1.2 + 0.6 * len(labels)))
    image = ax.imshow(counts, cmap="Blues", aspect="auto")
    ax.set_xticks(range(len(VERDICTS)), labels=list(VERDICTS))
    ax.set_yticks(range(len(labels)), labels=labels)
    ax.set_xlabel("predicted")
    ax.set_ylabel("label")
    peak = max((max(row) for row in counts), default=0)
    for i, row in enumerate(counts):
        for j, value in enumerate(row):
            colour = "white" if peak and value > peak / 2 else "black"
            ax.text(j, i, str(value), ha="center", va="center", color=colour)
    fig.colorbar(image, ax=ax)
    ax.set_title("confusion matrix")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def size_lines(records: Sequence[RecordResult]) -> list[str]:
    """Markdown table of the size figures of ``records`` (a whole run or one group)."""
    every, large = size_metrics(records), size_metrics(records, min_true_size_mm=1.0)
    rows = [
        ("point estimates: n", every.n, large.n),
        ("MAE (mm)", every.mae_mm, large.mae_mm),
        ("Spearman", every.spearman, large.spearman),
        ("80 % interval coverage (points)", every.coverage_80, large.coverage_80),
        ("sized (point or bound): n", every.n_sized, large.n_sized),
        ("80 % interval coverage (all)", every.coverage_80_all, large.coverage_80_all),
        ("below resolution", every.n_below_resolution, large.n_below_resolution),
        ("point although below resolution", every.n_point_unresolved, large.n_point_unresolved),
    ]
    return ["| figure | all sizes | true size >= 1 mm |", "|---|---|---|"] + [
        f"| {name} | {_fmt(a)} | {_fmt(b)} |" for name, a, b in rows
    ]


def plot_sizes(records: Sequence[RecordResult], path: Path, *, title: str = "") -> None:
    """Estimated vs true size of the correctly classified defects of ``records``: points
    with their 80 % intervals, and "smaller than X" bounds as bars from 0 to X."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    known = [
        r
        for r in records
        if r.ok
        and r.predicted == r.label
        and r.fault_size_mm is not None
        and r.size_interval_mm is not None
    ]
    markers = {"outer": "o", "inner": "s", "ball": "^"}
    top = 0.0
    for label, marker in markers.items():
        points = [r for r in known if r.label == label and r.size_mm is not None]
        bounds = [r for r in known if r.label == label and r.size_mm is None]
        if points:
            x = [r.fault_size_mm for r in points]
            y = [r.size_mm for r in points]
            low = [r.size_mm - r.size_interval_mm[0] for r in points]  # type: ignore[operator,index]
            high = [r.size_interval_mm[1] - r.size_mm for r in points]  # type: ignore[operator,index]
            ax.errorbar(x, y, yerr=[low, high], fmt=marker, capsize=3, label=label, alpha=0.8)
        if bounds:
            x = [r.fault_size_mm for r in bounds]
            y = [r.size_interval_mm[1] for r in bounds]  # type: ignore[index]
            ax.vlines(x, 0.0, y, colors="grey", linewidth=1.0, alpha=0.6)
            ax.plot(x, y, "v", color="grey", label=f"{label}: smaller than", alpha=0.8)
        top = max(
            [top, *(r.fault_size_mm for r in known if r.label == label)]  # type: ignore[list-item]
            + [r.size_interval_mm[1] for r in known if r.label == label]
        )  # type: ignore[index]
    if known:
        ax.plot([0, top * 1.05], [0, top * 1.05], "k--", linewidth=0.8, label="y = x")
        ax.legend(fontsize="small")
    else:
        ax.text(0.5, 0.5, "no sized defects", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("true size (mm)")
    ax.set_ylabel("estimated size (mm)")
    ax.set_title(title or "estimated vs true defect size (80 % intervals)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_reliability(
    curves: Mapping[str, CalibrationMetrics], path: Path, *, title: str = "reliability diagram"
) -> None:
    """Share right against mean confidence per confidence bin, with the counts.

    One curve: bars over the bins; several (one per group): a line each.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    ax.plot([0, 1], [0, 1], "k--", linewidth=0.8, label="calibrated")
    ax.axvline(CONFIDENT, color="grey", linewidth=0.6, linestyle=":")
    drawn = False
    for name, cal in curves.items():
        bins = [b for b in cal.bins if b.n]
        if not bins:
            continue
        drawn = True
        label = f"{name} (n {cal.n_calls}, ECE {_fmt(cal.ece)})"
        x = [b.confidence for b in bins]
        y = [b.accuracy for b in bins]
        if len(curves) == 1:
            ax.bar(
                [b.lower for b in bins],
                y,
                width=1.0 / N_BINS,
                align="edge",
                alpha=0.4,
                edgecolor="C0",
                label=label,
            )
            ax.plot(x, y, "o", color="C0")
        else:
            ax.plot(x, y, "o-", label=label)
        for b in bins:
            if len(curves) == 1:  # the count at the foot of its bar
                ax.text(b.lower + 0.5 / N_BINS, 0.02, f"n {b.n}", ha="center", fontsize=7)
            else:
                ax.annotate(
                    str(b.n),
                    (b.confidence, b.accuracy),
                    textcoords="offset points",
                    xytext=(0, 5),
                    ha="center",
                    fontsize=7,
                )
    if not drawn:
        ax.text(0.5, 0.5, "no calls", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.12)
    ax.set_xlabel("confidence")
    ax.set_ylabel("share of calls right")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _file_part(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def _misclassified(r: RecordResult) -> list[str]:
    lines = [
        f"### {_escape(r.file)}",
        "",
        f"label **{r.label}**, predicted **{r.predicted}** "
        f"(confidence {_fmt(r.confidence)}); rpm {_fmt(r.rpm)}, fs {_fmt(r.fs_hz)} Hz, "
        f"shaft speed found {_hz(r.diagnosis.get('shaft_speed_hz'), 2)} Hz, "
        f"band {_band(r.diagnosis.get('band_hz'))}",
    ]
    match = r.diagnosis.get("signature_match") or {}
    if match:
        lines.append("signature match: " + ", ".join(f"{k} {_fmt(v)}" for k, v in match.items()))
    evidence = r.diagnosis.get("evidence") or []
    if evidence:
        lines += [
            "",
            "| family | harmonic | expected (Hz) | found (Hz) | SNR (dB) |",
            "|---|---|---|---|---|",
        ]
        for line in evidence[:MAX_EVIDENCE_LINES]:
            lines.append(
                f"| {line.get('family')} | {line.get('harmonic')} | "
                f"{_hz(line.get('expected_hz'))} | {_hz(line.get('found_hz'))} | "
                f"{_hz(line.get('snr_db'))} |"
            )
        if len(evidence) > MAX_EVIDENCE_LINES:
            lines.append(f"\n({len(evidence) - MAX_EVIDENCE_LINES} more lines)")
    else:
        lines.append("\nno significant fault lines.")
    notes = r.diagnosis.get("notes") or []
    if notes:
        lines += ["", "notes: " + "; ".join(_escape(str(n)) for n in notes)]
    quality = r.diagnosis.get("quality") or {}
    if quality.get("flags") or quality.get("ok") is False:
        flags = ", ".join(str(f) for f in quality.get("flags") or ()) or "-"
        lines += [
            "",
            f"record quality: {_escape(flags)}: {_escape(str(quality.get('message', '')))}",
        ]
    lines.append("")
    return lines


def _confusion_table(confusion: dict[str, dict[str, int]]) -> list[str]:
    out = ["| label \\ predicted | " + " | ".join(VERDICTS) + " | n |"]
    out.append("|---" * (len(VERDICTS) + 2) + "|")
    for label, row in confusion.items():
        counts = [row.get(v, 0) for v in VERDICTS]
        out.append(f"| {label} | " + " | ".join(str(c) for c in counts) + f" | {sum(counts)} |")
    return out


def _band(band: Any) -> str:
    if not band or len(band) != 2 or None in band:
        return "-"
    return f"{band[0]:.0f}-{band[1]:.0f} Hz"


def _hz(value: Any, decimals: int = 1) -> str:
    return "-" if value is None else f"{float(value):.{decimals}f}"


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return _escape(str(value))


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
