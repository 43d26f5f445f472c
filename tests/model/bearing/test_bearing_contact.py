"""Hertz contact: delta* from the elliptic integrals, K, and the static load distribution."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from model.bearing import (
    CATALOGUE,
    BearingGeometry,
    ball_contact_forces,
    contact_ellipticity,
    dimensionless_deformation,
    get_bearing,
    harris_load_deflection_factor,
    load_deflection_factor,
    race_contact,
    radial_stiffness,
    series_load_deflection_factor,
    static_load_distribution,
)
from model.errors import ParameterError

PAPER_K = 8.37536e9


def test_circular_contact_has_unit_ellipticity_and_deformation() -> None:
    assert contact_ellipticity(0.0) == 1.0
    assert dimensionless_deformation(0.0) == 1.0
    # Continuity just above a circular contact.
    assert dimensionless_deformation(1e-6) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("f_rho", [0.3, 0.6, 0.9, 0.95])
def test_ellipticity_matches_brewe_hamrock(f_rho: float) -> None:
    # Brewe & Hamrock (1977): kappa ~ 1.0339 (Ry/Rx)^0.636, to within ~3 %.
    ratio = (1 + f_rho) / (1 - f_rho)
    assert contact_ellipticity(f_rho) == pytest.approx(1.0339 * ratio**0.636, rel=0.04)


@pytest.mark.parametrize("name", ["6205-2RS JEM SKF", "6203-2RS JEM SKF", "6305 (Patil 2010)"])
@pytest.mark.parametrize("race", ["inner", "outer"])
def test_deflection_matches_hamrock_brewe_approximation(name: str, race: str) -> None:
    geometry = get_bearing(name)
    contact = race_contact(geometry, race)  # type: ignore[arg-type]
    load = 200.0
    exact = (load / contact.load_deflection_factor_n_m15) ** (2 / 3)
    # Hamrock & Brewe (1983) simplified Hertz formulas, a few per cent accurate.
    ratio = (1 + contact.curvature_difference) / (1 - contact.curvature_difference)
    kappa = 1.0339 * ratio**0.636
    ell_e = 1.0003 + 0.5968 / ratio
    ell_f = 1.5277 + 0.6023 * math.log(ratio)
    radius = 1.0 / contact.curvature_sum_per_m
    e_prime = geometry.youngs_modulus_pa / (1 - geometry.poisson_ratio**2)
    approx = ell_f * (9 / (2 * ell_e * radius) * (load / (math.pi * kappa * e_prime)) ** 2) ** (
        1 / 3
    )
    assert exact == pytest.approx(approx, rel=0.03)


def test_steel_factor_is_harris_constant() -> None:
    # Harris & Kotzalas (2007): K_p = 2.15e5 (sum rho)^-1/2 (delta*)^-3/2 N/mm^1.5 for steel.
    contact = race_contact(get_bearing("6205-2RS JEM SKF"), "inner")
    sum_rho_mm = contact.curvature_sum_per_m * 1e-3
    harris_mm = 2.15e5 * sum_rho_mm**-0.5 * contact.dimensionless_deformation**-1.5
    assert contact.load_deflection_factor_n_m15 == pytest.approx(harris_mm * 1e3**1.5, rel=5e-3)


def test_inner_contact_is_more_curved_than_outer() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    inner, outer = race_contact(geometry, "inner"), race_contact(geometry, "outer")
    assert inner.curvature_sum_per_m > outer.curvature_sum_per_m
    assert 0.0 < outer.curvature_difference < inner.curvature_difference < 1.0


def test_series_combination_limits() -> None:
    # Two equal contacts in series: twice the deflection, so K / 2^1.5.
    assert series_load_deflection_factor(4e10, 4e10) == pytest.approx(4e10 / 2**1.5)
    # A rigid partner leaves the other contact alone.
    assert series_load_deflection_factor(1e10, 1e30) == pytest.approx(1e10, rel=1e-9)
    assert series_load_deflection_factor(3.0, 3.0, exponent=1.0) == pytest.approx(1.5)


def test_paper_k_is_within_the_range_of_usual_conformities(paper_bearing: BearingGeometry) -> None:
    computed = [
        harris_load_deflection_factor(
            replace(paper_bearing, inner_groove_conformity=f, outer_groove_conformity=f)
        )
        for f in (0.515, 0.52, 0.525, 0.53, 0.55)
    ]
    # Looser grooves, softer contacts.
    assert all(a > b for a, b in itertools.pairwise(computed))
    # "Of order 1e10" for conformities 0.515-0.53 (the paper's 8.37536e9 within 1.5x).
    assert all(PAPER_K / 1.5 < k < PAPER_K * 1.5 for k in computed[:4])


def test_stated_k_overrides_harris(paper_bearing: BearingGeometry) -> None:
    assert load_deflection_factor(paper_bearing) == PAPER_K
    bare = replace(paper_bearing, load_deflection_factor_n_m15=None)
    assert load_deflection_factor(bare) == harris_load_deflection_factor(paper_bearing)


@pytest.mark.parametrize("name", ["6305 (Patil 2010)", "6205-2RS JEM SKF", "6203-2RS JEM SKF"])
def test_stribeck_maximum_ball_load_at_zero_clearance(name: str) -> None:
    geometry = get_bearing(name)
    distribution = static_load_distribution(geometry, load_n=1000.0)
    # Stribeck / Harris: Q_max = 4.37 W / Z for zero clearance.
    assert distribution.max_ball_load_n * geometry.n_balls / 1000.0 == pytest.approx(4.37, rel=0.05)


def test_clearance_concentrates_the_load() -> None:
    geometry = get_bearing("6205-2RS JEM SKF")
    tight = static_load_distribution(geometry, load_n=500.0)
    loose = static_load_distribution(geometry, load_n=500.0, radial_clearance_m=10e-6)
    assert loose.max_ball_load_n > 1.1 * tight.max_ball_load_n
    assert np.count_nonzero(loose.ball_loads_n) < np.count_nonzero(tight.ball_loads_n)


@pytest.mark.parametrize("cage_angle", [0.0, 0.2, 0.45])
def test_equilibrium_balances_the_load(paper_bearing: BearingGeometry, cage_angle: float) -> None:
    distribution = static_load_distribution(paper_bearing, load_n=100.0, cage_angle_rad=cage_angle)
    _, fx, fy = ball_contact_forces(
        distribution.displacement_x_m,
        distribution.displacement_y_m,
        distribution.ball_angles_rad,
        load_deflection_factor_n_m15=PAPER_K,
        clearance_m=0.0,
    )
    assert float(fx) == pytest.approx(100.0, rel=1e-9)
    assert abs(float(fy)) < 1e-8


def test_radial_stiffness_is_the_slope_of_the_load_deflection_curve(
    paper_bearing: BearingGeometry,
) -> None:
    load, eps = 100.0, 1e-4
    low = static_load_distribution(paper_bearing, load_n=load * (1 - eps))
    high = static_load_distribution(paper_bearing, load_n=load * (1 + eps))
    slope = 2 * eps * load / (high.displacement_x_m - low.displacement_x_m)
    assert radial_stiffness(paper_bearing, load_n=load) == pytest.approx(slope, rel=1e-4)
    # Hertz: k = 1.5 W / delta at zero clearance.
    assert slope == pytest.approx(
        1.5 * load / static_load_distribution(paper_bearing, load_n=load).displacement_x_m, rel=1e-3
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: contact_ellipticity(-0.1), "curvature_difference"),
        (lambda: contact_ellipticity(1.0), "curvature_difference"),
        (lambda: dimensionless_deformation(math.nan), "curvature_difference"),
        (lambda: race_contact(CATALOGUE["6205-2RS JEM SKF"], "middle"), "race"),  # type: ignore[arg-type]
        (lambda: race_contact("6205", "inner"), "geometry"),  # type: ignore[arg-type]
        (lambda: series_load_deflection_factor(-1.0, 1.0), "inner_n_m15"),
        (lambda: series_load_deflection_factor(1.0, 0.0), "outer_n_m15"),
        (lambda: series_load_deflection_factor(1.0, 1.0, exponent=0.0), "exponent"),
        (lambda: harris_load_deflection_factor(None), "geometry"),  # type: ignore[arg-type]
        (lambda: load_deflection_factor(1.0), "geometry"),  # type: ignore[arg-type]
    ],
)
def test_contact_functions_reject_invalid_arguments(call, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ParameterError, match=match):
        call()


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"load_n": 0.0}, "load_n"),
        ({"load_n": -5.0}, "load_n"),
        ({"load_n": 100.0, "cage_angle_rad": math.inf}, "cage_angle_rad"),
        ({"load_n": 100.0, "load_deflection_factor_n_m15": -1.0}, "load_deflection_factor_n_m15"),
        ({"load_n": 100.0, "radial_clearance_m": -1e-6}, "radial_clearance_m"),
        ({"load_n": 100.0, "extra_gap_m": [0.0, 1.0]}, "extra_gap_m"),
        ({"load_n": 100.0, "extra_gap_m": [-1e-6] * 7}, "extra_gap_m"),
    ],
)
def test_static_load_distribution_rejects_invalid_arguments(
    paper_bearing: BearingGeometry, options: dict[str, object], match: str
) -> None:
    with pytest.raises(ParameterError, match=match):
        static_load_distribution(paper_bearing, **options)  # type: ignore[arg-type]
    if "extra_gap_m" not in options:
        with pytest.raises(ParameterError, match=match):
            radial_stiffness(paper_bearing, **options)  # type: ignore[arg-type]
