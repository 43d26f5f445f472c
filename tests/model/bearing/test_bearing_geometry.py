"""BearingGeometry validation and the catalogue."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from model.bearing import CATALOGUE, BearingGeometry, get_bearing
from model.errors import ParameterError

VALID = {
    "name": "test",
    "n_balls": 9,
    "ball_diameter_m": 7.94e-3,
    "pitch_diameter_m": 39.04e-3,
}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("name", ""),
        ("name", 3),
        ("n_balls", 2),
        ("n_balls", 9.0),
        ("n_balls", True),
        ("ball_diameter_m", 0.0),
        ("ball_diameter_m", -1e-3),
        ("ball_diameter_m", math.nan),
        ("pitch_diameter_m", 0.0),
        ("pitch_diameter_m", math.inf),
        ("contact_angle_rad", -0.1),
        ("contact_angle_rad", math.pi / 2),
        ("radial_clearance_m", -1e-6),
        ("inner_groove_conformity", 0.5),
        ("outer_groove_conformity", 1.0),
        ("youngs_modulus_pa", 0.0),
        ("poisson_ratio", 0.5),
        ("poisson_ratio", -0.1),
        ("source", None),
        ("load_deflection_factor_n_m15", 0.0),
        ("load_deflection_factor_n_m15", "1e10"),
    ],
)
def test_rejects_each_invalid_field(field: str, value: object) -> None:
    with pytest.raises(ParameterError, match=field):
        BearingGeometry(**{**VALID, field: value})  # type: ignore[arg-type]


def test_rejects_balls_that_do_not_fit_on_the_pitch_circle() -> None:
    with pytest.raises(ParameterError, match="ball_diameter_m"):
        BearingGeometry(**{**VALID, "n_balls": 16})  # 16 * asin(0.203) > pi
    with pytest.raises(ParameterError, match="ball_diameter_m"):
        BearingGeometry(**{**VALID, "ball_diameter_m": 40e-3})


def test_is_frozen() -> None:
    geometry = BearingGeometry(**VALID)  # type: ignore[arg-type]
    with pytest.raises(AttributeError):
        geometry.n_balls = 8  # type: ignore[misc]


def test_raceway_radii_straddle_the_pitch_circle() -> None:
    geometry = BearingGeometry(**VALID)  # type: ignore[arg-type]
    d, pitch = VALID["ball_diameter_m"], VALID["pitch_diameter_m"]
    assert geometry.inner_raceway_radius_m == pytest.approx((pitch - d) / 2)  # type: ignore[operator]
    assert geometry.outer_raceway_radius_m == pytest.approx((pitch + d) / 2)  # type: ignore[operator]


def test_catalogue_has_the_required_bearings_each_with_a_source() -> None:
    for name in (
        "6305 (Patil 2010)",
        "6205-2RS JEM SKF",
        "6203-2RS JEM SKF",
        "ZA-2115 Rexnord",
        "NICE (MFPT)",
        "6203 (Paderborn KAt)",
        "UER204 LDK (XJTU-SY)",
    ):
        assert name in CATALOGUE
    assert all(entry.source for entry in CATALOGUE.values())


def test_paper_6305_matches_the_papers_stated_geometry_facts() -> None:
    bearing = get_bearing("6305 (Patil 2010)")
    assert bearing.n_balls == 7
    assert bearing.diameter_ratio == pytest.approx(0.26, rel=1e-9)
    # A 6305 is 25 x 62 mm; its pitch circle lies near the 43.5 mm mean diameter.
    assert 43.5e-3 <= bearing.pitch_diameter_m <= 44.5e-3
    assert bearing.load_deflection_factor_n_m15 == 8.37536e9


def test_catalogue_matches_cwru_bearing_table(cwru_rows: list[dict[str, str]]) -> None:
    for row in cwru_rows:
        bearing = get_bearing(row["bearing_model"])
        assert bearing.n_balls == int(row["balls"])
        assert bearing.ball_diameter_m == pytest.approx(float(row["ball_diameter_mm"]) * 1e-3)
        assert bearing.pitch_diameter_m == pytest.approx(float(row["pitch_diameter_mm"]) * 1e-3)


def test_get_bearing_ignores_case_and_blanks() -> None:
    assert get_bearing("  6205-2rs jem skf ") is CATALOGUE["6205-2RS JEM SKF"]


@pytest.mark.parametrize("name", ["6206", "", 6205])
def test_get_bearing_rejects_unknown_names(name: object) -> None:
    with pytest.raises(ParameterError, match=r"unknown bearing|name"):
        get_bearing(name)  # type: ignore[arg-type]


def test_get_bearing_takes_a_unique_prefix_and_names_an_ambiguous_one() -> None:
    assert get_bearing("6205") is CATALOGUE["6205-2RS JEM SKF"]
    assert get_bearing("uer204") is CATALOGUE["UER204 LDK (XJTU-SY)"]
    with pytest.raises(ParameterError, match=r"'6203' matches several bearings \(6203 \("):
        get_bearing("6203")
    with pytest.raises(ParameterError, match="unknown bearing '6205'"):
        get_bearing("6205", prefix=False)


@pytest.mark.parametrize(
    ("name", "shaft_hz", "published_hz"),
    [
        # MFPT data set description: BPFO 81.125 Hz, BPFI 118.875 Hz at 25 Hz
        ("NICE (MFPT)", 25.0, {"bpfo": 81.125, "bpfi": 118.875}),
        # CWRU bearing-information page, orders of the shaft speed (its "ball spin" column
        # is twice our BSF, the rate at which a ball defect strikes both races)
        (
            "6205-2RS JEM SKF",
            1.0,
            {"bpfo": 3.5848, "bpfi": 5.4152, "ftf": 0.39828, "bsf": 4.7135 / 2},
        ),
        (
            "6203-2RS JEM SKF",
            1.0,
            {"bpfo": 3.0530, "bpfi": 4.9469, "ftf": 0.38162, "bsf": 3.9874 / 2},
        ),
    ],
)
def test_catalogue_fault_frequencies_match_the_published_values(
    name: str, shaft_hz: float, published_hz: dict[str, float]
) -> None:
    from model.bearing import fault_frequencies

    frequencies = fault_frequencies(get_bearing(name), shaft_speed_hz=shaft_hz)
    for key, value in published_hz.items():
        assert getattr(frequencies, f"{key}_hz") == pytest.approx(value, rel=2e-3), key


def test_replace_revalidates() -> None:
    with pytest.raises(ParameterError, match="radial_clearance_m"):
        replace(get_bearing("6305 (Patil 2010)"), radial_clearance_m=-1.0)
