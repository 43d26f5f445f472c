"""Score fault hypotheses by how well measured evidence matches simulated signatures.

Measured: one :class:`model.signal.evidence.FamilyEvidence` per family. Predicted: a
:class:`model.diagnosis.signatures.SignatureLibrary`. Per hypothesis h and signature s
(size, load), SES line amplitudes (square roots of the powers, floor subtracted) are
compared in natural logs, as the signature is a pattern of amplitude ratios:

* harmonics: ``ln a_k = c + ln A_k(s) + ln(1 - k f / B) + ln H(k f; f_c)``, with a free
  offset c (the transfer gain), the known shaping of a burst's squared envelope by a
  band of width B, and ``H = 1 / sqrt(1 + (f / f_c)^2)`` the squared envelope of a
  decaying structural ring, f_c profiled over ``CORNER_ORDERS`` x f_fault;
* sidebands (inner, ball): ``ln(b_k / a_k) = ln(B_k(s) / A_k(s))`` where the carrier
  is detected, the prediction floored at ``SIDEBAND_RATIO_FLOOR`` (the machine's own
  shaft-rate modulation);
* lines not detected are upper bounds; lines on a shaft harmonic are not used;
  detected lines of the other families that h's comb does not explain count against
  h as residuals against "absent".

Residuals are divided by ``sqrt(sigma_model^2 + sigma_meas^2)`` (``MODEL_TOLERANCE_DB``;
the chi-square spread of the averaged SES) and enter a Huber loss, so that one stray
machine line cannot dominate. ``fit = exp(-loss_min / (2 n))`` over n residuals,
``presence`` maps the family's false-alarm probability to 0-1 (0.5 at
``PRESENCE_LOG10_P``), ``score = presence * fit``; each match also carries the posterior
over the size grid (loads and corners marginalised).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from model._lean import chi2_ppf
from model.diagnosis.signatures.library import (
    HYPOTHESES,
    REL_FLOOR,
    Signature,
    SignatureLibrary,
)
from model.errors import ParameterError

__all__ = [
    "CORNER_ORDERS",
    "MODEL_TOLERANCE_DB",
    "SIDEBAND_RATIO_FLOOR",
    "SIDEBAND_TOLERANCE_DB",
    "HypothesisMatch",
    "MatchResult",
    "score_signatures",
]

# Tolerance between simulated and measured amplitude ratios, dB (one sigma). A
# rigid-rotor model against a real housing: a factor of ~1.6 either way.
MODEL_TOLERANCE_DB = 4.0
# Structural corner of the squared-envelope decay, in multiples of the fault
# frequency; inf = no decay. Housing rings of 0.2-5 ms at ~100-200 Hz fault rates.
CORNER_ORDERS = (0.5, 1.0, 2.0, 4.0, 8.0, math.inf)
# Sideband / carrier tolerance, dB (one sigma): besides the model error, the path from
# a rotating inner-race defect to a fixed sensor changes over a turn, and the sensor
# need not sit where the load is.
SIDEBAND_TOLERANCE_DB = 6.0
# Shaft-rate modulation the model lacks: real machines show sidebands of at least
# ~-20 dB relative to the carrier from unbalance and runout alone.
SIDEBAND_RATIO_FLOOR = 0.1
# A line is "detected" when its power ratio exceeds this noise quantile.
DETECTION_QUANTILE = 0.99
# Huber loss: quadratic up to this many sigma, linear beyond.
HUBER_SIGMA = 2.0
# A line "is on" a comb within 0.5 % of its frequency (the combs are fitted
# independently, each with its own slip) plus one bin of the coarsest averaged SES
# of the evidence search (segments of 8 shaft turns: f_r / 8), since a line of one
# family is read at the nearest bin of the other family's comb, on the skirt of the
# true line.
EXPLAIN_REL_TOL = 0.005
EXPLAIN_SEGMENT_REVOLUTIONS = 8.0
# Presence: logistic in log10 p, centred on the family false-alarm level.
PRESENCE_LOG10_P = -3.0
PRESENCE_WIDTH = 0.5

_DB_TO_LN = math.log(10.0) / 20.0


@dataclass(frozen=True)
class HypothesisMatch:
    """How one hypothesis matches the evidence.

    Attributes
    ----------
    hypothesis : str
    score : float
        ``presence * fit``, in [0, 1].
    fit : float
        Pattern agreement alone, in [0, 1] (0 when no line can be compared).
    presence : float
        Detection strength of the family, in [0, 1].
    n_residuals : int
        Residuals compared (harmonics plus sideband ratios).
    best_size_mm : float or None
        Size of the best-matching signature, mm.
    best_load_n : float or None
        Load of the best-matching signature, N.
    sizes_mm : tuple of float
        Size grid, mm.
    posterior : tuple of float
        Posterior probability of each size (sums to 1; uniform without evidence).
    """

    hypothesis: str
    score: float
    fit: float
    presence: float
    n_residuals: int
    best_size_mm: float | None
    best_load_n: float | None
    sizes_mm: tuple[float, ...]
    posterior: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {
            "hypothesis": self.hypothesis,
            "score": self.score,
            "fit": self.fit,
            "presence": self.presence,
            "n_residuals": self.n_residuals,
            "best_size_mm": self.best_size_mm,
            "best_load_n": self.best_load_n,
            "sizes_mm": list(self.sizes_mm),
            "posterior": list(self.posterior),
        }


@dataclass(frozen=True)
class MatchResult:
    """Scores of every hypothesis of a library against one record's evidence."""

    matches: Mapping[str, HypothesisMatch]

    @property
    def scores(self) -> dict[str, float]:
        """``{hypothesis: score in 0-1}``."""
        return {h: m.score for h, m in self.matches.items()}

    @property
    def best_sizes_mm(self) -> dict[str, float | None]:
        """``{hypothesis: size of the best-matching signature, mm}``."""
        return {h: m.best_size_mm for h, m in self.matches.items()}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {h: m.to_dict() for h, m in self.matches.items()}


