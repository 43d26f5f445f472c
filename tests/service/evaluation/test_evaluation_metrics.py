"""The scores of a run (confusion, sizing, calibration, groups), on hand-made results with
known answers."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import pytest

from service.evaluation import build_evaluation, render_report
from service.evaluation.dataset import read_dataset
from service.evaluation.metrics import (
    EMPTY_GROUP,
    calibration_metrics,
    group_records,
    size_metrics,
    spearman,
)
from service.evaluation.progress import Progress
from service.evaluation.runner import RecordResult, RecordTask, result_from_diagnosis


def _result(
    index: int,
    label: str,
    predicted: str | None,
    *,
    size: float | None = None,
    true_size: float | None = None,
    interval: tuple[float, float] | None = None,
    error: str | None = None,
    confidence: float = 0.9,
    manifest: dict[str, Any] | None = None,
    quality: dict[str, Any] | None = None,
) -> RecordResult:
    return RecordResult(
        index=index,
        file=f"r{index}.npz",
        label=label,
        predicted=predicted,
        confidence=None if predicted is None else confidence,
        size_mm=size,
        size_interval_mm=interval,
        manifest={"row": index + 2, "fault_size_mm": true_size, **(manifest or {})},
        diagnosis={} if quality is None else {"quality": quality},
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


def test_ten_calls_at_095_with_nine_right() -> None:
    results = [_result(i, "outer", "outer", confidence=0.95) for i in range(9)]
    results.append(_result(9, "outer", "inner", confidence=0.95))
    cal = calibration_metrics(results)
    assert cal.n_calls == 10
    assert cal.ece == 0.05  # |0.9 - 0.95|, one bin
    # 9 right at (0.95 - 1)^2, 1 wrong at 0.95^2.
    assert cal.brier == pytest.approx((9 * 0.05**2 + 0.95**2) / 10, abs=1e-6)
    assert (cal.n_confident, cal.confident_wrong) == (10, 1)
    assert cal.confident_wrong_share == 0.1
    assert cal.confident_accuracy == 0.9
    bins = {b.lower: b for b in cal.bins}
    assert len(cal.bins) == 10 and bins[0.9].n == 10 and bins[0.9].accuracy == 0.9
    assert sum(b.n for b in cal.bins) == 10


def test_ece_weights_the_bins_by_count_and_no_calls_are_not_calls() -> None:
    # 4 calls at 0.25, 1 right (calibrated); 6 at 0.75, 3 right (off by 0.25).
    results = [
        _result(i, "inner", "inner" if i < 1 else "healthy", confidence=0.25) for i in range(4)
    ]
    results += [
        _result(4 + i, "inner", "inner" if i < 3 else "outer", confidence=0.75) for i in range(6)
    ]
    # A no_call at any confidence is not a call: counted apart.
    results += [
        _result(10, "inner", "no_call", confidence=0.99),
        _result(11, "healthy", "no_call", confidence=0.2),
    ]
    cal = calibration_metrics(results)
    assert cal.n_calls == 10
    assert cal.ece == pytest.approx(0.6 * 0.25, abs=1e-9)
    # At 0.25: 1 right (0.75^2), 3 wrong (0.25^2); at 0.75: 3 right (0.25^2), 3 wrong (0.75^2).
    assert cal.brier == pytest.approx((4 * 0.75**2 + 6 * 0.25**2) / 10, abs=1e-6)
    assert (cal.no_call, cal.no_call_rate) == (2, pytest.approx(2 / 12, abs=1e-6))
    assert (cal.n_confident, cal.confident_wrong, cal.confident_accuracy) == (0, 0, None)
    assert cal.confident_wrong_share == 0.0


def test_confident_wrong_counts_ball_called_race_and_labels_of_their_own() -> None:
    results = [
        _result(0, "ball", "outer", confidence=0.95),  # confident wrong, a ball fault called race
        _result(1, "ball", "inner", confidence=0.9),  # 0.9 itself is confident
        _result(2, "ball", "ball", confidence=1.0),  # right; 1.0 falls in the last bin
        _result(3, "ball", "no_call", confidence=0.97),  # not a call
        _result(4, "ball", "healthy", confidence=0.5),
        _result(5, "normal", "healthy", confidence=0.99),  # a label of its own: never called right
        _result(6, "healthy", "healthy", confidence=0.89),  # below the threshold
    ]
    evaluation = build_evaluation(results, elapsed_s=0.0)
    cal = evaluation.calibration
    assert cal.n_calls == 6 and cal.no_call == 1
    assert (cal.n_confident, cal.confident_wrong) == (4, 3)
    assert cal.confident_accuracy == 0.25
    assert cal.confident_wrong_share == 0.5
    assert cal.bins[-1].n == 4 and cal.bins[8].n == 1 and cal.bins[5].n == 1
    assert evaluation.ball == {
        "n": 5,
        "recall": 0.2,
        "misses": {"healthy": 1, "outer": 1, "inner": 1, "no_call": 1},
        "confident_race_calls": 2,
    }


def test_no_calls_give_none_not_zero() -> None:
    cal = calibration_metrics([_result(0, "outer", "no_call", confidence=0.4)])
    assert (cal.n_calls, cal.ece, cal.brier, cal.confident_wrong_share) == (0, None, None, None)
    assert cal.no_call_rate == 1.0


def test_records_carry_quality_and_the_summary_counts_flags() -> None:
    clipped = {"ok": False, "flags": ["clipping", "spikes"], "message": "clipped at 1.0"}
    flat = {"ok": False, "flags": ["flat_line", "flat_line"], "message": "no signal"}
    results = [
        _result(0, "healthy", "no_call", confidence=0.0, quality=clipped),
        _result(1, "healthy", "no_call", confidence=0.0, quality=flat),
        _result(
            2, "outer", "outer", confidence=0.9, quality={"ok": True, "flags": [], "message": ""}
        ),
        _result(3, "outer", "outer", confidence=0.9),  # a diagnosis of before the quality check
    ]
    evaluation = build_evaluation(results, elapsed_s=0.0)
    data = evaluation.to_dict()
    assert data["quality"] == {
        "n_checked": 3,
        "n_failed": 2,
        "flags": {"clipping": 1, "flat_line": 1, "spikes": 1},  # records, not mentions
    }
    assert data["records"][0]["quality"] == clipped
    assert "quality" not in data["records"][3]
    text = render_report(evaluation)
    assert "| quality: failed / checked | 2 / 3 |" in text and "| quality flag spikes | 1 |" in text
    assert "record quality: clipping, spikes: clipped at 1.0" in text  # a missed record


def test_quality_goes_from_the_diagnosis_json_to_the_record(synthetic_dir: Path) -> None:
    # The one path of in-process and --server runs: a Diagnosis JSON object.
    spec = read_dataset(synthetic_dir).records[0]
    task = RecordTask(index=0, spec=spec)
    quality = {"ok": False, "flags": ["dc_only"], "message": "the record is a constant"}
    diagnosis = {"verdict": "no_call", "confidence": 0.0, "quality": quality}
    result = result_from_diagnosis(task, diagnosis, fs_hz=12000.0, rpm=1750.0)
    assert result.to_dict()["quality"] == quality
    without = result_from_diagnosis(
        task, {"verdict": "healthy", "confidence": 0.8}, fs_hz=12000.0, rpm=1750.0
    )
    assert "quality" not in without.to_dict()


def test_groups_hold_every_figure_of_their_records() -> None:
    rows = [  # label, predicted, confidence, load_hp, grade
        ("outer", "outer", 0.95, 0.0, "Y"),
        ("outer", "inner", 0.95, 1.0, "N"),
        ("healthy", "healthy", 0.6, 0.0, ""),
        ("ball", "outer", 0.99, None, "Y"),
        ("inner", "no_call", 0.3, 10.0, "N"),
    ]
    results = [
        _result(
            i, label, predicted, confidence=c, manifest={"load_hp": hp, "columns": {"grade": g}}
        )
        for i, (label, predicted, c, hp, g) in enumerate(rows)
    ]
    evaluation = build_evaluation(results, elapsed_s=2.0, group_by=["grade", "load_hp"])
    data = evaluation.to_dict()
    groups = data["groups"]
    assert list(groups) == ["grade", "load_hp"]
    # Numbers in numeric order (10 after 1), the empty group last and named so.
    assert list(groups["load_hp"]) == ["0", "1", "10", EMPTY_GROUP]
    assert list(groups["grade"]) == ["N", "Y", EMPTY_GROUP]
    overall = {k: v for k, v in data.items() if k in groups["grade"]["Y"]}
    assert set(overall) == set(groups["grade"]["Y"])  # the same fields as overall
    y = groups["grade"]["Y"]
    assert y["n_records"] == 2
    assert y["confusion"]["ball"]["outer"] == 1
    assert y["calibration"]["confident_wrong"] == 1 and y["ball"]["confident_race_calls"] == 1
    assert y["calibration"]["ece"] == pytest.approx(abs(0.5 - 0.97), abs=1e-6)
    n = groups["grade"]["N"]
    assert n["calibration"]["n_calls"] == 1 and n["calibration"]["no_call"] == 1
    assert n["calibration"]["brier"] == pytest.approx(0.95**2, abs=1e-6)
    assert groups["load_hp"]["0"]["accuracy_race_healthy"] == 1.0
    assert sum(g["n_records"] for g in groups["grade"].values()) == data["n_records"]
    # A group's figures are build_evaluation's on the group's records.
    members = group_records(evaluation.scored, "grade")["Y"]
    assert y == build_evaluation(members, elapsed_s=0.0).figures()
    assert "groups" not in y and "records" not in y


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
