"""Hertzian ball contact: load-deflection factors, ball forces, static load distribution.

Harris' method (Harris & Kotzalas, Essential Concepts of Rolling Bearing Technology,
2007, ch. 6) gives, for a point contact of curvature sum ``sum rho`` and curvature
difference ``F(rho)``, the deflection under a load Q

    delta = (delta* / 2) (3 Q eta / (2 sum rho))^(2/3) sum rho,   eta = 2 (1 - nu^2) / E

so that Q = K_p delta^(3/2) with K_p = [ (delta*/2)^(3/2) (3 eta / 2) sqrt(sum rho) ]^-1.
For steel (E = 207.5 GPa, nu = 0.3) this is Harris' K_p = 2.15e5 (sum rho)^(-1/2)
(delta*)^(-3/2) in N/mm^1.5. delta* comes from the ellipticity kappa = a/b of the
contact ellipse, which solves

    F(rho) = ((kappa^2 + 1) E(e) - 2 K(e)) / ((kappa^2 - 1) E(e)),   e^2 = 1 - 1/kappa^2,

    delta* = (2 K(e) / pi) (pi / (2 kappa^2 E(e)))^(1/3),

with K, E the complete elliptic integrals (``scipy.special.ellipk``/``ellipe`` take the
parameter m = e^2); no table is read. The two contacts of a ball act in series:
K = [ (1/K_i)^(1/n) + (1/K_o)^(1/n) ]^(-n), n = 3/2.

The catalogue 6305 carries the K that Patil et al. (2010) state (8.37536e9 N/m^1.5,
what this method gives for groove conformities of about 0.547; their Table 1 is not
available), so that its simulations reproduce the paper; every other bearing uses the K
computed here.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy import special

from model import _validate as check
from model._lean import brentq
from model.bearing.geometry import BearingGeometry
from model.errors import ParameterError, SimulationError

# Load-deflection exponent of a point (ball) contact, Hertz.
BALL_EXPONENT = 1.5

Race = Literal["inner", "outer"]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RaceContact:
    """Hertz contact of one ball with one race.

    Attributes
    ----------
    race : {"inner", "outer"}
    curvature_sum_per_m : float
        sum rho in 1/m.
    curvature_difference : float
        F(rho), dimensionless, in [0, 1).
    ellipticity : float
        kappa = a / b of the contact ellipse, >= 1.
    dimensionless_deformation : float
        delta*, dimensionless, in (0, 1].
    load_deflection_factor_n_m15 : float
        K_p in N/m^1.5.
    """

    race: Race
    curvature_sum_per_m: float
    curvature_difference: float
    ellipticity: float
    dimensionless_deformation: float
    load_deflection_factor_n_m15: float


def _curvature_difference_of(kappa: float) -> float:
    m = 1.0 - 1.0 / kappa**2
    big_k, big_e = special.ellipk(m), special.ellipe(m)
    return float(((kappa**2 + 1.0) * big_e - 2.0 * big_k) / ((kappa**2 - 1.0) * big_e))


def contact_ellipticity(curvature_difference: float) -> float:
    """Ellipticity kappa = a/b of a Hertz point contact from its curvature difference.

    Parameters
    ----------
    curvature_difference : float
        F(rho), in [0, 1).

    Returns
    -------
    float
        kappa >= 1 (1 for a circular contact, F(rho) = 0).

    Raises
    ------
    ParameterError
        If ``curvature_difference`` is outside [0, 1).

    Notes
    -----
    Solves F(rho) = ((kappa^2+1) E(e) - 2 K(e)) / ((kappa^2-1) E(e)) for kappa by
    Brent's method on ln(kappa).
    """
    f_rho = check.in_range(
        "curvature_difference", curvature_difference, 0.0, 1.0, low_open=False, high_open=True
    )
    if f_rho < 1e-12:
        return 1.0
    # F(rho) rises monotonically from 0 (kappa = 1) towards 1. kappa = e^12 is beyond
    # any real contact, and further out 1 - 1/kappa^2 rounds to 1 in double precision.
    low, high = 1e-9, 12.0
    if _curvature_difference_of(math.exp(low)) >= f_rho:
        return math.exp(low)
    if _curvature_difference_of(math.exp(high)) <= f_rho:
        raise ParameterError(
            f"curvature_difference too close to 1 for a point contact, got {curvature_difference!r}"
        )
    log_kappa = brentq(
        lambda u: _curvature_difference_of(math.exp(u)) - f_rho, low, high, xtol=1e-14
    )
    return math.exp(log_kappa)


def dimensionless_deformation(curvature_difference: float) -> float:
    """Harris' dimensionless contact deformation delta* from the curvature difference.

    Parameters
    ----------
    curvature_difference : float
        F(rho), in [0, 1).

    Returns
    -------
    float
        delta* = (2 K(e) / pi) (pi / (2 kappa^2 E(e)))^(1/3); 1 for a circular contact.

    Raises
    ------
    ParameterError
        If ``curvature_difference`` is outside [0, 1).
    """
    kappa = contact_ellipticity(curvature_difference)
    m = 1.0 - 1.0 / kappa**2
    big_k, big_e = special.ellipk(m), special.ellipe(m)
    return float(2.0 * big_k / math.pi * (math.pi / (2.0 * kappa**2 * big_e)) ** (1.0 / 3.0))


def race_contact(geometry: BearingGeometry, race: Race) -> RaceContact:
    """Curvatures and load-deflection factor of a ball's contact with one race.

    Parameters
    ----------
    geometry : BearingGeometry
    race : {"inner", "outer"}

    Returns
    -------
    RaceContact

    Raises
    ------
    ParameterError
        If ``geometry`` is not a BearingGeometry or ``race`` is not "inner"/"outer".

    Notes
    -----
    With gamma = d cos(alpha) / D and groove conformity f (Harris & Kotzalas 2007, ch. 2),
    inner: d sum rho = 4 - 1/f_i + 2 gamma/(1 - gamma),
    F(rho) = (1/f_i + 2 gamma/(1 - gamma)) / (d sum rho);
    outer: d sum rho = 4 - 1/f_o - 2 gamma/(1 + gamma),
    F(rho) = (1/f_o - 2 gamma/(1 + gamma)) / (d sum rho).
    """
    check.instance("geometry", geometry, BearingGeometry)
    check.choice("race", race, ("inner", "outer"))
    gamma = geometry.diameter_ratio
    d = geometry.ball_diameter_m
    if race == "inner":
        conformity = geometry.inner_groove_conformity
        ring = 2.0 * gamma / (1.0 - gamma)
    else:
        conformity = geometry.outer_groove_conformity
        ring = -2.0 * gamma / (1.0 + gamma)
    d_sum_rho = 4.0 - 1.0 / conformity + ring
    race_term = 1.0 / conformity + ring
    sum_rho = d_sum_rho / d
    f_rho = race_term / d_sum_rho
    kappa = contact_ellipticity(f_rho)
    delta_star = dimensionless_deformation(f_rho)
    eta = 2.0 * (1.0 - geometry.poisson_ratio**2) / geometry.youngs_modulus_pa
    k_p = 1.0 / ((0.5 * delta_star) ** 1.5 * 1.5 * eta * math.sqrt(sum_rho))
    return RaceContact(race, sum_rho, f_rho, kappa, delta_star, k_p)


def series_load_deflection_factor(
    inner_n_m15: float, outer_n_m15: float, *, exponent: float = BALL_EXPONENT
) -> float:
    """Load-deflection factor of two Hertz contacts in series.

    Parameters
    ----------
    inner_n_m15, outer_n_m15 : float
        K_i and K_o in N/m^n, > 0.
    exponent : float, default 1.5
        Load-deflection exponent n, > 0 (3/2 balls, 10/9 rollers).

    Returns
    -------
    float
        K = [ (1/K_i)^(1/n) + (1/K_o)^(1/n) ]^(-n) in N/m^n.

    Raises
    ------
    ParameterError
        If an argument is not > 0.
    """
    k_i = check.positive("inner_n_m15", inner_n_m15)
    k_o = check.positive("outer_n_m15", outer_n_m15)
    n = check.positive("exponent", exponent)
    return float(((1.0 / k_i) ** (1.0 / n) + (1.0 / k_o) ** (1.0 / n)) ** (-n))


def harris_load_deflection_factor(geometry: BearingGeometry) -> float:
    """K of one ball (inner and outer contact in series) by Harris' method.

    Parameters
    ----------
    geometry : BearingGeometry

    Returns
    -------
    float
        K in N/m^1.5, ignoring any K the geometry states.

    Raises
    ------
    ParameterError
        If ``geometry`` is not a BearingGeometry.
    """
    check.instance("geometry", geometry, BearingGeometry)
    return _harris_k(geometry)


@functools.lru_cache(maxsize=64)
def _harris_k(geometry: BearingGeometry) -> float:
    # Cached: every case of a simulated batch asks for it, and each answer solves the
    # two contact ellipses again (geometries are frozen, so the key is the bearing).
    inner = race_contact(geometry, "inner").load_deflection_factor_n_m15
    outer = race_contact(geometry, "outer").load_deflection_factor_n_m15
    return series_load_deflection_factor(inner, outer)


def load_deflection_factor(geometry: BearingGeometry) -> float:
    """The K the simulator uses: the stated one if the geometry has it, else Harris'.

    Parameters
    ----------
    geometry : BearingGeometry

    Returns
    -------
    float
        K in N/m^1.5.

    Raises
    ------
    ParameterError
        If ``geometry`` is not a BearingGeometry.
    """
    check.instance("geometry", geometry, BearingGeometry)
    if geometry.load_deflection_factor_n_m15 is not None:
        return geometry.load_deflection_factor_n_m15
    return harris_load_deflection_factor(geometry)


def ball_contact_forces(
    displacement_x_m: float | FloatArray,
    displacement_y_m: float | FloatArray,
    ball_angles_rad: FloatArray,
    *,
    load_deflection_factor_n_m15: float,
    clearance_m: float,
    extra_gap_m: float | FloatArray = 0.0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Hertz ball loads and the resultant force on the inner race.

    Parameters
    ----------
    displacement_x_m, displacement_y_m : float or array, shape (...)
        Inner-race displacement relative to the outer race, m.
    ball_angles_rad : array, shape (..., Z)
        Angular position of every ball, rad, 0 along +x (the load).
    load_deflection_factor_n_m15 : float
        K in N/m^1.5, > 0.
    clearance_m : float
        Radial clearance C_r in m, >= 0.
    extra_gap_m : float or array broadcastable to (..., Z), default 0
        Additional gap per ball (a defect dip under it), m.

    Returns
    -------
    ball_loads_n : array, shape (..., Z)
        K max(delta, 0)^(3/2), N.
    force_x_n, force_y_n : array, shape (...)
        Sum of the ball loads along x and y, N.

    Notes
    -----
    delta_i = x cos(theta_i) + y sin(theta_i) - C_r - gap_i (Patil et al. 2010).
    Only the scalar arguments are checked (this is the inner loop of the statics and of
    the reference integrator); non-finite arrays give non-finite forces.

    Raises
    ------
    ParameterError
        If ``load_deflection_factor_n_m15`` is not > 0 or ``clearance_m`` not >= 0.
    """
    check.positive("load_deflection_factor_n_m15", load_deflection_factor_n_m15)
    check.non_negative("clearance_m", clearance_m)
    cos_t, sin_t = np.cos(ball_angles_rad), np.sin(ball_angles_rad)
    x = np.asarray(displacement_x_m, dtype=float)[..., None]
    y = np.asarray(displacement_y_m, dtype=float)[..., None]
    delta = x * cos_t + y * sin_t - clearance_m - extra_gap_m
    compression = np.maximum(delta, 0.0)
    loads = load_deflection_factor_n_m15 * compression * np.sqrt(compression)
    return loads, np.sum(loads * cos_t, axis=-1), np.sum(loads * sin_t, axis=-1)


