"""The scores of a run: confusion matrix, accuracy, recall, false alarms, sizing.

Definitions (docs/contracts.md, Evaluation JSON; README.md, "The Evaluation JSON"):

* ``confusion[true][predicted]``: counts; every true label gets all five verdicts.
* ``accuracy_race_healthy``: share of records labelled healthy, outer or inner whose
  prediction equals the label (ball faults are left out: the hardest class, reported
  in ``recall``). ``None`` without such records.
* ``recall[label]``: share of the records of that label predicted as that label.
* ``false_alarm_rate``: share of healthy records called outer, inner or ball (a
  ``no_call`` is not an alarm). ``None`` without healthy records.
* ``size``: over correctly classified defects with a known true size and a point
  estimate: ``n``, ``mae_mm``, ``spearman`` (rank correlation of estimate and truth;
  ``None`` below 3 pairs or with a constant side), ``coverage_80`` (share of true sizes
  inside the 80 % interval). Beside them, over every correctly classified defect with a
  known size and an interval, point or bound: ``n_sized``, ``coverage_80_all``,
  ``n_below_resolution`` (reported as "smaller than X", interval ``[0, X]``) and
  ``n_point_unresolved`` (a point estimate although the true size is below what the
  record resolves, ``size_resolution_mm``: should be 0). ``size_min_1mm``: the same
  over true sizes of at least 1 mm. ``size_metrics`` takes any list of records, so a
  group's figures are the same call on the group.

* ``calibration``: over the *calls* (records predicted healthy, outer, inner or ball
  with a confidence; a ``no_call`` is not a call, counted in ``no_call`` and
  ``no_call_rate``). A call is right when it equals the label (so a label outside
  ``LABELS`` is never called right). ``ece``: expected calibration error over
  ``N_BINS`` equal-width confidence bins, ``sum_b n_b / n * |accuracy_b - confidence_b|``
  (Guo et al. 2017, eq. 3), bin ``b`` holding ``b / N_BINS <= confidence <
  (b + 1) / N_BINS`` (1 in the last); ``brier``: mean of ``(confidence - right)^2``,
  right 1 or 0 (Brier 1950); at ``CONFIDENT`` and above: ``n_confident`` calls,
  ``confident_wrong`` of them wrong, ``confident_wrong_share`` (confident_wrong /
  n_calls), ``confident_accuracy`` (share right among them); ``bins`` (the reliability
  diagram).
* ``ball``: ``n``, ``recall``, ``misses`` (what the other ball records were called) and
  ``confident_race_calls`` (ball records called outer or inner at ``CONFIDENT`` or
  above, which are also among ``confident_wrong``).
* ``quality``: records whose diagnosis carries a quality check (``n_checked``), those
  that failed it (``n_failed``) and the records per flag (``flags``).
* ``groups``: ``{column: {value: the figures above}}`` for each ``group_by`` column,
  built by ``build_evaluation`` on the records of each group (``group_records``).

Records that failed (decode or diagnosis error) are not scored: they are listed in
``errors`` with the manifest rows that could not be read.

References: Guo, C., Pleiss, G., Sun, Y. and Weinberger, K. Q. (2017), On calibration of
modern neural networks, ICML, PMLR 70, 1321-1330. Brier, G. W. (1950), Verification of
forecasts expressed in terms of probability, Monthly Weather Review 78(1), 1-3.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from service.evaluation.dataset import KNOWN_COLUMNS
from service.evaluation.runner import RecordResult

VERDICTS = ("healthy", "outer", "inner", "ball", "no_call")
FAULTS = ("outer", "inner", "ball")
RACE_HEALTHY = ("healthy", "outer", "inner")
# The labels the figures know; any other manifest label is scored as its own class.
LABELS = ("healthy", *FAULTS)
CALLS = LABELS  # the verdicts that are a call; no_call is not
N_BINS = 10  # equal-width confidence bins of the ECE and the reliability diagram
CONFIDENT = 0.9  # "a confident call" from here up
# The fields the Evaluation JSON has first, in this order (its original contract).
CONTRACT_FIGURES = (
    "n_records",
    "confusion",
    "accuracy_race_healthy",
    "recall",
    "false_alarm_rate",
    "size",
)
EMPTY_GROUP = "(empty)"  # the group of the records with an empty manifest cell


@dataclass(frozen=True)
class SizeMetrics:
    n: int
    mae_mm: float | None
    spearman: float | None
    coverage_80: float | None
    n_sized: int = 0
    coverage_80_all: float | None = None
    n_below_resolution: int = 0
    n_point_unresolved: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "n": self.n,
            "mae_mm": self.mae_mm,
            "spearman": self.spearman,
            "coverage_80": self.coverage_80,
            "n_sized": self.n_sized,
            "coverage_80_all": self.coverage_80_all,
            "n_below_resolution": self.n_below_resolution,
            "n_point_unresolved": self.n_point_unresolved,
        }


@dataclass(frozen=True)
class ReliabilityBin:
    """One confidence bin: ``lower <= confidence < upper`` (1 included in the last)."""

    lower: float
    upper: float
    n: int
    confidence: float | None
    accuracy: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "lower": self.lower,
            "upper": self.upper,
            "n": self.n,
            "confidence": self.confidence,
            "accuracy": self.accuracy,
        }


@dataclass(frozen=True)
class CalibrationMetrics:
    n_calls: int
    no_call: int
    no_call_rate: float | None
    ece: float | None
    brier: float | None
    n_confident: int
    confident_wrong: int
    confident_wrong_share: float | None
    confident_accuracy: float | None
    bins: tuple[ReliabilityBin, ...]

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_calls": self.n_calls,
            "no_call": self.no_call,
            "no_call_rate": self.no_call_rate,
            "ece": self.ece,
            "brier": self.brier,
            "confident_threshold": CONFIDENT,
            "n_confident": self.n_confident,
            "confident_wrong": self.confident_wrong,
            "confident_wrong_share": self.confident_wrong_share,
            "confident_accuracy": self.confident_accuracy,
            "bins": [b.to_dict() for b in self.bins],
        }


@dataclass(frozen=True)
class Evaluation:
    """The result of ``evaluate_dataset``; ``to_dict()`` is the Evaluation JSON.

    ``groups[column][value]`` is the ``Evaluation`` of that group's records.
    """

    n_records: int
    confusion: dict[str, dict[str, int]]
    accuracy_race_healthy: float | None
    recall: dict[str, float]
    false_alarm_rate: float | None
    size: SizeMetrics
    calibration: CalibrationMetrics
    ball: dict[str, Any]
    quality: dict[str, Any]
    records: tuple[RecordResult, ...]
    elapsed_s: float
    errors: tuple[dict[str, Any], ...] = ()
    run: dict[str, Any] = field(default_factory=dict)
    groups: dict[str, dict[str, Evaluation]] = field(default_factory=dict)

    def figures(self) -> dict[str, Any]:
        """Every figure computed from the scored records: the summary of one group.

        A figure added here comes out overall and per group alike.
        """
        return {
            "n_records": self.n_records,
            "confusion": self.confusion,
            "accuracy_race_healthy": self.accuracy_race_healthy,
            "recall": self.recall,
            "false_alarm_rate": self.false_alarm_rate,
            "size": self.size.to_dict(),
            "size_min_1mm": size_metrics(self.scored, min_true_size_mm=1.0).to_dict(),
            "calibration": self.calibration.to_dict(),
            "ball": self.ball,
            "quality": self.quality,
        }

    def to_dict(self, *, include_records: bool = True) -> dict[str, Any]:
        figures = self.figures()
        out: dict[str, Any] = {name: figures.pop(name) for name in CONTRACT_FIGURES}
        if include_records:
            out["records"] = [r.to_dict() for r in self.records if r.ok]
        out["elapsed_s"] = self.elapsed_s
        # Extras, after the original fields.
        out.update(figures)
        out["groups"] = {
            column: {value: group.figures() for value, group in groups.items()}
            for column, groups in self.groups.items()
        }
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
    group_by: Sequence[str] = (),
) -> Evaluation:
    """Score ``results`` (in manifest order); failed records go to ``errors``.

    For each column of ``group_by``, every group of scored records (``group_records``)
    is scored by this same function: each group gets every figure the whole run gets.
    """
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
        calibration=calibration_metrics(scored),
        ball=ball_metrics(scored),
        quality=quality_counts(scored),
        records=ordered,
        elapsed_s=round(float(elapsed_s), 3),
        errors=(*errors, *failed),
        run=dict(run or {}),
        groups={
            column: {
                value: build_evaluation(members, elapsed_s=0.0)
                for value, members in group_records(scored, column).items()
            }
            for column in dict.fromkeys(group_by)
        },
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


def size_metrics(results: Iterable[RecordResult], *, min_true_size_mm: float = 0.0) -> SizeMetrics:
    """Size figures over the correctly classified defects of ``results`` (any subset)."""
    known = [
        r
        for r in results
        if r.label in FAULTS
        and r.predicted == r.label
        and r.fault_size_mm is not None
        and r.fault_size_mm >= min_true_size_mm
    ]
    sized = [r for r in known if r.size_interval_mm is not None]
    below = [r for r in sized if r.diagnosis.get("size_below_resolution")]
    unresolved = [
        r
        for r in known
        if r.size_mm is not None
        and r.diagnosis.get("size_resolution_mm") is not None
        and r.fault_size_mm < r.diagnosis["size_resolution_mm"]  # type: ignore[operator]
    ]
    extra: dict[str, Any] = {
        "n_sized": len(sized),
        "coverage_80_all": _share(sum(_covers(r) for r in sized), len(sized)),
        "n_below_resolution": len(below),
        "n_point_unresolved": len(unresolved),
    }
    pairs = [r for r in known if r.size_mm is not None]
    if not pairs:
        return SizeMetrics(n=0, mae_mm=None, spearman=None, coverage_80=None, **extra)
    truth = [float(r.fault_size_mm) for r in pairs]  # type: ignore[arg-type]
    estimate = [float(r.size_mm) for r in pairs]  # type: ignore[arg-type]
    mae = sum(abs(e - t) for e, t in zip(estimate, truth, strict=True)) / len(pairs)
    with_interval = [r for r in pairs if r.size_interval_mm is not None]
    return SizeMetrics(
        n=len(pairs),
        mae_mm=_round(mae),
        spearman=spearman(estimate, truth),
        coverage_80=_share(sum(_covers(r) for r in with_interval), len(with_interval)),
        **extra,
    )


def _covers(r: RecordResult) -> bool:
    low, high = r.size_interval_mm  # type: ignore[misc]
    return bool(low <= r.fault_size_mm <= high)  # type: ignore[operator]


def spearman(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Spearman's rank correlation (average ranks for ties); None when undefined."""
    if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
        return None
    from scipy.stats import spearmanr

    value = float(spearmanr(x, y).statistic)
    return _round(value) if math.isfinite(value) else None