@dataclass(frozen=True)
class _Measured:
    """One family's evidence reduced to log amplitudes, as arrays over k."""

    k: np.ndarray  # (K,) harmonic numbers used
    ln_amp: np.ndarray  # (K,) ln amplitude (detected) or ln upper bound
    detected: np.ndarray  # (K,) bool
    sigma: np.ndarray  # (K,) measurement sigma of ln amplitude
    sb_k_index: np.ndarray  # (J,) index into k of harmonics with a sideband ratio
    ln_sb_ratio: np.ndarray  # (J,) ln(sideband / carrier) or ln upper bound
    sb_detected: np.ndarray  # (J,) bool
    sb_sigma: np.ndarray  # (J,)


def _line_amplitude(power: float, snr_db: float, threshold: float, dof: float) -> tuple:
    """(ln amplitude or its upper bound, detected, sigma of ln amplitude)."""
    ratio = 10.0 ** (snr_db / 10.0)
    floor = power / ratio if ratio > 0 else power
    if ratio > threshold:
        signal_power = floor * (ratio - 1.0)
        # Spread of an averaged SES bin: var(P)/P^2 ~ 2/dof; halved for amplitude.
        sigma = 0.5 * math.sqrt(2.0 / dof) * ratio / (ratio - 1.0)
        return 0.5 * math.log(signal_power), True, sigma
    return 0.5 * math.log(max(floor * (threshold - 1.0), 1e-300)), False, 0.0


@functools.lru_cache(maxsize=256)
def _threshold(dof: float) -> float:
    """Normalised power above which a line counts as detected (``DETECTION_QUANTILE``)."""
    return chi2_ppf(DETECTION_QUANTILE, dof) / dof


