"""The scores of a run, on hand-made results with known answers."""

from __future__ import annotations

import io

import pytest

from service.evaluation import build_evaluation
from service.evaluation.metrics import size_metrics, spearman
from service.evaluation.progress import Progress
from service.evaluation.runner import RecordResult


def _result(
    index: int,
    label: str,
    predicted: str | None,
    *,
    size: float | None = None,
    true_size: float | None = None,
    interval: tuple[float, float] | None = None,
    error: str | None = None,
) -> RecordResult:
    return RecordResult(
        index=index,
        file=f"r{index}.npz",
        label=label,
        predicted=predicted,
        confidence=None if predicted is None else 0.9,
        size_mm=size,
        size_interval_mm=interval,
        manifest={"row": index + 2, "fault_size_mm": true_size},
        error=error,
    )


RESULTS = [
    _result(0, "healthy", "healthy"),
    _result(1, "healthy", "outer"),  # a false alarm
    _result(2, "healthy", "no_call"),  # not an alarm
    _result(3, "outer", "outer", size=0.5, true_size=0.4, interval=(0.3, 0.8)),
    _result(4, "outer", "outer", size=1.0, true_size=0.6, interval=(0.7, 1.4)),  # not covered
    _result(5, "inner", "inner", size=1.5, true_size=1.2, interval=(1.0, 2.0)),
    _result(6, "inner", "outer", size=0.9, true_size=0.2),  # wrong class: no size score
    _result(7, "ball", "no_call", true_size=0.5),
    _result(8, "ball", "ball"),  # right, but no size estimate
    _result(9, "outer", None, error="ValueError: broken file"),
]


def test_scores_follow_the_design_definitions() -> None:
    evaluation = build_evaluation(RESULTS, elapsed_s=1.23456)
    assert evaluation.n_records == 9
    assert evaluation.confusion == {
        "healthy": {"healthy": 1, "outer": 1, "inner": 0, "ball": 0, "no_call": 1},
        "outer": {"healthy": 0, "outer": 2, "inner": 0, "ball": 0, "no_call": 0},
        "inner": {"healthy": 0, "outer": 1, "inner": 1, "ball": 0, "no_call": 0},
        "ball": {"healthy": 0, "outer": 0, "inner": 0, "ball": 1, "no_call": 1},
    }
    # healthy/outer/inner only: 1 + 2 + 1 right out of 3 + 2 + 2.
    assert evaluation.accuracy_race_healthy == pytest.approx(4 / 7, abs=1e-6)
    assert evaluation.recall == {
        "healthy": pytest.approx(1 / 3, abs=1e-6),
        "outer": 1.0,
        "inner": 0.5,
        "ball": 0.5,
    }
    assert evaluation.false_alarm_rate == pytest.approx(1 / 3, abs=1e-6)
    size = evaluation.size
    assert size.n == 3
    assert size.mae_mm == pytest.approx((0.1 + 0.4 + 0.3) / 3, abs=1e-6)
    assert size.spearman == pytest.approx(1.0)  # estimates rank as the truth does
    assert size.coverage_80 == pytest.approx(2 / 3, abs=1e-6)
    assert evaluation.elapsed_s == 1.235
    assert evaluation.errors == ({"row": 11, "file": "r9.npz", "error": "ValueError: broken file"},)


def test_json_has_the_design_fields_in_order() -> None:
    data = build_evaluation(RESULTS, elapsed_s=1.0).to_dict()
    design = [
        "n_records",
        "confusion",
        "accuracy_race_healthy",
        "recall",
        "false_alarm_rate",
        "size",
        "records",
        "elapsed_s",
    ]
    assert list(data)[: len(design)] == design
    assert list(data["size"])[:4] == ["n", "mae_mm", "spearman", "coverage_80"]
    record = data["records"][3]
    assert list(record)[:6] == [
        "file",
        "label",
        "predicted",
        "confidence",
        "size_mm",
        "size_interval_mm",
    ]
    assert record["size_interval_mm"] == [0.3, 0.8]
    assert len(data["records"]) == 9  # the failed record is in "errors", not scored


def test_empty_classes_give_none_not_zero() -> None:
    evaluation = build_evaluation([_result(0, "ball", "ball")], elapsed_s=0.0)
    assert evaluation.accuracy_race_healthy is None
    assert evaluation.false_alarm_rate is None
    assert evaluation.size.n == 0 and evaluation.size.mae_mm is None


def test_spearman_is_undefined_for_few_or_constant_pairs() -> None:
    assert spearman([1.0, 2.0], [1.0, 2.0]) is None
    assert spearman([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]) is None
    assert spearman([3.0, 2.0, 1.0], [1.0, 2.0, 3.0]) == pytest.approx(-1.0)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_draws_on_a_terminal_only() -> None:
    terminal = _Terminal()
    bar = Progress(2, stream=terminal)
    bar.advance()
    bar.advance(failed=True)
    bar.close()
    assert "2/2" in terminal.getvalue() and "1 failed" in terminal.getvalue()
    pipe = io.StringIO()
    quiet = Progress(2, stream=pipe)
    quiet.advance()
    quiet.close()
    assert pipe.getvalue() == ""


def _bounded(index: int, true_size: float, bound: float) -> RecordResult:
    """An outer-race record sized "smaller than ``bound``"."""
    return RecordResult(
        index=index,
        file=f"b{index}.npz",
        label="outer",
        predicted="outer",
        confidence=0.9,
        size_mm=None,
        size_interval_mm=(0.0, bound),
        manifest={"row": index + 2, "fault_size_mm": true_size},
        diagnosis={"size_below_resolution": True, "size_resolution_mm": bound},
    )


def test_size_figures_count_bounds_and_points_that_the_record_cannot_resolve() -> None:
    unresolved_point = RecordResult(
        index=20,
        file="p.npz",
        label="inner",
        predicted="inner",
        confidence=0.9,
        size_mm=1.1,
        size_interval_mm=(0.9, 2.0),
        manifest={"row": 22, "fault_size_mm": 0.5},
        diagnosis={"size_below_resolution": False, "size_resolution_mm": 0.8},
    )
    records = [*RESULTS, _bounded(10, 0.3, 0.7), _bounded(11, 2.0, 1.2), unresolved_point]
    size = size_metrics(records)
    # points: records 3, 4, 5 and the unresolved one; bounds: 10 (covers), 11 (misses)
    assert size.n == 4
    assert size.n_sized == 6
    assert size.n_below_resolution == 2
    assert size.n_point_unresolved == 1
    assert size.coverage_80 == pytest.approx(2 / 4)
    assert size.coverage_80_all == pytest.approx(3 / 6)
    large = size_metrics(records, min_true_size_mm=1.0)
    assert (large.n, large.n_sized, large.n_below_resolution) == (1, 2, 1)
    assert build_evaluation(records, elapsed_s=0.0).to_dict()["size_min_1mm"] == large.to_dict()