def calibration_metrics(results: Iterable[RecordResult]) -> CalibrationMetrics:
    """The calibration figures of scored ``results`` (module docstring)."""
    scored = list(results)
    calls = [
        (float(r.confidence), r.predicted == r.label)
        for r in scored
        if r.predicted in CALLS and r.confidence is not None
    ]
    members: list[list[tuple[float, bool]]] = [[] for _ in range(N_BINS)]
    for call in calls:
        members[min(max(int(call[0] * N_BINS), 0), N_BINS - 1)].append(call)
    n = len(calls)
    ece = sum(
        abs(sum(right for _, right in chosen) - sum(c for c, _ in chosen)) / n
        for chosen in members
        if chosen
    )
    confident = [right for confidence, right in calls if confidence >= CONFIDENT]
    wrong = len(confident) - sum(confident)
    no_call = sum(r.predicted == "no_call" for r in scored)
    return CalibrationMetrics(
        n_calls=n,
        no_call=no_call,
        no_call_rate=_share(no_call, len(scored)),
        ece=None if n == 0 else _round(ece),
        brier=None if n == 0 else _round(sum((c - right) ** 2 for c, right in calls) / n),
        n_confident=len(confident),
        confident_wrong=wrong,
        confident_wrong_share=_share(wrong, n),
        confident_accuracy=_share(sum(confident), len(confident)),
        bins=tuple(
            ReliabilityBin(
                lower=_round(b / N_BINS),
                upper=_round((b + 1) / N_BINS),
                n=len(chosen),
                confidence=_round(sum(c for c, _ in chosen) / len(chosen)) if chosen else None,
                accuracy=_share(sum(right for _, right in chosen), len(chosen)),
            )
            for b, chosen in enumerate(members)
        ),
    )


