"""Fault frequencies against the paper and the CWRU bearing table."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from model.bearing import BearingGeometry, fault_frequencies, fault_orders, get_bearing
from model.errors import ParameterError


def test_paper_6305_at_1200_rpm(paper_bearing: BearingGeometry) -> None:
    freqs = fault_frequencies(paper_bearing, shaft_speed_hz=20.0)
    # Patil et al. (2010): BPFO 51.8 Hz, BPFI 88.19 Hz, cage speed 46.5 rad/s.
    assert freqs.bpfo_hz == pytest.approx(51.8, rel=5e-3)
    assert freqs.bpfi_hz == pytest.approx(88.19, rel=5e-3)
    assert freqs.cage_speed_rad_s == pytest.approx(46.5, rel=5e-3)


def test_cwru_orders(cwru_rows: list[dict[str, str]]) -> None:
    for row in cwru_rows:
        orders = fault_orders(get_bearing(row["bearing_model"]))
        assert orders.shaft_speed_hz == 1.0
        # The CWRU page gives 4-5 significant figures.
        assert orders.bpfo_hz == pytest.approx(float(row["bpfo"]), rel=1e-3)
        assert orders.bpfi_hz == pytest.approx(float(row["bpfi"]), rel=1e-3)
        assert orders.bsf_hz == pytest.approx(float(row["bsf"]), rel=1e-3)
        assert orders.ftf_hz == pytest.approx(float(row["ftf"]), rel=1e-3)


def test_frequencies_scale_with_speed_and_satisfy_ball_pass_identities() -> None:
    bearing = replace(get_bearing("6205-2RS JEM SKF"), contact_angle_rad=math.radians(20))
    low = fault_frequencies(bearing, shaft_speed_hz=10.0)
    high = fault_frequencies(bearing, shaft_speed_hz=30.0)
    assert high.bpfi_hz == pytest.approx(3 * low.bpfi_hz)
    # Relative to the cage, balls meet the outer race at Z FTF and the inner at Z (f_r - FTF).
    assert low.bpfo_hz == pytest.approx(bearing.n_balls * low.ftf_hz)
    assert low.bpfi_hz == pytest.approx(bearing.n_balls * (10.0 - low.ftf_hz))
    gamma = bearing.ball_diameter_m * math.cos(math.radians(20)) / bearing.pitch_diameter_m
    assert low.bpfi_hz - low.bpfo_hz == pytest.approx(bearing.n_balls * 10.0 * gamma)
    assert low.two_bsf_hz == pytest.approx(2 * low.bsf_hz)


def test_as_dict_is_json_ready(paper_bearing: BearingGeometry) -> None:
    values = fault_frequencies(paper_bearing, shaft_speed_hz=20.0).as_dict()
    assert set(values) == {"shaft_speed_hz", "ftf_hz", "bpfo_hz", "bpfi_hz", "bsf_hz"}
    assert all(isinstance(v, float) for v in values.values())


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, "20"])
def test_rejects_invalid_shaft_speed(paper_bearing: BearingGeometry, speed: object) -> None:
    with pytest.raises(ParameterError, match="shaft_speed_hz"):
        fault_frequencies(paper_bearing, shaft_speed_hz=speed)  # type: ignore[arg-type]


def test_rejects_a_geometry_that_is_not_one() -> None:
    with pytest.raises(ParameterError, match="geometry"):
        fault_frequencies("6205", shaft_speed_hz=20.0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="geometry"):
        fault_orders(None)  # type: ignore[arg-type]
