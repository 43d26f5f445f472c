"""Defect length from the entry-to-exit delay, or the bound the record sets on it.

In the Hertzian simulator (``model.bearing.simulate``) a ball crossing a defect of
length L at the contact speed v unloads at the entry edge and is reloaded at the exit
edge L / v later, so the measured delay (``entry_exit.measure_entry_exit``) gives
``L = v dt``, with v from the measured fault rate (slip included). A ball that pivots
into a defect deeper than its drop strikes the exit edge half-way (Sawalhi & Randall
2011); the record does not tell the depth, so the interval reaches ``2 v dt``. Without
a resolved, repeated pair of onsets there is no point estimate: the record cannot
separate delays below ``dt_min`` (``X = 2 v dt_min``), and a long defect whose entry
unloads the ball too gradually to ring the band (so the simulator's 2-8 mm defects)
shows its exit alone, so the bound is "smaller than" ``2 v dt_max``, the longest delay
searched (or X, where that is more): it holds every length the measurement allows.

References
----------
Sawalhi N., Randall R.B., MSSP 25 (2011) 846-870 (see ``entry_exit``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from model._validate import non_negative, positive
from model.bearing.geometry import BearingGeometry
from model.diagnosis.entry_exit import MIN_PASSES, contact_speed_m_s, measure_entry_exit
from model.errors import ParameterError
from model.signal._filterbank import RecordSpectrum

__all__ = ["INTERVAL_PROBABILITY", "SLIP_SPREAD", "SizeEstimate", "estimate_size"]

INTERVAL_PROBABILITY = 0.8
# Pass-to-pass slip of the rolling elements, relative (Patil et al. 2010: 1-2 %).
SLIP_SPREAD = 0.01
# z of the central 80 % of a normal law.
_Z80 = 1.2816
# Ball over a defect deeper than its drop: exit strike at half the length.
_PIVOT_FACTOR = 2.0
_HYPOTHESES = ("outer", "inner", "ball")


@dataclass(frozen=True)
class SizeEstimate:
    """Defect length with its 80 % interval, or the bound the record sets.

    Attributes
    ----------
    hypothesis : str
        The defect type the size refers to.
    size_mm : float or None
        Length along the rolling direction, mm; None below resolution.
    interval_mm : tuple of float or None
        80 % interval ``(low, high)``, mm; ``(0, top)`` below resolution, ``top`` the
        most of ``X`` and ``2 v dt_max`` (and ``2 v dt`` of a repeated pair below
        resolution); None when nothing could be measured.
    resolution_mm : float or None
        ``X = 2 v dt_min``: below it the record cannot separate an entry from an exit, mm.
    below_resolution : bool
        True when there is no point estimate, only the bound "smaller than ``top``".
    contact_speed_m_s : float
        ``v`` used, m/s.
    basis : str
        What the estimate rests on, or why there is none.
    """

    hypothesis: str
    size_mm: float | None
    interval_mm: tuple[float, float] | None
    resolution_mm: float | None
    below_resolution: bool
    contact_speed_m_s: float
    basis: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "hypothesis": self.hypothesis,
            "size_mm": self.size_mm,
            "interval_mm": None if self.interval_mm is None else list(self.interval_mm),
            "resolution_mm": self.resolution_mm,
            "below_resolution": self.below_resolution,
            "contact_speed_m_s": self.contact_speed_m_s,
            "basis": self.basis,
        }


def estimate_size(
    spectrum: RecordSpectrum,
    *,
    hypothesis: str,
    band_hz: tuple[float, float],
    fault_hz: float,
    geometry: BearingGeometry,
    shaft_speed_hz: float,
    speed_uncertainty_hz: float = 0.0,
) -> SizeEstimate:
    """Defect length and 80 % interval from the entry-to-exit delay of one record.

    Parameters
    ----------
    spectrum : RecordSpectrum
        FFT of the record (not whitened).
    hypothesis : {"outer", "inner", "ball"}
        The verdict.
    band_hz : tuple of float
        The diagnosis band of that family, Hz.
    fault_hz : float
        Its measured fault rate (BPFO, BPFI or 2 x BSF), Hz, > 0.
    geometry : BearingGeometry
    shaft_speed_hz : float
        Refined shaft speed, Hz, > 0.
    speed_uncertainty_hz : float, default 0
        One standard uncertainty of ``shaft_speed_hz``, Hz, >= 0.

    Returns
    -------
    SizeEstimate

    Raises
    ------
    ParameterError
        Naming the first invalid argument.

    Notes
    -----
    ``L = v dt`` (the simulator's event pair); interval
    ``[v_lo dt_lo, 2 v_hi dt_hi]`` with ``v_lo, v_hi = v (1 -/+ 1.28 u)``.
    """
    if hypothesis not in _HYPOTHESES:
        raise ParameterError(f"hypothesis must be one of {_HYPOTHESES}, got {hypothesis!r}")
    fr = positive("shaft_speed_hz", shaft_speed_hz)
    u_speed = non_negative("speed_uncertainty_hz", speed_uncertainty_hz)
    v = contact_speed_m_s(geometry, family=hypothesis, fault_hz=fault_hz)
    timing = measure_entry_exit(spectrum, band_hz=band_hz, fault_hz=fault_hz)
    u = math.hypot(u_speed / fr, spectrum.resolution_hz / float(fault_hz), SLIP_SPREAD)
    v_lo, v_hi = v * max(1.0 - _Z80 * u, 0.0), v * (1.0 + _Z80 * u)
    bound = _PIVOT_FACTOR * v_hi * timing.resolution_s * 1e3
    size = v * timing.dt_s * 1e3 if timing.detected else math.nan
    if timing.detected and size >= bound:
        lo_s, hi_s = timing.dt_interval_s
        return SizeEstimate(
            hypothesis=hypothesis,
            size_mm=size,
            interval_mm=(v_lo * lo_s * 1e3, _PIVOT_FACTOR * v_hi * hi_s * 1e3),
            resolution_mm=bound,
            below_resolution=False,
            contact_speed_m_s=v,
            basis=f"{timing.note}; L = v dt with v = {v:.3f} m/s from the measured fault rate "
            f"(Hertzian simulator's entry/exit pair); the interval reaches 2 v dt "
            f"(a ball pivoting into a deep defect strikes its far edge half-way)",
        )
    if timing.n_passes < MIN_PASSES:
        return SizeEstimate(
            hypothesis, None, None, None, False, v, f"size not measured: {timing.note}"
        )
    # No resolved pair. One onset (or a pair closer than the record separates) is what a
    # defect shorter than X shows, but also what a long one shows whose entry unloads the
    # ball too gradually to ring the band (the Hertzian simulator's 2-8 mm defects): the
    # record bounds the length only by the longest delay searched.
    longest = _PIVOT_FACTOR * v_hi * timing.max_delay_s * 1e3
    top = max(bound, longest)
    pair = ""
    if timing.detected:
        # A repeated pair whose v dt is below what the record separates: it may be the
        # ringing of a shorter defect, or the entry and exit of one up to 2 v dt long.
        top = max(top, _PIVOT_FACTOR * v_hi * timing.dt_interval_s[1] * 1e3)
        pair = (
            "; the repeated pair is either the ringing of a shorter defect or the entry "
            "and exit of a longer one"
        )
    return SizeEstimate(
        hypothesis=hypothesis,
        size_mm=None,
        interval_mm=(0.0, top),
        resolution_mm=bound,
        below_resolution=True,
        contact_speed_m_s=v,
        basis=f"below resolution: smaller than {top:.2f} mm. {timing.note}; "
        f"a delay under {timing.resolution_s * 1e3:.2f} ms at v = {v:.3f} m/s is not "
        f"separable here (X = 2 v dt_min = {bound:.2f} mm), and a long defect whose entry "
        "does not ring the band shows its exit alone, so the length is bounded only by "
        f"the longest delay searched, {timing.max_delay_s * 1e3:.2f} ms "
        f"(2 v dt_max = {longest:.2f} mm){pair}",
    )