@dataclass(frozen=True, eq=False)
class LoadDistribution:
    """Static equilibrium of the inner race under a radial load along +x.

    Attributes
    ----------
    load_n : float
        Radial load W, N.
    displacement_x_m, displacement_y_m : float
        Inner-race displacement at equilibrium, m.
    ball_angles_rad : ndarray, shape (Z,)
        Ball positions, rad.
    ball_loads_n : ndarray, shape (Z,)
        Ball loads, N.
    stiffness_n_per_m : ndarray, shape (2, 2)
        Tangent stiffness d(F_x, F_y)/d(x, y) at equilibrium, N/m.
    """

    load_n: float
    displacement_x_m: float
    displacement_y_m: float
    ball_angles_rad: FloatArray
    ball_loads_n: FloatArray
    stiffness_n_per_m: FloatArray

    @property
    def max_ball_load_n(self) -> float:
        """The largest ball load, N."""
        return float(np.max(self.ball_loads_n))

    @property
    def radial_stiffness_n_per_m(self) -> float:
        """Stiffness along the load, k_xx, N/m."""
        return float(self.stiffness_n_per_m[0, 0])


def _tangent_stiffness(
    x: float, y: float, angles: FloatArray, k: float, clearance: float, gap: FloatArray
) -> FloatArray:
    cos_t, sin_t = np.cos(angles), np.sin(angles)
    delta = np.maximum(x * cos_t + y * sin_t - clearance - gap, 0.0)
    slope = BALL_EXPONENT * k * np.sqrt(delta)
    return np.array(
        [
            [np.sum(slope * cos_t * cos_t), np.sum(slope * cos_t * sin_t)],
            [np.sum(slope * cos_t * sin_t), np.sum(slope * sin_t * sin_t)],
        ]
    )