def _measure(evidence: Any) -> _Measured:
    dof = float(getattr(evidence, "dof", 2.0) or 2.0)
    threshold = _threshold(dof)
    ks, ln_amp, det, sig = [], [], [], []
    sb_idx, sb_ln, sb_det, sb_sig = [], [], [], []
    for line in evidence.harmonics:
        if line.coincident or not (math.isfinite(line.amplitude) and line.amplitude > 0):
            continue
        value, found, sigma = _line_amplitude(line.amplitude, line.snr_db, threshold, dof)
        ks.append(int(line.harmonic))
        ln_amp.append(value)
        det.append(found)
        sig.append(sigma)
        first = [s for s in line.sidebands if abs(s.order) == 1]
        if found and first:
            sides = [
                _line_amplitude(s.amplitude, s.snr_db, threshold, dof)
                for s in first
                if math.isfinite(s.amplitude) and s.amplitude > 0
            ]
            if not sides:
                continue
            # Mean sideband amplitude over the detected ones; if none is detected,
            # the mean of the bounds is an upper bound.
            found_sides = [s for s in sides if s[1]]
            use = found_sides or sides
            mean_amp = float(np.mean([math.exp(s[0]) for s in use]))
            sb_idx.append(len(ks) - 1)
            sb_ln.append(math.log(mean_amp) - value)
            sb_det.append(bool(found_sides))
            sb_sig.append(
                math.hypot(sigma, float(np.mean([s[2] for s in found_sides])))
                if found_sides
                else 0.0
            )
    return _Measured(
        k=np.asarray(ks, dtype=int),
        ln_amp=np.asarray(ln_amp, dtype=float),
        detected=np.asarray(det, dtype=bool),
        sigma=np.asarray(sig, dtype=float),
        sb_k_index=np.asarray(sb_idx, dtype=int),
        ln_sb_ratio=np.asarray(sb_ln, dtype=float),
        sb_detected=np.asarray(sb_det, dtype=bool),
        sb_sigma=np.asarray(sb_sig, dtype=float),
    )


def _huber(z: np.ndarray) -> np.ndarray:
    a = np.abs(z)
    return np.where(a <= HUBER_SIGMA, a * a, 2.0 * HUBER_SIGMA * a - HUBER_SIGMA**2)


def _corner_gains(k: np.ndarray) -> np.ndarray:
    """``ln H(k f; f_c)`` for every corner of ``CORNER_ORDERS``, shape (n_corners, k.size)."""
    return np.array(
        [
            np.zeros(k.size) if math.isinf(corner) else -0.5 * np.log1p((k / corner) ** 2)
            for corner in CORNER_ORDERS
        ]
    )


def _signature_losses(
    signatures: Sequence[Signature], meas: _Measured, fault_hz: float, band_width_hz: float
) -> list[tuple[float, int]]:
    """For each signature: the smallest loss over the nuisances (offset, corner) and the
    number of residuals. Signatures of one harmonic count are scored in one array pass."""
    out: list[tuple[float, int]] = [(math.inf, 0)] * len(signatures)
    groups: dict[int, list[int]] = {}
    for i, sig in enumerate(signatures):
        groups.setdefault(len(sig.harmonics), []).append(i)
    for n_sig, members in groups.items():
        group = [signatures[i] for i in members]
        for i, result in zip(
            members, _group_losses(group, n_sig, meas, fault_hz, band_width_hz), strict=True
        ):
            out[i] = result
    return out


