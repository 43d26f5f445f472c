"""Overall levels of a stored record (``model.signal.levels``) and its ISO 20816-3 zone,
and the hint for a speed given in the wrong unit (``model.signal.speed_hint``).

``blob_levels`` runs where the diagnosis runs (a worker process, or the request's
thread) and reads the blob a block at a time; ``zone_for`` applies the point's machine
class. Both feed the diagnosis row's level columns and its ``indicators``.
"""

from __future__ import annotations

from model.signal.levels import (
    STANDARD_GRAVITY_M_S2,
    VibrationLevels,
    iso20816_zone,
    vibration_levels,
)
from model.signal.speed_hint import speed_unit_hint
from service.storage.npy_blocks import NpyBlocks

__all__ = ["LEVEL_COLUMNS", "blob_levels", "blob_speed_hint", "scale_to_m_s2", "zone_for"]

# The diagnosis columns (and indicator names) the levels fill.
LEVEL_COLUMNS = tuple(VibrationLevels.__dataclass_fields__)

_SCALE_TO_M_S2 = {"g": STANDARD_GRAVITY_M_S2, "m/s^2": 1.0}


def scale_to_m_s2(units: str) -> float:
    """The factor from a record's ``units`` to m/s^2."""
    try:
        return _SCALE_TO_M_S2[units]
    except KeyError:
        raise ValueError(f"units {units!r}: expected one of {sorted(_SCALE_TO_M_S2)}") from None


def blob_levels(
    blob_path: str, *, fs_hz: float, units: str, band_hz: tuple[float, float] | None
) -> VibrationLevels:
    """The levels of the record stored at ``blob_path`` (a 1-D ``.npy`` file)."""
    return vibration_levels(
        NpyBlocks(blob_path), fs_hz=fs_hz, scale_to_m_s2=scale_to_m_s2(units), band_hz=band_hz
    )


def zone_for(
    levels: VibrationLevels, *, machine_group: int | None, support: str | None, rpm: float
) -> str | None:
    """The ISO 20816-3 zone of ``levels`` for a point's class (None when it is unknown)."""
    return iso20816_zone(
        levels.rms_velocity_mm_s, machine_group=machine_group, support=support, rpm=rpm
    )


def blob_speed_hint(blob_path: str, *, fs_hz: float, rpm: float) -> str | None:
    """A note when the record's shaft lines sit at 60 or 1/60 times ``rpm`` (a speed
    given in the wrong unit), else None."""
    found_hz = speed_unit_hint(NpyBlocks(blob_path), fs_hz=fs_hz, nominal_hz=rpm / 60.0)
    if found_hz is None:
        return None
    return (
        f"no shaft-rate line near rpm={rpm:g}, but one at {found_hz * 60.0:.4g} rev/min "
        f"({found_hz:.4g} Hz): was the speed given in the wrong unit (rpm is rev/min)?"
    )
