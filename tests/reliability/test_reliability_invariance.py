"""Analysis invariants of ``model.diagnosis.diagnose`` (hypothesis): the verdict does not
depend on the units of the samples (a positive scale factor) nor on when the record
starts (a window of the same length taken later in the same recording), on CWRU
records of a healthy, an inner-race and an outer-race bearing."""

from __future__ import annotations

import csv
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

CWRU = Path(__file__).resolve().parents[3] / "shared" / "data" / "cwru"
WINDOW_S = 2.0
# one record per label, each with a clear verdict on the first two seconds
RECORDS = ("12k_DE_IR007_0_105.npz", "48k_normal_0_97.npz", "12k_DE_OR021at6_0_234.npz")


@cache
def _manifest() -> dict[str, dict[str, str]]:
    with (CWRU / "manifest.csv").open(newline="") as handle:
        return {row["file"]: row for row in csv.DictReader(handle)}


@cache
def _recording(name: str) -> tuple[np.ndarray, float, float, str]:
    row = _manifest()[name]
    data = np.load(CWRU / name)
    fs_hz = float(data["fs"])
    return (
        np.asarray(data["signal"], dtype=np.float64),
        fs_hz,
        float(row["rpm"]),
        row["bearing_model"],
    )


def _window(name: str, share: float = 0.0) -> np.ndarray:
    """``WINDOW_S`` of the recording, starting ``share`` of the way into what is left."""
    full, fs_hz, _, _ = _recording(name)
    n = int(WINDOW_S * fs_hz)
    start = int(share * (full.size - n))
    return full[start : start + n]


def _record(name: str) -> tuple[np.ndarray, float, float, str]:
    _, fs_hz, rpm, bearing = _recording(name)
    return _window(name), fs_hz, rpm, bearing


def _verdict(samples: np.ndarray, fs_hz: float, rpm: float, bearing: str) -> str:
    from model.bearing import get_bearing
    from model.diagnosis.classify import diagnose

    result = diagnose(
        samples,
        fs_hz=fs_hz,
        geometry=get_bearing(bearing),
        shaft_speed_hz=rpm / 60.0,
        model_matching=False,
    )
    return str(result.verdict)


@cache
def _baseline(name: str) -> str:
    samples, fs_hz, rpm, bearing = _record(name)
    return _verdict(samples, fs_hz, rpm, bearing)


def _require(name: str) -> str:
    if not (CWRU / name).is_file():
        pytest.skip(f"CWRU record {name} not found under {CWRU}")
    return name


@pytest.fixture(params=RECORDS)
def record_name(request: pytest.FixtureRequest) -> str:
    return _require(str(request.param))


_scales = st.floats(min_value=1e-4, max_value=1e4, allow_nan=False, allow_infinity=False)
_shares = st.floats(min_value=0.0, max_value=1.0, exclude_max=True)
_fast = settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)


@_fast
@given(scale=_scales)
def test_verdict_is_invariant_to_scaling(record_name: str, scale: float) -> None:
    samples, fs_hz, rpm, bearing = _record(record_name)
    assert _verdict(samples * scale, fs_hz, rpm, bearing) == _baseline(record_name)


@_fast
@example(share=0.25)
@given(share=_shares)
def test_verdict_is_invariant_to_a_shift_in_time(record_name: str, share: float) -> None:
    _, fs_hz, rpm, bearing = _record(record_name)
    shifted = _window(record_name, share)
    assert _verdict(shifted, fs_hz, rpm, bearing) == _baseline(record_name)


@pytest.mark.slow
@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@example(scale=1.0, share=0.25, offset=0.0)
@given(scale=_scales, share=_shares, offset=st.floats(min_value=-1e3, max_value=1e3))
def test_verdict_is_invariant_to_scale_shift_and_dc_offset(
    record_name: str, scale: float, share: float, offset: float
) -> None:
    _, fs_hz, rpm, bearing = _record(record_name)
    changed = _window(record_name, share) * scale + offset * scale
    assert _verdict(changed, fs_hz, rpm, bearing) == _baseline(record_name)
