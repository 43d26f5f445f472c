"""Static load rating of a radial ball bearing (ISO 76)."""

from __future__ import annotations

import math

from model import _validate as check
from model.bearing.geometry import BearingGeometry

# ISO 76 static rating of a radial ball bearing, C_0 = f_0 i Z D_w^2 cos(alpha) with
# f_0 (N/mm^2) between 12.3 and 14.7 for deep-groove bearings; the midpoint is taken.
ISO76_F0_N_PER_MM2 = 13.5


def static_load_rating_n(geometry: BearingGeometry) -> float:
    """ISO 76 basic static load rating C_0 of a single-row radial ball bearing, N.

    Parameters
    ----------
    geometry : BearingGeometry

    Returns
    -------
    float
        ``C_0 = f_0 Z D_w^2 cos(alpha)`` with D_w in mm and f_0 = 13.5 N/mm^2 (the
        middle of the ISO 76 range 12.3-14.7 for deep-groove bearings).

    Raises
    ------
    ParameterError
        If ``geometry`` is not a ``BearingGeometry``.

    References
    ----------
    ISO 76:2006, Rolling bearings - Static load ratings, clause 6.1.
    """
    check.instance("geometry", geometry, BearingGeometry)
    d_mm = geometry.ball_diameter_m * 1e3
    return ISO76_F0_N_PER_MM2 * geometry.n_balls * d_mm**2 * math.cos(geometry.contact_angle_rad)
