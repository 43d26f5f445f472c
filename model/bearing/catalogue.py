"""The built-in bearing catalogue (``CATALOGUE``) and lookup by name (``get_bearing``).

Entries
-------
``6305 (Patil 2010)``
    The bearing of Patil et al. (2010). Their stated frequencies fix
    Z = (BPFO + BPFI) / f_r = 7 and (d/D) cos(alpha) = 0.26; with alpha = 0 and the
    pitch diameter D = 44.0 mm (a little outside the mean of bore and outside
    diameter), d = 11.44 mm, close to the 11.5 mm balls a 6305 usually carries. It
    carries the paper's K = 8.37536e9 N/m^1.5 (see :mod:`model.bearing.contact`).
``6205-2RS JEM SKF``, ``6203-2RS JEM SKF``
    The drive-end and fan-end bearings of the Case Western Reserve University bearing
    data centre, as its bearing-information page gives them.
``ZA-2115 Rexnord``
    The double-row bearing of the IMS/NASA run-to-failure data set (Qiu, Lee, Lin, Yu,
    J. Sound Vib. 289 (2006) 1066-1090): 16 rolling elements per row, d = 0.331 in,
    D = 2.815 in, contact angle 15.17 deg. Its rolling elements are rollers, so only its
    kinematics are meaningful; the ball contact model does not describe it.
``NICE (MFPT)``
    The bearing of the MFPT (Society for Machinery Failure Prevention Technology) fault
    data sets: 8 rolling elements of 0.235 in on a 1.245 in pitch, contact angle 0, as
    the data set's description gives them.
``6203 (Paderborn KAt)``
    The test bearing of the Paderborn University KAt data centre (Lessmeier, Kimotho,
    Zimmer, Sextro, PHM Society European Conference 2016): 8 balls of 6.75 mm on a
    28.55 mm pitch.
``UER204 LDK (XJTU-SY)``
    The bearing of the XJTU-SY run-to-failure data set (Wang, Lei, Li, Li, IEEE Trans.
    Reliab. 69 (2020) 401-412): 8 balls of 7.92 mm on a 34.55 mm pitch.

Not here: the internal geometry (ball count and diameter) of the standard 60xx, 62xx
and 63xx sizes, which the manufacturers' catalogues do not publish (they give boundary
dimensions and ratings); and the HIT-SM rig's bearing, whose ball set we found no
published source for. Such a bearing is given by its ball set (``POST /v1/bearings``,
``bearing-cm diagnose --balls ...`` or a ``bearings.csv`` row).

Names match exactly, then ignoring case and blanks, then by a unique prefix (``6205`` is
``6205-2RS JEM SKF``); the API and the CLI resolve them with the same function.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

from model.bearing.geometry import BearingGeometry
from model.errors import ParameterError

_MM = 1e-3
_INCH = 25.4e-3

# The paper's stated load-deflection factor of its 6305 (Patil et al. 2010, section 2).
PATIL_2010_LOAD_DEFLECTION_FACTOR_N_M15 = 8.37536e9

_ENTRIES = (
    BearingGeometry(
        name="6305 (Patil 2010)",
        n_balls=7,
        ball_diameter_m=0.26 * 44.0 * _MM,
        pitch_diameter_m=44.0 * _MM,
        source=(
            "Patil, Mathew, Rajendrakumar, Desai, Int. J. Mech. Sci. 52 (2010) 1193-1201: "
            "Z = 7 and (d/D) cos(alpha) = 0.26 from the stated BPFO/BPFI; D = 44.0 mm chosen "
            "for a 25 x 62 x 17 mm 6305; K as stated in the paper"
        ),
        load_deflection_factor_n_m15=PATIL_2010_LOAD_DEFLECTION_FACTOR_N_M15,
    ),
    BearingGeometry(
        name="6205-2RS JEM SKF",
        n_balls=9,
        ball_diameter_m=7.94 * _MM,
        pitch_diameter_m=39.0398 * _MM,
        source="CWRU bearing data centre, drive-end bearing (bearing-information page)",
    ),
    BearingGeometry(
        name="6203-2RS JEM SKF",
        n_balls=8,
        ball_diameter_m=6.7462 * _MM,
        pitch_diameter_m=28.4988 * _MM,
        source="CWRU bearing data centre, fan-end bearing (bearing-information page)",
    ),
    BearingGeometry(
        name="ZA-2115 Rexnord",
        n_balls=16,
        ball_diameter_m=0.331 * _INCH,
        pitch_diameter_m=2.815 * _INCH,
        contact_angle_rad=math.radians(15.17),
        source=(
            "IMS/NASA bearing data set; Qiu et al., J. Sound Vib. 289 (2006) 1066-1090 "
            "(double-row roller bearing: kinematics only)"
        ),
    ),
    BearingGeometry(
        name="NICE (MFPT)",
        n_balls=8,
        ball_diameter_m=0.235 * _INCH,
        pitch_diameter_m=1.245 * _INCH,
        source="MFPT bearing fault data sets, description of the test rig's NICE bearing",
    ),
    BearingGeometry(
        name="6203 (Paderborn KAt)",
        n_balls=8,
        ball_diameter_m=6.75 * _MM,
        pitch_diameter_m=28.55 * _MM,
        source=(
            "Paderborn University KAt data centre; Lessmeier et al., PHM Society European "
            "Conference 2016 (test bearing 6203)"
        ),
    ),
    BearingGeometry(
        name="UER204 LDK (XJTU-SY)",
        n_balls=8,
        ball_diameter_m=7.92 * _MM,
        pitch_diameter_m=34.55 * _MM,
        source="XJTU-SY bearing data set; Wang et al., IEEE Trans. Reliab. 69 (2020) 401-412",
    ),
)

CATALOGUE: Mapping[str, BearingGeometry] = MappingProxyType({g.name: g for g in _ENTRIES})


def get_bearing(name: str, *, prefix: bool = True) -> BearingGeometry:
    """Look up a catalogue bearing by its name.

    Parameters
    ----------
    name : str
        One of the keys of :data:`CATALOGUE`; matched exactly first, then ignoring case
        and blanks, then as the unique prefix of one name (ignoring case and blanks).
    prefix : bool
        False: no prefix matching (whether ``name`` is itself a catalogue name).

    Returns
    -------
    BearingGeometry

    Raises
    ------
    ParameterError
        If ``name`` is not a string, names no catalogue bearing, or is the prefix of
        several.
    """
    return match_name(name, CATALOGUE, prefix=prefix)


def match_name(
    name: str, table: Mapping[str, BearingGeometry], *, prefix: bool = True
) -> BearingGeometry:
    """The bearing of ``table`` that ``name`` names, by the rule of :func:`get_bearing`.

    Exactly, then ignoring case and blanks, then (``prefix``) as the unique prefix of one
    key; a dataset's ``bearings.csv`` rows are looked up the same way as the catalogue.

    Raises
    ------
    ParameterError
        If ``name`` is not a string, names no key of ``table``, or is the prefix of several.
    """
    if not isinstance(name, str):
        raise ParameterError(f"name must be a str, got {name!r}")
    if name in table:
        return table[name]
    wanted = _squash(name)
    exact = [g for key, g in table.items() if _squash(key) == wanted]
    if exact:
        return exact[0]
    prefixed = sorted(key for key in table if prefix and wanted and _squash(key).startswith(wanted))
    if len(prefixed) == 1:
        return table[prefixed[0]]
    if prefixed:
        raise ParameterError(f"{name!r} matches several bearings ({'; '.join(prefixed)})")
    raise ParameterError(f"unknown bearing {name!r}; known: {'; '.join(sorted(table))}")


def _squash(name: str) -> str:
    return "".join(name.split()).casefold()