def ball_metrics(results: Iterable[RecordResult]) -> dict[str, Any]:
    """Ball faults: recall, what the misses were called, confident race calls."""
    balls = [r for r in results if r.label == "ball"]
    misses = {v: 0 for v in VERDICTS if v != "ball"}
    for r in balls:
        if r.predicted != "ball":
            misses[r.predicted or "no_call"] += 1
    confident_race = sum(
        r.predicted in ("outer", "inner") and r.confidence is not None and r.confidence >= CONFIDENT
        for r in balls
    )
    return {
        "n": len(balls),
        "recall": _share(len(balls) - sum(misses.values()), len(balls)),
        "misses": misses,
        "confident_race_calls": confident_race,
    }


def quality_counts(results: Iterable[RecordResult]) -> dict[str, Any]:
    """Records per quality flag, among those whose diagnosis carries a ``quality``."""
    checked = [
        r.diagnosis["quality"] for r in results if isinstance(r.diagnosis.get("quality"), dict)
    ]
    flags: dict[str, int] = {}
    for quality in checked:
        for flag in dict.fromkeys(quality.get("flags") or ()):
            flags[str(flag)] = flags.get(str(flag), 0) + 1
    return {
        "n_checked": len(checked),
        "n_failed": sum(quality.get("ok") is False for quality in checked),
        "flags": dict(sorted(flags.items())),
    }