def _solve_equilibrium(
    load: float, angles: FloatArray, k: float, clearance: float, gap: FloatArray
) -> tuple[float, float]:
    def residual(x: float, y: float) -> FloatArray:
        _, fx, fy = ball_contact_forces(
            x, y, angles, load_deflection_factor_n_m15=k, clearance_m=clearance, extra_gap_m=gap
        )
        return np.array([float(fx) - load, float(fy)])

    # First along the load alone (F_x is monotone in x), then Newton in (x, y).
    high = clearance + float(np.max(gap)) + (load / k) ** (2.0 / 3.0)
    for _ in range(60):
        if residual(high, 0.0)[0] > 0.0:
            break
        high *= 2.0
    x = brentq(lambda u: residual(u, 0.0)[0], 0.0, high, xtol=1e-18, rtol=1e-13)
    y = 0.0
    for _ in range(100):
        miss = residual(x, y)
        norm = float(np.max(np.abs(miss)))
        if norm <= 1e-11 * load:
            return x, y
        jac = _tangent_stiffness(x, y, angles, k, clearance, gap)
        step = np.linalg.lstsq(jac, miss, rcond=None)[0]
        scale = 1.0
        while (
            scale > 1e-6
            and np.max(np.abs(residual(x - scale * step[0], y - scale * step[1]))) >= norm
        ):
            scale *= 0.5
        x, y = x - scale * step[0], y - scale * step[1]
    raise SimulationError(f"static equilibrium not found for load_n={load!r}")