def _group_losses(
    group: Sequence[Signature], n_sig: int, meas: _Measured, fault_hz: float, band_width_hz: float
) -> list[tuple[float, int]]:
    use = meas.k <= n_sig
    k = meas.k[use]
    if k.size == 0 or not np.any(meas.detected[use]):
        return [(math.inf, 0)] * len(group)
    model_sigma = MODEL_TOLERANCE_DB * _DB_TO_LN
    # rows: signatures; then (signature, corner, harmonic)
    ln_a = np.log(np.array([sig.harmonics for sig in group], dtype=float))[:, k - 1]
    det = meas.detected[use]
    y = meas.ln_amp[use]
    sigma = np.hypot(model_sigma, meas.sigma[use])
    # The demodulation band of width B shapes the squared envelope of a short burst
    # as a triangle, 1 - f / B: known, so it is part of the prediction.
    if fault_hz > 0.0 and band_width_hz > 0.0:
        ln_a = ln_a + np.log(np.maximum(1.0 - k * fault_hz / band_width_hz, REL_FLOOR))
    # Every corner at once.
    pred = ln_a[:, None, :] + _corner_gains(k)[None, :, :]
    w = 1.0 / sigma[det] ** 2
    offset = np.sum(w * (y[det] - pred[:, :, det]), axis=2) / np.sum(w)
    z = (y - pred - offset[:, :, None]) / sigma
    # Undetected lines: only a prediction above the bound costs.
    z = np.where(det, z, np.minimum(z, 0.0))
    best = np.sum(_huber(z), axis=2).min(axis=1)
    n = int(k.size)
    # Sidebands: no nuisance, compared where the carrier was detected.
    if meas.sb_k_index.size:
        ratios = np.maximum(
            np.array([sig.sideband_ratios() for sig in group]), SIDEBAND_RATIO_FLOOR
        )
        sb_k = meas.k[meas.sb_k_index]
        keep = sb_k <= n_sig
        pred_sb = np.log(ratios[:, sb_k[keep] - 1])
        y_sb = meas.ln_sb_ratio[keep]
        s_sb = np.hypot(SIDEBAND_TOLERANCE_DB * _DB_TO_LN, meas.sb_sigma[keep])
        z_sb = (y_sb - pred_sb) / s_sb
        z_sb = np.where(meas.sb_detected[keep], z_sb, np.minimum(z_sb, 0.0))
        best = best + np.sum(_huber(z_sb), axis=1)
        n += int(np.count_nonzero(keep))
    return [(float(b), n) for b in best]


def _comb_explains(
    freq_hz: float, fault_hz: float, modulation_hz: float, shaft_speed_hz: float
) -> bool:
    """Whether ``freq_hz`` lies on ``k f_fault + m f_mod`` (|m| <= 2) within the tolerance."""
    if fault_hz <= 0.0:
        return False
    tol = EXPLAIN_REL_TOL * freq_hz + shaft_speed_hz / EXPLAIN_SEGMENT_REVOLUTIONS
    orders = (0,) if modulation_hz <= 0.0 else (0, -1, 1, -2, 2)
    for m in orders:
        k = round((freq_hz - m * modulation_hz) / fault_hz)
        if k >= 1 and abs(freq_hz - (k * fault_hz + m * modulation_hz)) <= tol:
            return True
    return False


def _unexplained_loss(
    hypothesis: str, evidence: Mapping[str, Any], shaft_speed_hz: float
) -> tuple[float, int]:
    """Loss of the detected lines of the other families that hypothesis h leaves unexplained.

    Under h the spectrum holds h's comb (harmonics, and sidebands where h is
    modulated) and noise. A detected line of another family that is neither on h's
    comb nor on a shaft harmonic contradicts h: it enters as a residual of its
    amplitude against "absent", like an undetected line predicted present.
    """
    own = evidence.get(hypothesis)
    f_h = float(getattr(own, "found_fault_hz", 0.0) or 0.0)
    mod_h = float(getattr(own, "modulation_hz", 0.0) or 0.0)
    sigma = MODEL_TOLERANCE_DB * _DB_TO_LN
    loss, n = 0.0, 0
    for family, other in evidence.items():
        if family == hypothesis or other is None:
            continue
        dof = float(getattr(other, "dof", 2.0) or 2.0)
        threshold = _threshold(dof)
        for line in other.harmonics:
            if line.coincident:
                continue
            for item in (line, *line.sidebands):
                ratio = 10.0 ** (item.snr_db / 10.0)
                if ratio <= threshold or _comb_explains(item.found_hz, f_h, mod_h, shaft_speed_hz):
                    continue
                z = 0.5 * math.log(ratio - 1.0) / sigma
                loss += float(_huber(np.array([z]))[0])
                n += 1
    return loss, n


def _presence(evidence: Any) -> float:
    log10_p = float(getattr(evidence, "log10_p", 0.0))
    if not math.isfinite(log10_p):
        log10_p = -300.0
    return float(1.0 / (1.0 + math.exp((log10_p - PRESENCE_LOG10_P) / PRESENCE_WIDTH)))


