"""Real data of a rig bearing-cm was not built on: the HIT-SM SpectraQuest records.

``../shared/data/hit_sm_spectraquest`` (21 records: a 6205 at 51.2 kHz, 600-1200 rpm,
healthy and inner / outer slots of 0.54-3.28 mm); skipped when absent. One evaluation
in the fixed configuration (``evaluate_dataset``, model matching on) is checked against
the targets of issues 13 and 14 and the manifest's labels and slot sizes. Where the
engine falls short the test is a strict xfail that says so, so that an improvement shows
up as an unexpected pass.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from service.evaluation import evaluate_dataset


@pytest.fixture(scope="module")
def evaluation(hit_sm_dir: Path) -> dict[str, Any]:
    result = evaluate_dataset(hit_sm_dir, workers=2)
    assert not result.errors, result.errors
    return result.to_dict()


def _records(evaluation: dict[str, Any], *labels: str) -> list[dict[str, Any]]:
    return [r for r in evaluation["records"] if r["label"] in labels]


def test_every_fault_record_gets_its_race(evaluation) -> None:  # type: ignore[no-untyped-def]
    faults = _records(evaluation, "outer", "inner")
    assert len(faults) == 18
    assert [r["file"] for r in faults if r["predicted"] != r["label"]] == []


@pytest.mark.xfail(
    strict=True,
    reason="known limit: Normal_1200 (nominal 1200 rpm, no shaft line confirms it) holds an "
    "inner-race pattern, BPFI 108.6 Hz with harmonics and +/- 20.1 Hz sidebands, and is "
    "called inner at about 0.8",
)
def test_no_healthy_record_is_called_a_fault_at_0p5(evaluation) -> None:  # type: ignore[no-untyped-def]
    healthy = _records(evaluation, "healthy")
    assert len(healthy) == 3
    alarms = [
        (r["file"], r["predicted"], r["confidence"])
        for r in healthy
        if r["predicted"] in ("outer", "inner", "ball") and r["confidence"] >= 0.5
    ]
    assert alarms == []


def test_the_healthy_records_doubtful_speeds_are_flagged(evaluation) -> None:  # type: ignore[no-untyped-def]
    # the README of the data: the healthy records' file-name speeds are doubtful
    flagged = [
        r["file"]
        for r in _records(evaluation, "healthy")
        if "speed_unconfirmed" in r["quality"]["flags"]
    ]
    assert len(flagged) >= 2


def test_confident_calls_are_right(evaluation) -> None:  # type: ignore[no-untyped-def]
    cal = evaluation["calibration"]
    assert cal["n_confident"] >= 10
    assert cal["confident_accuracy"] >= 0.95


def test_expected_calibration_error_is_at_most_0p08(evaluation) -> None:  # type: ignore[no-untyped-def]
    # Ten equal bins over 19 calls: the wrong Normal_1200 call, alone in its bin near
    # 0.8, gives about half of the error; the figure is near the target (README).
    assert evaluation["calibration"]["ece"] <= 0.08


def test_sizes_of_slots_of_1_mm_and_more(evaluation) -> None:  # type: ignore[no-untyped-def]
    size = evaluation["size_min_1mm"]
    assert size["n_sized"] == 12  # the right race calls of 1.36-3.28 mm
    assert size["coverage_80_all"] >= 0.8
    assert size["n"] >= 6  # point estimates, the rest bounds
    assert size["mae_mm"] <= 0.4
    assert size["spearman"] >= 0.8
    assert size["coverage_80"] >= 0.8


def test_sizes_of_every_slot_are_honest(evaluation) -> None:  # type: ignore[no-untyped-def]
    size = evaluation["size"]
    assert size["n_sized"] == 18
    assert size["coverage_80_all"] >= 0.8
    # no point estimate where the slot is shorter than the record resolves
    assert size["n_point_unresolved"] == 0
    for r in _records(evaluation, "outer", "inner"):
        if r["size_mm"] is None:
            low, high = r["size_interval_mm"]
            assert low == 0.0 and high > 0.0 and r["size_below_resolution"], r["file"]
