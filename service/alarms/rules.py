"""What an alarm rule measures, and how its state moves (thresholds with hysteresis).

A rule compares one metric of each new diagnosis of its point with ``alert_at`` and
``danger_at``: the state rises as soon as a threshold is reached, and falls only once the
value is ``hysteresis`` below it, so a level that hovers around a threshold changes the
state once, not at every record.
"""

from __future__ import annotations

from collections.abc import Callable

from service.orm.diagnoses import Diagnosis

__all__ = ["FAULTS", "METRICS", "STATES", "ZONES", "metric_value", "next_state"]

STATES = ("normal", "alert", "danger")
FAULTS = ("outer", "inner", "ball")
# ISO 20816-3 zones as numbers, so that "zone C or worse" is ``>= 3``.
ZONES = {"A": 1.0, "B": 2.0, "C": 3.0, "D": 4.0}


def _column(name: str) -> Callable[[Diagnosis, float | None], float | None]:
    return lambda row, _baseline: getattr(row, name)


def _zone(row: Diagnosis, _baseline: float | None) -> float | None:
    return ZONES.get(row.iso20816_zone) if row.iso20816_zone else None


def _fault_confidence(row: Diagnosis, _baseline: float | None) -> float | None:
    if row.verdict == "no_call":  # says nothing either way: the state stays
        return None
    return row.confidence if row.verdict in FAULTS else 0.0


def _size_growth(row: Diagnosis, baseline: float | None) -> float | None:
    if row.size_mm is None:
        return None
    return row.size_mm - (baseline if baseline is not None else row.size_mm)


# metric name -> its value on a diagnosis (given the point's first size, for growth)
METRICS: dict[str, Callable[[Diagnosis, float | None], float | None]] = {
    **{
        name: _column(name)
        for name in (
            "rms_m_s2",
            "peak_m_s2",
            "crest_factor",
            "kurtosis",
            "rms_velocity_mm_s",
            "envelope_rms_m_s2",
        )
    },
    "iso20816_zone": _zone,
    "fault_confidence": _fault_confidence,
    "size_growth_mm": _size_growth,
}


def metric_value(metric: str, row: Diagnosis, *, baseline_size_mm: float | None) -> float | None:
    """The value of ``metric`` on ``row``; None when the diagnosis does not give it."""
    return METRICS[metric](row, baseline_size_mm)


def next_state(
    state: str, value: float, *, alert_at: float, danger_at: float | None, hysteresis: float
) -> str:
    """The state after ``value``: up when a threshold is reached, down only below it by
    more than ``hysteresis``."""
    if danger_at is not None and (
        value >= danger_at or (state == "danger" and value > danger_at - hysteresis)
    ):
        return "danger"
    if value >= alert_at or (state != "normal" and value > alert_at - hysteresis):
        return "alert"
    return "normal"
