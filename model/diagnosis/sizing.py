"""Defect size and its 80 % interval from the best-matching simulated signatures.

The estimate is the posterior over the library's size grid computed by
:func:`model.diagnosis.match.score_signatures` (a log-uniform prior over
0.1-3 mm, the signature likelihood, loads and structural nuisances marginalised).
Nothing is fitted to dataset labels: the only inputs are the simulator, the
bearing geometry, the operating point and the measured line pattern.

What the size rests on
----------------------
* **Inner race**: the sideband / carrier ratios at k BPFI +/- f_r. The finite ball
  drops ``r - sqrt(r^2 - L^2/4)`` into a defect of length L; the load-zone
  modulation of the impacts steepens once that drop exceeds the static contact
  deflection, so larger defects give stronger sidebands at a given load. With the
  load unknown the three default loads are averaged over, which widens the interval.
* **All races**: the harmonic roll-off from the entry-to-exit time L / v_rel. Below
  ~1 mm at usual speeds it is much shorter than a fault period and the roll-off is
  dominated by the (unknown, profiled) structural decay, so the harmonics carry
  little size information; the interval then stays close to the prior's.

What it achieves (figures fixed after the method, not used to set it)
-------------------------------------------------------------------
* Simulated 6205 defects of 0.14-2.2 mm at 100 and 500 N, through a housing mode the
  signatures do not know, 0 dB SNR, load unknown to the matcher
  (``benchmarks/bench_signatures.py --sizing``): with 3 harmonics the estimates stay
  within 0.49-0.77 mm for every size (the posterior is the prior, slightly tilted),
  coverage_80 0.89-1.00, MAE ~0.5 mm; with 6 harmonics a 2.2 mm outer-race spall is
  recognised (1.9-2.1 mm) while sizes up to 1.6 mm remain unresolved.
* CWRU (EDM 0.18-0.71 mm, 3 harmonics in the evidence): 80 correctly classified race
  faults, MAE 0.23 mm, Spearman 0.03, coverage_80 1.00: the size is not resolved,
  and the interval says so (``informative`` False, the note).
  Re-measured at bcm-diag-1.1.0 (labels used only to score): 71 correctly
  classified, Spearman 0.17, coverage_80 0.97, MAE 0.27 mm.
* The entry-to-exit time is the physical alternative
  (:mod:`model.diagnosis.entry_exit`: ``L = 2 v_rel dt`` from the pass-averaged
  squared envelope). It recovers >= 2.6 mm synthetic entry/exit pairs at 12 kHz
  but resolves only ``dt`` >= ~0.6 ms there (``L`` >= ~2.2 mm at 1800 rpm),
  while the CWRU notches give 0.05-0.2 ms; on CWRU its 20 significant readings
  were all wrong (1.5-4 mm), so the diagnosis keeps this estimate
  (``combine_with_entry_exit`` holds the rule should it be used: entry-to-exit
  where detected, else this estimate, the note saying which). Sizing
  CWRU-sized defects needs >= 48 kHz broadband records and a model of the single
  event's envelope, or a trend of one machine's own levels; the line pattern
  alone does not carry it.

Quantiles come from the posterior CDF taken linear in ln(size) between grid points
(midpoint rule), so they interpolate smoothly between grid points. An 80 % interval
from a posterior close to the prior leaves out the outer 10 % of the range at each
end: by construction it then misses sizes near the grid ends (about 20 % of a
log-uniform population), which is the honest coverage of an uninformative estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from model.diagnosis.entry_exit import EntryExitEstimate
from model.diagnosis.match import HypothesisMatch, MatchResult
from model.diagnosis.signatures import HYPOTHESES
from model.errors import ParameterError

__all__ = ["INTERVAL_PROBABILITY", "SizeEstimate", "combine_with_entry_exit", "estimate_size"]

INTERVAL_PROBABILITY = 0.8
# Posterior entropy above this share of the maximum (uniform) counts as "prior".
_UNINFORMATIVE_ENTROPY_SHARE = 0.9


@dataclass(frozen=True)
class SizeEstimate:
    """Estimated defect length with its interval.

    Attributes
    ----------
    hypothesis : str
        The defect type the size refers to.
    size_mm : float
        Posterior median of the defect length along the rolling direction, mm.
    interval_mm : tuple of float
        Central 80 % posterior interval ``(low, high)``, mm.
    informative : bool
        False when the posterior is close to the prior (entropy > 90 % of uniform).
    note : str
        What the estimate rests on, for the diagnosis record.
    """

    hypothesis: str
    size_mm: float
    interval_mm: tuple[float, float]
    informative: bool
    note: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "hypothesis": self.hypothesis,
            "size_mm": self.size_mm,
            "interval_mm": list(self.interval_mm),
            "informative": self.informative,
            "note": self.note,
        }


def _quantile(sizes_mm: tuple[float, ...], posterior: np.ndarray, q: float) -> float:
    """Quantile q of the posterior, its CDF linear in ln(size) between grid points.

    The CDF at grid point i is the mass below it plus half its own (midpoint rule),
    0 at the smallest and 1 at the largest size: a posterior on one size has its
    median exactly there, and the grid ends bound the estimate.
    """
    ln = np.log(np.asarray(sizes_mm, dtype=float))
    cdf = np.cumsum(posterior) - 0.5 * posterior
    nodes = np.concatenate([[ln[0]], ln, [ln[-1]]])
    values = np.concatenate([[0.0], cdf, [1.0]])
    return float(np.exp(np.interp(q, values, nodes)))


def estimate_size(
    match: MatchResult | HypothesisMatch,
    *,
    hypothesis: str | None = None,
    probability: float = INTERVAL_PROBABILITY,
) -> SizeEstimate:
    """Defect size and central interval from a signature match.

    Parameters
    ----------
    match : MatchResult or HypothesisMatch
        Output of :func:`model.diagnosis.match.score_signatures` (then ``hypothesis``
        is required) or one of its entries.
    hypothesis : {"outer", "inner", "ball"}, optional
        Which hypothesis' posterior to use (the verdict).
    probability : float, default 0.8
        Posterior mass of the interval, in (0, 1).

    Returns
    -------
    SizeEstimate
        Median size (mm), the central interval (mm) and a note.

    Raises
    ------
    ParameterError
        For an unknown hypothesis, a hypothesis missing from ``match``, or a
        probability outside (0, 1).

    Notes
    -----
    The interval is ``[Q((1 - p) / 2), Q((1 + p) / 2)]`` of the posterior, whose CDF
    is linear in ln(size) between grid points.
    """
    if isinstance(probability, bool) or not isinstance(probability, int | float):
        raise ParameterError(f"probability must be a number in (0, 1), got {probability!r}")
    if not 0.0 < float(probability) < 1.0:
        raise ParameterError(f"probability must be in (0, 1), got {probability!r}")
    if isinstance(match, MatchResult):
        if hypothesis is None:
            raise ParameterError("hypothesis must be given with a MatchResult, got None")
        if hypothesis not in HYPOTHESES:
            raise ParameterError(f"hypothesis must be one of {HYPOTHESES}, got {hypothesis!r}")
        if hypothesis not in match.matches:
            raise ParameterError(
                f"hypothesis {hypothesis!r} is not in the match (have {sorted(match.matches)})"
            )
        entry = match.matches[hypothesis]
    elif isinstance(match, HypothesisMatch):
        if hypothesis is not None and hypothesis != match.hypothesis:
            raise ParameterError(
                f"hypothesis must be {match.hypothesis!r} for this match, got {hypothesis!r}"
            )
        entry = match
    else:
        raise ParameterError(f"match must be a MatchResult, got {type(match).__name__}")
    if len(entry.sizes_mm) < 2:
        raise ParameterError(f"match holds too few sizes to estimate from: {entry.sizes_mm!r}")

    posterior = np.asarray(entry.posterior, dtype=float)
    posterior = posterior / posterior.sum()
    tail = 0.5 * (1.0 - float(probability))
    median = _quantile(entry.sizes_mm, posterior, 0.5)
    low = _quantile(entry.sizes_mm, posterior, tail)
    high = _quantile(entry.sizes_mm, posterior, 1.0 - tail)
    nz = posterior[posterior > 0]
    entropy = float(-np.sum(nz * np.log(nz)))
    informative = entropy < _UNINFORMATIVE_ENTROPY_SHARE * math.log(posterior.size)
    return SizeEstimate(
        hypothesis=entry.hypothesis,
        size_mm=median,
        interval_mm=(low, high),
        informative=informative,
        note=_note(entry, informative),
    )


def combine_with_entry_exit(signature: SizeEstimate, entry_exit: EntryExitEstimate) -> SizeEstimate:
    """The entry-to-exit size where it was detected, else the signature size.

    Parameters
    ----------
    signature : SizeEstimate
        From :func:`estimate_size`.
    entry_exit : EntryExitEstimate
        From :func:`model.diagnosis.entry_exit.estimate_entry_exit` on the same record.

    Returns
    -------
    SizeEstimate
        ``entry_exit``'s size and interval (mm) when its entry event is
        significant and resolved, otherwise ``signature``'s; the note says which
        and why.

    Raises
    ------
    ParameterError
        If either argument is of the wrong type.

    Notes
    -----
    The entry-to-exit time measures the length directly (``L = 2 v_rel dt``);
    the signature posterior only through the harmonic pattern, which is
    uninformative below ~1.5 mm. No weighting between the two is fitted.
    """
    if not isinstance(signature, SizeEstimate):
        raise ParameterError(f"signature must be a SizeEstimate, got {type(signature).__name__}")
    if not isinstance(entry_exit, EntryExitEstimate):
        raise ParameterError(
            f"entry_exit must be an EntryExitEstimate, got {type(entry_exit).__name__}"
        )
    if entry_exit.detected and math.isfinite(entry_exit.size_mm):
        return SizeEstimate(
            hypothesis=signature.hypothesis,
            size_mm=entry_exit.size_mm,
            interval_mm=entry_exit.interval_mm,
            informative=True,
            note=f"Entry-to-exit: {entry_exit.note}; the signature estimate "
            f"({signature.size_mm:.2f} mm) is not used.",
        )
    return SizeEstimate(
        hypothesis=signature.hypothesis,
        size_mm=signature.size_mm,
        interval_mm=signature.interval_mm,
        informative=signature.informative,
        note=f"{signature.note} Entry-to-exit not used: {entry_exit.note}.",
    )


def _note(entry: HypothesisMatch, informative: bool) -> str:
    basis = {
        "inner": "inner-race sideband/carrier ratios at k BPFI +/- f_r and harmonic roll-off",
        "outer": "harmonic roll-off at k BPFO (no load-zone modulation for a fixed defect)",
        "ball": "harmonic roll-off at k 2BSF and sidebands at +/- FTF",
    }[entry.hypothesis]
    load = (
        f"best-matching load {entry.best_load_n:.0f} N"
        if entry.best_load_n is not None
        else "no comparable lines"
    )
    strength = (
        "the pattern constrains the size"
        if informative
        else "the pattern barely constrains the size: the interval is close to the prior"
    )
    return (
        f"Hertzian-simulator signatures (finite ball, 0.3 mm deep dip) over "
        f"{entry.sizes_mm[0]:g}-{entry.sizes_mm[-1]:g} mm, log-uniform prior; rests on {basis} "
        f"from {entry.n_residuals} compared values; {load}; {strength}."
    )
