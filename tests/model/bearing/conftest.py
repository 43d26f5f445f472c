"""Fixtures of the bearing-model tests: the paper's bearing and set-up, CWRU geometries."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from model.bearing import BearingGeometry, get_bearing

CWRU_BEARINGS_CSV = (
    Path(__file__).resolve().parents[4] / "shared" / "data" / "cwru" / "bearings.csv"
)

# Patil et al. (2010): 1200 rpm, 100 N, 0.1 mm deep defects.
PAPER_SHAFT_SPEED_HZ = 20.0
PAPER_LOAD_N = 100.0
PAPER_DEPTH_M = 0.1e-3


@pytest.fixture(scope="session")
def paper_bearing() -> BearingGeometry:
    """The catalogue 6305 of Patil et al. (2010)."""
    return get_bearing("6305 (Patil 2010)")


@pytest.fixture(scope="session")
def cwru_rows() -> list[dict[str, str]]:
    """Rows of shared/data/cwru/bearings.csv (skips when the shared data is absent)."""
    if not CWRU_BEARINGS_CSV.is_file():
        pytest.skip(f"{CWRU_BEARINGS_CSV} not found")
    with CWRU_BEARINGS_CSV.open(newline="") as handle:
        return list(csv.DictReader(handle))
