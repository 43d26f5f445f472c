"""ISO 76 static load rating from the ball set."""

from __future__ import annotations

import math

import pytest

from model.bearing import BearingGeometry, get_bearing, static_load_rating_n
from model.errors import ParameterError


def test_6205_rating_is_near_the_catalogue_value() -> None:
    # 9 balls of 7.94 mm, f0 = 13.5 N/mm^2: 7.66 kN (SKF lists 7.8 kN for the 6205)
    assert static_load_rating_n(get_bearing("6205")) == pytest.approx(7660.0, rel=0.01)


def test_rating_scales_with_balls_diameter_squared_and_cos_alpha() -> None:
    base = BearingGeometry(name="a", n_balls=8, ball_diameter_m=0.01, pitch_diameter_m=0.05)
    assert static_load_rating_n(base) == pytest.approx(13.5 * 8 * 10.0**2)
    angled = BearingGeometry(
        name="b",
        n_balls=8,
        ball_diameter_m=0.01,
        pitch_diameter_m=0.05,
        contact_angle_rad=math.radians(25.0),
    )
    assert static_load_rating_n(angled) == pytest.approx(
        static_load_rating_n(base) * math.cos(math.radians(25.0))
    )


def test_rating_refuses_what_is_not_a_geometry() -> None:
    with pytest.raises(ParameterError, match="geometry must be a BearingGeometry, got '6205'"):
        static_load_rating_n("6205")  # type: ignore[arg-type]
