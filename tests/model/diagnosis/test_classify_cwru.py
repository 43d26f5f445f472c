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
from model.diagnosis import diagnose

CWRU_DIR = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "cwru"
# A fixed 2-5 kHz band with a harmonic-comb rule scores 0.78 on these records
# (issue 4): the engine must do better than that.
REFERENCE_ACCURACY = 0.78

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not (CWRU_DIR / "manifest.csv").exists(), reason="CWRU data absent"),
]


@pytest.fixture(scope="module")
def outcomes() -> list[tuple[str, str, str]]:
    """(file, label, verdict) for every record, evidence only."""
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
        out.append((row["file"], row["label"], d.verdict))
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
