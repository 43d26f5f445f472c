"""Real data: the CWRU records (../shared/data/cwru from the repo root), skipped when absent.

The targets of issue 4 are checked against one fixed configuration. Where the
engine falls short today the test is a strict xfail that says so, so that an
improvement shows up as an unexpected pass.
"""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from model.bearing import get_bearing
from model.diagnosis import Diagnosis, diagnose

CWRU_DIR = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "cwru"
# A fixed 2-5 kHz band with a harmonic-comb rule scores 0.78 on these records
# (issue 4): the engine must do better than that.
REFERENCE_ACCURACY = 0.78

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (CWRU_DIR / "manifest.csv").exists(), reason="CWRU data absent"),
]


@pytest.fixture(scope="module")
def outcomes(diagnosed) -> list[tuple[str, str, str]]:  # type: ignore[no-untyped-def]
    """(file, label, verdict) for every record, evidence only."""
    return [(row["file"], row["label"], d.verdict) for row, d in diagnosed]


@pytest.fixture(scope="module")
def diagnosed() -> list[tuple[dict[str, str], Diagnosis]]:
    """(manifest row, diagnosis) for every record, evidence only."""
    with open(CWRU_DIR / "manifest.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for row in rows:
        with np.load(CWRU_DIR / row["file"]) as z:
            x = np.asarray(z["signal"], dtype=float)
            fs = float(z["fs"])
        d = diagnose(
            x,
            fs_hz=fs,
            geometry=get_bearing(row["bearing_model"]),
            shaft_speed_hz=float(row["rpm"]) / 60.0,
            model_matching=False,
        )
        out.append((row, d))
    return out


def test_every_record_is_diagnosed(outcomes) -> None:
    assert len(outcomes) == 119
    verdicts = Counter(v for _, _, v in outcomes)
    assert set(verdicts) <= {"healthy", "outer", "inner", "ball", "no_call"}


def test_no_false_alarm_on_the_healthy_record(outcomes) -> None:
    healthy = [v for _, label, v in outcomes if label == "healthy"]
    assert healthy == ["healthy"]


def test_race_accuracy_beats_the_fixed_band_reference(outcomes) -> None:
    race = [(label, v) for _, label, v in outcomes if label in ("healthy", "outer", "inner")]
    accuracy = np.mean([label == v for label, v in race])
    assert accuracy > REFERENCE_ACCURACY


@pytest.mark.xfail(strict=True, reason="target 0.95 not reached (README: What to expect)")
def test_race_accuracy_target(outcomes) -> None:
    race = [(label, v) for _, label, v in outcomes if label in ("healthy", "outer", "inner")]
    assert np.mean([label == v for label, v in race]) >= 0.95


@pytest.mark.xfail(
    strict=True,
    reason=(
        "305 (fan-end OR007 @12, 1 hp) is called inner: with its knock "
        "left out of the SES average its envelope holds a BPFI comb with sidebands (the "
        "manifest's own check finds BPFI the strongest family too)"
    ),
)
def test_no_outer_inner_confusion(outcomes) -> None:
    swapped = [f for f, label, v in outcomes if {label, v} == {"outer", "inner"}]
    assert swapped == []


def _sized(diagnosed) -> list[tuple[float, Diagnosis]]:  # type: ignore[no-untyped-def]
    """(true size mm, diagnosis) of the right race and ball calls that carry a size."""
    return [
        (float(row["fault_size_mm"]), d)
        for row, d in diagnosed
        if d.verdict == row["label"] != "healthy" and d.size_interval_mm is not None
    ]


def test_sizes_are_honest_bounds_on_80_percent(diagnosed) -> None:  # type: ignore[no-untyped-def]
    # every CWRU defect (0.18-0.71 mm) is shorter than these records resolve
    sized = _sized(diagnosed)
    assert len(sized) >= 60
    covered = [lo <= truth <= hi for truth, d in sized for lo, hi in [d.size_interval_mm]]
    assert np.mean(covered) >= 0.8
    bounds = [d for _, d in sized if d.size_below_resolution]
    assert all(d.size_mm is None and d.size_interval_mm[0] == 0.0 for d in bounds)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "250 (48 kHz OR021 @3, 0 hp) shows two separate events 1.91 ms apart in every "
        "octave from 3 to 24 kHz and is sized 3.4 mm (README: Defect size)"
    ),
)
def test_no_point_estimate_below_what_the_record_resolves(diagnosed) -> None:  # type: ignore[no-untyped-def]
    unresolved = [
        d
        for truth, d in _sized(diagnosed)
        if d.size_mm is not None and truth < (d.size_resolution_mm or 0.0)
    ]
    assert unresolved == []
