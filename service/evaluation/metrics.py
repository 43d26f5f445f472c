"""The scores of a run: confusion matrix, accuracy, recall, false alarms, sizing.

Definitions (docs/contracts.md, Evaluation JSON):

* ``confusion[true][predicted]``: counts; every true label gets all five verdicts.
* ``accuracy_race_healthy``: share of records labelled healthy, outer or inner whose
  prediction equals the label (ball faults are left out: the hardest class, reported
  in ``recall``). ``None`` without such records.
* ``recall[label]``: share of the records of that label predicted as that label.
* ``false_alarm_rate``: share of healthy records called outer, inner or ball (a
  ``no_call`` is not an alarm). ``None`` without healthy records.
* ``size``: over correctly classified defects with a known true size and an estimate:
  ``n``, ``mae_mm``, ``spearman`` (rank correlation of estimate and truth; ``None``
  below 3 pairs or with a constant side), ``coverage_80`` (share of true sizes inside
  the 80 % interval, among those with an interval).

Records that failed (decode or diagnosis error) are not scored: they are listed in
``errors`` with the manifest rows that could not be read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from service.evaluation.runner import RecordResult

VERDICTS = ("healthy", "outer", "inner", "ball", "no_call")
FAULTS = ("outer", "inner", "ball")
RACE_HEALTHY = ("healthy", "outer", "inner")
# The labels the figures know; any other manifest label is scored as its own class.
LABELS = ("healthy", *FAULTS)


@dataclass(frozen=True)
class SizeMetrics:
    n: int
    mae_mm: float | None
    spearman: float | None
    coverage_80: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "n": self.n,
            "mae_mm": self.mae_mm,
            "spearman": self.spearman,
            "coverage_80": self.coverage_80,
        }


@dataclass(frozen=True)
class Evaluation:
    """The result of ``evaluate_dataset``; ``to_dict()`` is the Evaluation JSON."""

    n_records: int
    confusion: dict[str, dict[str, int]]
    accuracy_race_healthy: float | None
    recall: dict[str, float]
    false_alarm_rate: float | None
    size: SizeMetrics
    records: tuple[RecordResult, ...]
    elapsed_s: float
    errors: tuple[dict[str, Any], ...] = ()
    run: dict[str, Any] = field(default_factory=dict)

    def to_dict(self, *, include_records: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "n_records": self.n_records,
            "confusion": self.confusion,
            "accuracy_race_healthy": self.accuracy_race_healthy,
            "recall": self.recall,
            "false_alarm_rate": self.false_alarm_rate,
            "size": self.size.to_dict(),
        }
        if include_records:
            out["records"] = [r.to_dict() for r in self.records if r.ok]
        out["elapsed_s"] = self.elapsed_s
        # Extras, beside the contract's fields.
        out["n_errors"] = len(self.errors)
        out["errors"] = list(self.errors)
        out["run"] = dict(self.run)
        return out

    def summary(self) -> dict[str, Any]:
        """The Evaluation JSON without the per-record list."""
        return self.to_dict(include_records=False)

    @property
    def scored(self) -> tuple[RecordResult, ...]:
        return tuple(r for r in self.records if r.ok)


def build_evaluation(
    results: Sequence[RecordResult],
    *,
    elapsed_s: float,
    errors: Iterable[dict[str, Any]] = (),
    run: dict[str, Any] | None = None,
) -> Evaluation:
    """Score ``results`` (in manifest order); failed records go to ``errors``."""
    ordered = tuple(sorted(results, key=lambda r: r.index))
    scored = [r for r in ordered if r.ok]
    failed = [
        {"row": r.manifest.get("row"), "file": r.file, "error": r.error}
        for r in ordered
        if not r.ok
    ]
    return Evaluation(
        n_records=len(scored),
        confusion=confusion_matrix(scored),
        accuracy_race_healthy=accuracy_race_healthy(scored),
        recall=recall(scored),
        false_alarm_rate=false_alarm_rate(scored),
        size=size_metrics(scored),
        records=ordered,
        elapsed_s=round(float(elapsed_s), 3),
        errors=(*errors, *failed),
        run=dict(run or {}),
    )


def confusion_matrix(results: Iterable[RecordResult]) -> dict[str, dict[str, int]]:
    out: dict[str, dict[str, int]] = {}
    for r in results:
        row = out.setdefault(r.label, dict.fromkeys(VERDICTS, 0))
        predicted = r.predicted or "no_call"
        row[predicted] = row.get(predicted, 0) + 1
    return {label: out[label] for label in _label_order(out)}


def accuracy_race_healthy(results: Iterable[RecordResult]) -> float | None:
    chosen = [r for r in results if r.label in RACE_HEALTHY]
    return _share(sum(r.predicted == r.label for r in chosen), len(chosen))


def recall(results: Iterable[RecordResult]) -> dict[str, float]:
    by_label: dict[str, list[bool]] = {}
    for r in results:
        by_label.setdefault(r.label, []).append(r.predicted == r.label)
    return {
        label: _round(sum(by_label[label]) / len(by_label[label]))
        for label in _label_order(by_label)
    }


def false_alarm_rate(results: Iterable[RecordResult]) -> float | None:
    healthy = [r for r in results if r.label == "healthy"]
    return _share(sum(r.predicted in FAULTS for r in healthy), len(healthy))


def size_metrics(results: Iterable[RecordResult]) -> SizeMetrics:
    pairs = [
        r
        for r in results
        if r.label in FAULTS
        and r.predicted == r.label
        and r.fault_size_mm is not None
        and r.size_mm is not None
    ]
    if not pairs:
        return SizeMetrics(n=0, mae_mm=None, spearman=None, coverage_80=None)
    truth = [float(r.fault_size_mm) for r in pairs]  # type: ignore[arg-type]
    estimate = [float(r.size_mm) for r in pairs]  # type: ignore[arg-type]
    mae = sum(abs(e - t) for e, t in zip(estimate, truth, strict=True)) / len(pairs)
    with_interval = [r for r in pairs if r.size_interval_mm is not None]
    covered = sum(
        r.size_interval_mm[0] <= r.fault_size_mm <= r.size_interval_mm[1]  # type: ignore[index,operator]
        for r in with_interval
    )
    return SizeMetrics(
        n=len(pairs),
        mae_mm=_round(mae),
        spearman=spearman(estimate, truth),
        coverage_80=_share(covered, len(with_interval)),
    )


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (average ranks for ties); None when undefined."""
    if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
        return None
    from scipy.stats import spearmanr

    value = float(spearmanr(x, y).statistic)
    return _round(value) if math.isfinite(value) else None


