"""Property tests: identities that hold for every valid geometry and load."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from model.bearing import (
    BearingGeometry,
    ball_contact_forces,
    fault_frequencies,
    harris_load_deflection_factor,
    static_load_distribution,
)


@st.composite
def geometries(draw: st.DrawFn) -> BearingGeometry:
    n_balls = draw(st.integers(min_value=6, max_value=20))
    pitch = draw(st.floats(min_value=20e-3, max_value=200e-3))
    # Leave room between the balls: d / D below sin(pi / Z) by a margin.
    ratio = draw(st.floats(min_value=0.1, max_value=0.8)) * math.sin(math.pi / n_balls)
    return BearingGeometry(
        name="drawn",
        n_balls=n_balls,
        ball_diameter_m=ratio * pitch,
        pitch_diameter_m=pitch,
        contact_angle_rad=draw(st.floats(min_value=0.0, max_value=0.7)),
        inner_groove_conformity=draw(st.floats(min_value=0.505, max_value=0.57)),
        outer_groove_conformity=draw(st.floats(min_value=0.505, max_value=0.57)),
    )


@given(geometry=geometries(), speed=st.floats(min_value=0.1, max_value=500.0))
def test_ball_pass_frequencies_sum_to_z_times_shaft_speed(
    geometry: BearingGeometry, speed: float
) -> None:
    freqs = fault_frequencies(geometry, shaft_speed_hz=speed)
    assert freqs.bpfo_hz + freqs.bpfi_hz == pytest.approx(geometry.n_balls * speed)
    assert 0.0 < freqs.ftf_hz < 0.5 * speed
    assert freqs.bpfo_hz < freqs.bpfi_hz


@settings(max_examples=30, deadline=None)
@given(geometry=geometries(), load=st.floats(min_value=10.0, max_value=1e4))
def test_static_equilibrium_balances_any_load(geometry: BearingGeometry, load: float) -> None:
    distribution = static_load_distribution(geometry, load_n=load)
    k = harris_load_deflection_factor(geometry)
    _, fx, fy = ball_contact_forces(
        distribution.displacement_x_m,
        distribution.displacement_y_m,
        distribution.ball_angles_rad,
        load_deflection_factor_n_m15=k,
        clearance_m=0.0,
    )
    assert float(fx) == pytest.approx(load, rel=1e-8)
    assert abs(float(fy)) <= 1e-8 * load
    # The ball under the load carries the most.
    assert np.argmax(distribution.ball_loads_n) == 0