def _match_one(
    hypothesis: str, library: SignatureLibrary, all_evidence: Mapping[str, Any]
) -> HypothesisMatch:
    evidence = all_evidence.get(hypothesis)
    sizes = library.sizes_mm
    signatures = library.select(hypothesis)
    uniform = tuple(1.0 / len(sizes) for _ in sizes)
    presence = _presence(evidence) if evidence is not None else 0.0
    if evidence is None or not signatures:
        return HypothesisMatch(hypothesis, 0.0, 0.0, presence, 0, None, None, sizes, uniform)
    meas = _measure(evidence)
    fault_hz = float(getattr(evidence, "found_fault_hz", 0.0) or 0.0)
    band = getattr(evidence, "band_hz", None)
    band_width = float(band[1] - band[0]) if band is not None else 0.0
    losses = [
        (loss, n, sig)
        for (loss, n), sig in zip(
            _signature_losses(signatures, meas, fault_hz, band_width), signatures, strict=True
        )
    ]
    finite = [item for item in losses if math.isfinite(item[0])]
    if not finite:
        return HypothesisMatch(hypothesis, 0.0, 0.0, presence, 0, None, None, sizes, uniform)
    loss_min, n_min, best_sig = min(finite, key=lambda item: item[0])
    # Lines of other families that h cannot explain count against h's fit; they do
    # not depend on the size, so the size posterior is unchanged by them.
    extra_loss, n_extra = _unexplained_loss(hypothesis, all_evidence, library.shaft_speed_hz)
    fit = math.exp(-(loss_min + extra_loss) / (2.0 * max(n_min + n_extra, 1)))
    # Posterior over sizes: likelihood exp(-loss/2), loads marginalised (uniform).
    weights = np.zeros(len(sizes))
    for loss, _, sig in finite:
        weights[sizes.index(sig.size_mm)] += math.exp(-0.5 * (loss - loss_min))
    posterior = weights / weights.sum()
    return HypothesisMatch(
        hypothesis=hypothesis,
        score=float(presence * fit),
        fit=float(fit),
        presence=presence,
        n_residuals=int(n_min + n_extra),
        best_size_mm=best_sig.size_mm,
        best_load_n=best_sig.load_n,
        sizes_mm=sizes,
        posterior=tuple(float(p) for p in posterior),
    )


def score_signatures(
    evidence: Mapping[str, Any],
    library: SignatureLibrary,
) -> MatchResult:
    """Score each hypothesis of ``library`` against the measured evidence.

    Parameters
    ----------
    evidence : mapping of str to FamilyEvidence
        Measured evidence by family (``"outer"``, ``"inner"``, ``"ball"``), as returned
        by :func:`model.signal.evidence.search_family`. A missing family scores 0.
    library : SignatureLibrary
        Predicted signatures for the record's bearing, speed and load
        (:func:`model.diagnosis.signatures.build_signature_library`).

    Returns
    -------
    MatchResult
        ``.scores`` ``{hypothesis: score in 0-1}`` for every hypothesis of the library,
        ``.best_sizes_mm``, and per hypothesis the fit, presence and size posterior.

    Raises
    ------
    ParameterError
        If ``evidence`` is not a mapping of known families or ``library`` is not a
        ``SignatureLibrary``.
    """
    if not isinstance(library, SignatureLibrary):
        raise ParameterError(f"library must be a SignatureLibrary, got {type(library).__name__}")
    if not isinstance(evidence, Mapping):
        raise ParameterError(
            f"evidence must be a mapping family -> FamilyEvidence, got {evidence!r}"
        )
    for family, item in evidence.items():
        if family not in HYPOTHESES:
            raise ParameterError(f"evidence family must be one of {HYPOTHESES}, got {family!r}")
        if item is not None and not hasattr(item, "harmonics"):
            raise ParameterError(f"evidence[{family!r}] must be a FamilyEvidence, got {item!r}")
    matches = {h: _match_one(h, library, evidence) for h in library.hypotheses}
    return MatchResult(matches=matches)