def group_metrics(results: Iterable[RecordResult], key: str) -> list[dict[str, Any]]:
    """Per value of a manifest field: n, accuracy (prediction == label), no-call share."""
    groups: dict[Any, list[RecordResult]] = {}
    for r in results:
        groups.setdefault(group_value(r, key), []).append(r)
    rows = []
    order = _label_order(groups) if key == "label" else sorted(groups, key=_sort_key)
    for value in order:
        members = groups[value]
        rows.append(
            {
                "value": value,
                "n": len(members),
                "accuracy": _share(sum(r.predicted == r.label for r in members), len(members)),
                "no_call": _share(sum(r.predicted == "no_call" for r in members), len(members)),
            }
        )
    return rows


def group_value(result: RecordResult, key: str) -> Any:
    if key == "label":
        return result.label
    if key == "fs_hz":
        return None if result.fs_hz is None else _compact(result.fs_hz)
    value = result.manifest.get(key)
    if isinstance(value, float):
        return _compact(value)
    return value if value not in ("", None) else None


def _compact(value: float) -> float | int:
    return int(value) if float(value).is_integer() else round(value, 4)


def _sort_key(value: Any) -> tuple[int, Any]:
    if value is None:
        return (2, "")
    if isinstance(value, int | float):
        return (0, value)
    return (1, str(value))


def _label_order(labels: Iterable[str]) -> list[str]:
    known = [v for v in VERDICTS if v in labels]
    return known + sorted(set(labels) - set(known))


def _share(count: int, total: int) -> float | None:
    return None if total == 0 else _round(count / total)


def _round(value: float) -> float:
    return round(float(value), 6)
