"""Kinematic fault frequencies of a ball bearing: FTF, BPFO, BPFI, BSF.

Outer race fixed, inner race turning with the shaft, pure rolling (no slip). With
gamma = d cos(alpha) / D:

* FTF  = f_r / 2 (1 - gamma)                    cage (fundamental train) frequency
* BPFO = Z f_r / 2 (1 - gamma)                  ball pass, outer race
* BPFI = Z f_r / 2 (1 + gamma)                  ball pass, inner race
* BSF  = D f_r / (2 d) (1 - gamma^2)            ball spin; a ball defect strikes at 2 BSF

Harris & Kotzalas, Essential Concepts of Rolling Bearing Technology (2007), ch. 10.
Real bearings slip: measured lines sit 1-2 % (up to ~5 %) from these values.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from model import _validate as check
from model.bearing.geometry import BearingGeometry


@dataclass(frozen=True)
class FaultFrequencies:
    """Fault frequencies of one bearing at one shaft speed, all in Hz.

    Attributes
    ----------
    shaft_speed_hz, ftf_hz, bpfo_hz, bpfi_hz, bsf_hz : float
        Shaft rotation rate f_r, cage, outer-race ball-pass, inner-race ball-pass and
        ball-spin frequency. At ``shaft_speed_hz = 1`` they are shaft orders.
    """

    shaft_speed_hz: float
    ftf_hz: float
    bpfo_hz: float
    bpfi_hz: float
    bsf_hz: float

    @property
    def two_bsf_hz(self) -> float:
        """2 x BSF, the rate at which a ball defect strikes the races."""
        return 2.0 * self.bsf_hz

    @property
    def cage_speed_rad_s(self) -> float:
        """Cage angular speed omega_c = 2 pi FTF in rad/s."""
        return math.tau * self.ftf_hz

    def as_dict(self) -> dict[str, float]:
        """The frequencies as a JSON-ready dict (field names as keys)."""
        return asdict(self)


def fault_frequencies(geometry: BearingGeometry, *, shaft_speed_hz: float) -> FaultFrequencies:
    """Kinematic fault frequencies of ``geometry`` at a shaft speed.

    Parameters
    ----------
    geometry : BearingGeometry
        The bearing.
    shaft_speed_hz : float
        Shaft (inner-race) rotation rate f_r in Hz, > 0.

    Returns
    -------
    FaultFrequencies

    Raises
    ------
    ParameterError
        If ``geometry`` is not a BearingGeometry or ``shaft_speed_hz`` is not > 0.

    Notes
    -----
    See the module docstring for the formulas.
    """
    check.instance("geometry", geometry, BearingGeometry)
    f_r = check.positive("shaft_speed_hz", shaft_speed_hz)
    gamma = geometry.diameter_ratio
    z = geometry.n_balls
    return FaultFrequencies(
        shaft_speed_hz=f_r,
        ftf_hz=0.5 * f_r * (1.0 - gamma),
        bpfo_hz=0.5 * z * f_r * (1.0 - gamma),
        bpfi_hz=0.5 * z * f_r * (1.0 + gamma),
        bsf_hz=0.5 * f_r * geometry.pitch_diameter_m / geometry.ball_diameter_m * (1 - gamma**2),
    )


def fault_orders(geometry: BearingGeometry) -> FaultFrequencies:
    """Fault frequencies in shaft orders (multiples of the shaft rate).

    Parameters
    ----------
    geometry : BearingGeometry

    Returns
    -------
    FaultFrequencies
        At ``shaft_speed_hz = 1``.

    Raises
    ------
    ParameterError
        If ``geometry`` is not a BearingGeometry.
    """
    return fault_frequencies(geometry, shaft_speed_hz=1.0)