def group_records(results: Iterable[RecordResult], column: str) -> dict[str, list[RecordResult]]:
    """The records of each value of a manifest column, in display order.

    Keys are text: the value as the manifest gives it (numbers of the columns the
    evaluation reads, such as ``load_hp``, without a trailing ``.0``), ``EMPTY_GROUP``
    for an empty cell. ``label`` groups by the scored (lower-case) label; ``rpm`` and
    ``fs`` by the value used (the manifest's, else the file's).
    """
    groups: dict[Any, list[RecordResult]] = {}
    for r in results:
        groups.setdefault(group_value(r, column), []).append(r)
    order = _label_order(groups) if column == "label" else sorted(groups, key=_sort_key)
    return {EMPTY_GROUP if value is None else str(value): groups[value] for value in order}


def group_metrics(results: Iterable[RecordResult], key: str) -> list[dict[str, Any]]:
    """Per value of a manifest field: n, accuracy (prediction == label), no-call share."""
    return [
        {
            "value": None if value == EMPTY_GROUP else value,
            "n": len(members),
            "accuracy": _share(sum(r.predicted == r.label for r in members), len(members)),
            "no_call": _share(sum(r.predicted == "no_call" for r in members), len(members)),
        }
        for value, members in group_records(results, key).items()
    ]


def group_value(result: RecordResult, key: str) -> Any:
    """The value of manifest column ``key`` for a record (None: empty)."""
    columns = result.manifest.get("columns") or {}
    if key in columns:
        value = columns[key]
    elif key == "label":
        return result.label
    elif key == "file":
        return result.file
    elif key in ("fs", "fs_hz"):
        value = result.fs_hz
    elif key == "rpm":
        value = result.rpm
    elif key in KNOWN_COLUMNS:
        value = result.manifest.get(key)
    else:
        value = None
    if isinstance(value, float):
        return _compact(value)
    return value if value not in ("", None) else None


def _compact(value: float) -> float | int:
    return int(value) if float(value).is_integer() else round(value, 4)


def _sort_key(value: Any) -> tuple[int, Any]:
    """Numbers (and numeric text) ascending, then text, then the empty group."""
    if value is None:
        return (2, "")
    if isinstance(value, int | float):
        return (0, value)
    try:
        number = float(value)
    except ValueError:
        return (1, str(value))
    return (0, number) if math.isfinite(number) else (1, str(value))


def _label_order(labels: Iterable[str]) -> list[str]:
    known = [v for v in VERDICTS if v in labels]
    return known + sorted(set(labels) - set(known))


def _share(count: int, total: int) -> float | None:
    return None if total == 0 else _round(count / total)


def _round(value: float) -> float:
    return round(float(value), 6)
