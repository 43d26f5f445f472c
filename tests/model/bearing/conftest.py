"""Fixtures of the bearing-model tests: the paper's bearing and set-up, CWRU geometries."""

from __future__ import annotations

import csv
import math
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


def _paper_case(race: str | None, length_m: float = 0.5e-3, position_deg: float = 0.0):  # type: ignore[no-untyped-def]
    from model.bearing import Defect, SimulationCase

    if race is None:
        return SimulationCase(PAPER_SHAFT_SPEED_HZ, PAPER_LOAD_N)
    defect = Defect(race, length_m, PAPER_DEPTH_M, math.radians(position_deg))  # type: ignore[arg-type]
    return SimulationCase(PAPER_SHAFT_SPEED_HZ, PAPER_LOAD_N, defect)


@pytest.fixture(scope="session")
def paper_case():  # type: ignore[no-untyped-def]
    """Factory of the paper's operating point (20 Hz, 100 N) with a 0.1 mm deep defect:
    ``paper_case(race, length_m=0.5e-3, position_deg=0.0)``, race None for healthy."""
    return _paper_case


@pytest.fixture(scope="session")
def outer_length_runs(paper_bearing: BearingGeometry):  # type: ignore[no-untyped-def]
    """Paper-faithful outer-race runs over the paper's range of defect lengths."""
    from model.bearing import simulate_batch

    lengths = (0.2e-3, 0.5e-3, 1e-3, 2e-3)
    cases = [_paper_case("outer", length) for length in lengths]
    return simulate_batch(paper_bearing, cases, duration_s=1.0, finite_ball=False)
