"""The geometry and materials of a ball bearing (``BearingGeometry``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from model import _validate as check
from model.errors import ParameterError

# Through-hardened bearing steel (AISI 52100), the values Harris uses; with them Hertz theory
# gives Harris' steel constant delta = 2.79e-4 delta* Q^(2/3) (sum rho)^(1/3) mm
# (Harris & Kotzalas, Essential Concepts of Rolling Bearing Technology, 2007, ch. 6).
STEEL_YOUNGS_MODULUS_PA = 2.075e11
STEEL_POISSON_RATIO = 0.3

# Groove radius / ball diameter of deep-groove bearings lies in 0.515-0.53
# (Harris & Kotzalas 2007, ch. 2); 0.52 is the value of Harris' worked examples.
DEFAULT_GROOVE_CONFORMITY = 0.52


@dataclass(frozen=True)
class BearingGeometry:
    """Geometry and elastic constants of a deep-groove or angular-contact ball bearing.

    Parameters
    ----------
    name : str
        Catalogue name, e.g. ``"6205-2RS JEM SKF"``.
    n_balls : int
        Number of balls Z, >= 3.
    ball_diameter_m : float
        Ball diameter d in m, > 0.
    pitch_diameter_m : float
        Pitch diameter D in m; the balls must fit on the pitch circle,
        ``Z * asin(d / D) < pi``.
    contact_angle_rad : float, default 0
        Nominal contact angle alpha in rad, in [0, pi/2).
    radial_clearance_m : float, default 0
        The gap C_r of Patil et al.'s contact law ``delta = x cos(theta) +
        y sin(theta) - C_r``: the radial play of one ball, half the diametral
        clearance P_d of Harris. >= 0.
    inner_groove_conformity, outer_groove_conformity : float, default 0.52
        Groove radius divided by the ball diameter, f = r / d, in (0.5, 1).
    youngs_modulus_pa : float, default 2.075e11
        Young's modulus of balls and rings in Pa, > 0.
    poisson_ratio : float, default 0.3
        Poisson's ratio of balls and rings, in [0, 0.5).
    source : str, default ""
        Where the numbers come from.
    load_deflection_factor_n_m15 : float or None, default None
        The load-deflection factor K of one ball (inner and outer contact in
        series) in N/m^1.5, when a source states it. ``None``: computed from the
        geometry by Harris' method (see :func:`model.bearing.load_deflection_factor`).

    Raises
    ------
    ParameterError
        Naming the first field that is out of its domain.
    """

    name: str
    n_balls: int
    ball_diameter_m: float
    pitch_diameter_m: float
    contact_angle_rad: float = 0.0
    radial_clearance_m: float = 0.0
    inner_groove_conformity: float = DEFAULT_GROOVE_CONFORMITY
    outer_groove_conformity: float = DEFAULT_GROOVE_CONFORMITY
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA
    poisson_ratio: float = STEEL_POISSON_RATIO
    source: str = ""
    load_deflection_factor_n_m15: float | None = None

    def __post_init__(self) -> None:
        check.instance("name", self.name, str)
        if not self.name.strip():
            raise ParameterError(f"name must not be empty, got {self.name!r}")
        values = {
            "n_balls": check.integer("n_balls", self.n_balls, minimum=3),
            "ball_diameter_m": check.positive("ball_diameter_m", self.ball_diameter_m),
            "pitch_diameter_m": check.positive("pitch_diameter_m", self.pitch_diameter_m),
            "contact_angle_rad": check.in_range(
                "contact_angle_rad",
                self.contact_angle_rad,
                0.0,
                math.pi / 2,
                low_open=False,
                high_open=True,
            ),
            "radial_clearance_m": check.non_negative("radial_clearance_m", self.radial_clearance_m),
            "youngs_modulus_pa": check.positive("youngs_modulus_pa", self.youngs_modulus_pa),
            "poisson_ratio": check.in_range(
                "poisson_ratio", self.poisson_ratio, 0.0, 0.5, low_open=False, high_open=True
            ),
        }
        for field in ("inner_groove_conformity", "outer_groove_conformity"):
            values[field] = check.in_range(
                field, getattr(self, field), 0.5, 1.0, low_open=True, high_open=True
            )
        check.instance("source", self.source, str)
        if self.load_deflection_factor_n_m15 is not None:
            values["load_deflection_factor_n_m15"] = check.positive(
                "load_deflection_factor_n_m15", self.load_deflection_factor_n_m15
            )
        ratio = values["ball_diameter_m"] / values["pitch_diameter_m"]
        if ratio >= 1.0 or values["n_balls"] * math.asin(ratio) >= math.pi:
            raise ParameterError(
                f"ball_diameter_m {self.ball_diameter_m!r}: {self.n_balls} balls do not fit on "
                f"pitch_diameter_m {self.pitch_diameter_m!r}"
            )
        # Store plain Python numbers, whatever numeric type came in.
        for field, value in values.items():
            object.__setattr__(self, field, value)

    @property
    def ball_radius_m(self) -> float:
        """Ball radius d / 2 in m."""
        return 0.5 * self.ball_diameter_m

    @property
    def diameter_ratio(self) -> float:
        """gamma = d cos(alpha) / D, the ratio every kinematic formula uses."""
        return self.ball_diameter_m * math.cos(self.contact_angle_rad) / self.pitch_diameter_m

    @property
    def inner_raceway_radius_m(self) -> float:
        """Radius of the inner-race contact circle, (D - d cos alpha) / 2, in m."""
        return 0.5 * self.pitch_diameter_m * (1.0 - self.diameter_ratio)

    @property
    def outer_raceway_radius_m(self) -> float:
        """Radius of the outer-race contact circle, (D + d cos alpha) / 2, in m."""
        return 0.5 * self.pitch_diameter_m * (1.0 + self.diameter_ratio)
