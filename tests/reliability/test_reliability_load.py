"""Load: a bounded two-minute mixed run on loopback (benchmarks/bench_load.py) has 0 errors."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_two_minutes_of_mixed_load_have_no_error(live_kind: str) -> None:
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import bench_load
    finally:
        sys.path.remove(str(BENCHMARKS))
    result = bench_load.run_load(seconds=120.0, clients=16, kind=live_kind)
    bench_load.report(result, 16)
    assert result.requests > 100
    assert dict(result.errors) == {}