def static_load_distribution(
    geometry: BearingGeometry,
    *,
    load_n: float,
    cage_angle_rad: float = 0.0,
    load_deflection_factor_n_m15: float | None = None,
    radial_clearance_m: float | None = None,
    extra_gap_m: npt.ArrayLike | None = None,
) -> LoadDistribution:
    """Static ball-load distribution and stiffness under a radial load along +x.

    Parameters
    ----------
    geometry : BearingGeometry
    load_n : float
        Radial load W in N, > 0.
    cage_angle_rad : float, default 0
        Angle of ball 0; ball i sits at cage_angle_rad + 2 pi i / Z.
    load_deflection_factor_n_m15 : float, optional
        K in N/m^1.5, > 0; default :func:`load_deflection_factor` of ``geometry``.
    radial_clearance_m : float, optional
        C_r in m, >= 0; default ``geometry.radial_clearance_m``.
    extra_gap_m : array_like, shape (Z,), optional
        Additional gap per ball (a defect under it) in m, each >= 0.

    Returns
    -------
    LoadDistribution

    Raises
    ------
    ParameterError
        Naming the invalid argument.
    SimulationError
        If Newton's method does not converge.

    Notes
    -----
    Solves sum_i K max(delta_i, 0)^(3/2) (cos theta_i, sin theta_i) = (W, 0). At zero
    clearance the largest ball load tends to Stribeck's Q_max = 4.37 W / Z (Harris &
    Kotzalas 2007, ch. 7).
    """
    check.instance("geometry", geometry, BearingGeometry)
    load = check.positive("load_n", load_n)
    phase = check.real("cage_angle_rad", cage_angle_rad)
    k = (
        load_deflection_factor(geometry)
        if load_deflection_factor_n_m15 is None
        else check.positive("load_deflection_factor_n_m15", load_deflection_factor_n_m15)
    )
    clearance = (
        geometry.radial_clearance_m
        if radial_clearance_m is None
        else check.non_negative("radial_clearance_m", radial_clearance_m)
    )
    z = geometry.n_balls
    if extra_gap_m is None:
        gap = np.zeros(z)
    else:
        gap = np.asarray(extra_gap_m, dtype=float)
        if gap.shape != (z,) or not np.all(np.isfinite(gap)) or np.any(gap < 0):
            raise ParameterError(f"extra_gap_m must be {z} finite values >= 0, got {extra_gap_m!r}")
    angles = phase + 2.0 * np.pi * np.arange(z) / z
    x, y = _solve_equilibrium(load, angles, k, clearance, gap)
    loads, _, _ = ball_contact_forces(
        x, y, angles, load_deflection_factor_n_m15=k, clearance_m=clearance, extra_gap_m=gap
    )
    return LoadDistribution(
        load_n=load,
        displacement_x_m=float(x),
        displacement_y_m=float(y),
        ball_angles_rad=angles,
        ball_loads_n=loads,
        stiffness_n_per_m=_tangent_stiffness(x, y, angles, k, clearance, gap),
    )


def radial_stiffness(geometry: BearingGeometry, *, load_n: float, **options: Any) -> float:
    """Radial stiffness k_xx of the bearing at a load, N/m.

    Parameters
    ----------
    geometry : BearingGeometry
    load_n : float
        Radial load in N, > 0.
    **options
        ``cage_angle_rad``, ``load_deflection_factor_n_m15``, ``radial_clearance_m`` as in
        :func:`static_load_distribution`.

    Returns
    -------
    float
        dF_x/dx at the static equilibrium, N/m. The small-oscillation natural frequency
        of a rotor of mass M along the load is sqrt(k_xx / M) / (2 pi).

    Raises
    ------
    ParameterError
        Naming the invalid argument.
    """
    distribution = static_load_distribution(geometry, load_n=load_n, **options)
    return distribution.radial_stiffness_n_per_m
