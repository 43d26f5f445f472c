"""``diagnose``: one record in, one ``Diagnosis`` out.

Pipeline
--------
1. Speed: ``refine_speed`` on the raw record's FFT (nominal flagged as
   fallback); the slip search range is 2 % plus twice the relative speed
   uncertainty, at most 5 %.
2. Kinematics: FTF, BPFO, BPFI, BSF at the refined speed (``model.bearing``).
3. Cepstral pre-whitening (the raw record was tried as a second view and
   dropped: beats between its discrete lines look like envelope lines), then
   every band of the 1/3-binary tree is searched
   for three combs (``select_bands``): outer = BPFO harmonics; inner = BPFI
   harmonics with +/- f_r sidebands; ball = 2 x BSF harmonics with +/- FTF
   sidebands. Each family keeps its most significant band.
4. Decision on the families' false-alarm probabilities (corrected for the
   search over slip, bands and families):

   * a family counts only if its evidence does not rest on one line: with its
     strongest line removed it must still be significant at ``ROBUST_P``;
     lines on a shaft harmonic never count (``search_family``);
   * a ball comb must rest on lines of its own: recomputed without the terms
     that fall on a fitted race comb's terms (``_race_comb_explaining_ball``), it
     must stay significant, or it counts as weak;
   * none significant -> ``healthy``, unless a family failed only the
     one-line check or the record holds fewer than
     ``MIN_REVOLUTIONS_HEALTHY`` revolutions -> ``no_call`` (weak evidence);
   * one family, or one family ahead of the next significant one by
     ``MARGIN_DECADES`` -> that family; otherwise ``no_call`` (contradictory),
     unless model matching separates the two (score ratio >= ``MATCH_RATIO``).
5. Model matching (``model_matching=True``): the simulated signature library
   for this bearing, speed and load (``signatures``), a match score per
   hypothesis (``match.score_signatures``). Matching only breaks ties between
   significant families; it never turns a healthy record faulty.
6. Size (outer, inner, ball verdicts, with or without model matching): the
   entry-to-exit delay on the verdict's band over the record's first passes
   (``sizing.estimate_size``), or "smaller than X" below the record's resolution.

Confidence
----------
``(1 - p_win) * (1 - 10^-(s_win - s_next))`` with ``s = -log10 p``: the
probability that the winning family is not a false alarm, times the
likelihood-ratio style margin over the runner-up. For ``healthy``,
``1 - 10^-(s_threshold - s_max)``: how far the strongest family is below the
threshold. A monotone mapping of the detection statistics, checked on
synthetic records only (not calibrated on real data).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from model.bearing import fault_frequencies
from model.diagnosis.entry_exit import sizing_span_s
from model.diagnosis.result import ALGORITHM_VERSION, Diagnosis, EvidenceLine
from model.errors import ParameterError
from model.signal._filterbank import whitened_spectrum
from model.signal._validate import positive
from model.signal.bandselect import BandScan, FamilySpec, record_blocks, scan_spectrum
from model.signal.evidence import (
    DEFAULT_SLIP_TOLERANCE,
    FALSE_ALARM_PROBABILITY,
    ROBUST_P,
    FamilyEvidence,
    log10_p_at,
    robust_log10_p,
)
from model.signal.source import BlockSource, RecordSource, prepended
from model.signal.speed import SpeedEstimate, refine_from_spectrum

# Decades of false-alarm probability by which the winner must lead a second
# significant family (a likelihood ratio of 10, "substantial" on Jeffreys' scale).
MARGIN_DECADES = 1.0
# A family that fails that check is reported just below the threshold.
_BELOW = 1e-6
# Match-score ratio that lets model matching settle a contradictory case.
MATCH_RATIO = 2.0
# Harmonics per comb. The unmodulated outer-race comb takes up to 6 (the
# harmonics the signature library predicts, ``signatures.N_HARMONICS``) where
# the band reaches them: its impacts are nearly periodic, so its energy spreads
# over many harmonics, and on simulated impulse trains 15-19 dB below the noise
# 6 harmonics detect several times more records than 3 with no false alarm on
# noise with shaft and carrier lines. The inner and ball combs keep the first
# three (Randall & Antoni 2011) with +/- 1 sideband each: beyond the third
# harmonic their terms cover the spectrum at f_r or FTF spacing, and a comb
# that dense matches any line pattern. Every band holds the first three
# harmonics of each comb (``bandselect.BAND_HARMONICS``): about 17 f_r, within
# a 750 Hz band of a 12 kHz record at 1800 rpm.
N_HARMONICS_OUTER = 6
N_HARMONICS_MODULATED = 3
# Relative slip search range widens by the speed uncertainty, up to the top of
# the slip range seen in practice (~5 %, Patil et al. 2010); wider, the combs
# of different families start to overlap.
MAX_TOLERANCE = 0.05
# Fewer shaft revolutions than this cannot support a healthy verdict: the SES
# averages (8 revolutions each at least) would be too few to trust the floor.
MIN_REVOLUTIONS_HEALTHY = 20.0
# A nominal speed may be off by up to 10 % of the true one: the truth then lies
# within nominal / 1.1 .. nominal / 0.9, i.e. -9.1 % .. +11.1 %; the shaft-line
# search spans +/- 12 % so that a line at the edge still has its neighbourhood.
SPEED_SEARCH_FRACTION = 0.12
# Longer records are analysed in equal blocks of at most this many samples
# (10.9 s at 48 kHz, 43.7 s at 12 kHz), the envelope spectra of the blocks
# averaged: the memory a diagnosis holds stays that of one block (~35 MiB),
# whatever the record's length, and nothing of the record is left out.
MAX_BLOCK_SAMPLES = 2**19


def diagnose(
    samples: np.ndarray | BlockSource,
    *,
    fs_hz: float,
    geometry: Any,
    rpm: float,
    load_n: float | None = None,
    model_matching: bool = True,
    signature_store: Any = None,
) -> Diagnosis:
    """Diagnose one accelerometer record of a rolling-element bearing.

    Parameters
    ----------
    samples : ndarray, shape (n,), or BlockSource
        Acceleration on the bearing housing (any unit), n >= 256, at least
        ~20 shaft revolutions for a useful answer. A ``BlockSource``
        (``model.signal.source``) is read a block at a time: a long record
        stored in a file is never held in memory whole.
    fs_hz : float
        Sampling rate, Hz, > 0.
    geometry : BearingGeometry
        The bearing (``model.bearing``).
    rpm : float
        Nominal shaft speed, rev/min, > 0 (refined from the signal, +/- 10 %).
    load_n : float, optional
        Radial load, N, > 0; unknown when None (signatures marginalise over it).
    model_matching : bool
        Use the simulated signature library (match scores, size).
    signature_store : SignatureStore, optional
        Persistent store behind the in-memory signature cache (the service keeps
        libraries in SQL so they survive restarts); see ``model.diagnosis.signatures``.

    Returns
    -------
    Diagnosis
    """
    fs = positive("fs_hz", fs_hz)
    x = RecordSource("samples", samples, min_length=256)
    nominal_hz = positive("rpm", rpm) / 60.0
    if load_n is not None:
        positive("load_n", load_n)
    for attr in ("n_balls", "ball_diameter_m", "pitch_diameter_m"):
        if not hasattr(geometry, attr):
            raise ParameterError(f"geometry must be a BearingGeometry, got {geometry!r}")
    if not isinstance(model_matching, bool):
        raise ParameterError(f"model_matching must be a bool, got {model_matching!r}")

    notes: list[str] = []
    # The sizing's span at the slowest fault rate the speed search allows, kept as the
    # first block is read (a block source is read once).
    nominal_ff = fault_frequencies(geometry, shaft_speed_hz=nominal_hz)
    slowest = min(nominal_ff.bpfo_hz, nominal_ff.bpfi_hz, 2.0 * nominal_ff.bsf_hz)
    x.keep_head(math.ceil(sizing_span_s(slowest / (1.0 + SPEED_SEARCH_FRACTION)) * fs))
    n_blocks, raws = record_blocks(
        x, fs_hz=fs, shaft_speed_hz=nominal_hz, max_samples=MAX_BLOCK_SAMPLES
    )
    raw = next(raws)
    if n_blocks > 1:
        notes.append(
            f"long record analysed in {n_blocks} blocks of {raw.n_samples / fs:.1f} s, "
            "their envelope spectra averaged"
        )
    # The first block's spectrum resolves the shaft lines well enough (>= 5 s).
    speed = refine_from_spectrum(raw, nominal_hz=nominal_hz, search_fraction=SPEED_SEARCH_FRACTION)
    if not speed.refined:
        notes.append("no shaft-rate line found: nominal speed used")
    fr = speed.shaft_speed_hz
    ff = fault_frequencies(geometry, shaft_speed_hz=fr)
    tol = min(DEFAULT_SLIP_TOLERANCE + 2.0 * speed.uncertainty_hz / fr, MAX_TOLERANCE)
    specs = (
        FamilySpec("outer", ff.bpfo_hz, 0.0, N_HARMONICS_OUTER, 0),
        FamilySpec("inner", ff.bpfi_hz, fr, N_HARMONICS_MODULATED, 1),
        FamilySpec("ball", 2.0 * ff.bsf_hz, ff.ftf_hz, N_HARMONICS_MODULATED, 1),
    )
    # Only the whitened record: the raw one's discrete machine lines beat with
    # each other into envelope lines the noise law does not know (checked: the
    # raw view raised false alarms on healthy records).
    whitened = map(whitened_spectrum, prepended(raw, raws))
    del raw  # freed once the scan has moved past the first block
    scans = {
        "whitened": scan_spectrum(
            whitened,
            families=specs,
            shaft_speed_hz=fr,
            slip_tolerance=tol,
            duration_s=x.n_samples / fs,
        )
    }
    evidence, view_of = _best_per_family(scans)
    # Bonferroni over the families (and views) as well.
    n_searches = len(specs) * len(scans)
    sig = {f: _significance(ev, n_searches) for f, ev in evidence.items()}
    scan = scans["whitened"]
    explaining = _race_comb_explaining_ball(sig, evidence, n_searches, scan.segment_s)
    if explaining is not None:
        sig["ball"] = -math.log10(FALSE_ALARM_PROBABILITY) - _BELOW
        notes.append(f"ball: significant only through lines of the {explaining} race comb")
    matches = _match(evidence, geometry, fr, load_n, signature_store) if model_matching else None
    verdict, conf = _decide(sig, matches, notes, explained=explaining is not None)
    n_revs = x.n_samples / fs * fr
    if verdict == "healthy" and n_revs < MIN_REVOLUTIONS_HEALTHY:
        # Absence of evidence in a few revolutions is no evidence of health.
        notes.append(f"record holds {n_revs:.1f} revolutions: too short for a healthy verdict")
        verdict, conf = "no_call", 0.5
    if verdict in evidence:
        notes.append(f"{verdict} evidence from the {view_of[verdict]} record")
    size = _size(x, fs, verdict, evidence, geometry, speed)
    return _assemble(
        verdict, conf, speed, ff, scan, evidence, sig, matches, model_matching, notes, size
    )


def _size(
    x: RecordSource,
    fs: float,
    verdict: str,
    found: dict[str, FamilyEvidence],
    geometry: Any,
    speed: SpeedEstimate,
) -> Any:
    """Entry/exit size of the verdict's defect on its band (``sizing.estimate_size``),
    from the first ``sizing_span_s`` of the record (enough passes, a short FFT)."""
    if verdict not in ("outer", "inner", "ball") or verdict not in found:
        return None
    from model.diagnosis.sizing import estimate_size
    from model.signal._filterbank import record_spectrum

    ev = found[verdict]
    n = min(x.n_samples, math.ceil(sizing_span_s(ev.found_fault_hz) * fs))
    return estimate_size(
        record_spectrum(x.head(n), fs),
        hypothesis=verdict,
        band_hz=ev.band_hz,
        fault_hz=ev.found_fault_hz,
        geometry=geometry,
        shaft_speed_hz=speed.shaft_speed_hz,
        speed_uncertainty_hz=speed.uncertainty_hz,
    )


def _best_per_family(
    scans: dict[str, BandScan],
) -> tuple[dict[str, FamilyEvidence], dict[str, str]]:
    best: dict[str, FamilyEvidence] = {}
    view_of: dict[str, str] = {}
    for view, scan in scans.items():
        for fam, ev in scan.evidence.items():
            cur = best.get(fam)
            if cur is None or (ev.log10_p, -ev.statistic) < (cur.log10_p, -cur.statistic):
                best[fam] = ev
                view_of[fam] = view
    return best, view_of


def _significance(ev: FamilyEvidence, n_searches: int) -> float:
    """-log10 of the family's false-alarm probability over all searches.

    Capped just below the threshold unless the evidence survives losing its
    strongest line (``robust_log10_p`` at ``ROBUST_P``): one line is no call.
    """
    s = max(-(ev.log10_p + math.log10(n_searches)), 0.0)
    threshold = -math.log10(FALSE_ALARM_PROBABILITY)
    if s >= threshold and -(robust_log10_p(ev) + math.log10(n_searches)) < -math.log10(ROBUST_P):
        return threshold - _BELOW
    return s


def _race_comb_explaining_ball(
    sig: dict[str, float],
    evidence: dict[str, FamilyEvidence],
    n_searches: int,
    segment_s: float,
) -> str | None:
    """The race family whose fitted comb holds the lines a significant ball comb rests on.

    The ball comb (2 x BSF harmonics with +/- FTF sidebands) is dense, and a race
    fault's lines (k BPFO, k BPFI +/- f_r) can fall on its terms: on a ZA-2115 an
    inner-race fault's BPFI - f_r, BPFI and 2 BPFI - f_r sit within a bin of
    2 x BSF - FTF, 2 x BSF + FTF and 4 x BSF. A ball call must rest on lines of its
    own: the ball statistic is recomputed with every term within one SES bin of a
    term of a race comb that stands out itself (``log10_p <= log10 ROBUST_P``)
    counted at its noise mean, under the same search correction. ``None`` when the
    ball comb stays significant (or is not significant to begin with).
    """
    threshold = -math.log10(FALSE_ALARM_PROBABILITY)
    ball = evidence.get("ball")
    if ball is None or sig.get("ball", 0.0) < threshold or not ball.term_hz:
        return None
    f = np.asarray(ball.term_hz)
    ratios = np.asarray(ball.term_ratios)
    explained = np.zeros(f.size, dtype=bool)
    by: dict[str, int] = {}
    for family in ("outer", "inner"):
        race = evidence.get(family)
        if race is None or not race.term_hz or race.log10_p > math.log10(ROBUST_P):
            continue
        near = np.min(np.abs(f[:, None] - np.asarray(race.term_hz)[None, :]), axis=1)
        hit = near <= 1.0 / segment_s
        by[family] = int((hit & ~explained).sum())
        explained |= hit
    if not explained.any():
        return None
    log10_p = log10_p_at(ball, float(np.where(explained, 1.0, ratios).sum()))
    if -(log10_p + math.log10(n_searches)) >= threshold:
        return None
    return max(by, key=lambda k: by[k])


def _decide(
    sig: dict[str, float], matches: Any, notes: list[str], *, explained: bool = False
) -> tuple[str, float]:
    """Verdict and confidence; ``explained``: ball is weak through a race comb's lines."""
    threshold = -math.log10(FALSE_ALARM_PROBABILITY)
    ranked = sorted(sig.items(), key=lambda kv: kv[1], reverse=True)
    (best, s1), (second, s2) = ranked[0], ranked[1]
    if s1 < threshold:
        weak = [f for f, v in sig.items() if v == threshold - _BELOW]
        one_line = [f for f in weak if not (explained and f == "ball")]
        if one_line:
            notes.append(f"{', '.join(one_line)}: significant only through one line")
        if weak:
            return "no_call", 0.5
        return "healthy", 1.0 - 10.0 ** (-(threshold - s1))
    p_win = 10.0 ** (-s1)
    if s2 >= threshold and s1 - s2 < MARGIN_DECADES:
        if matches is not None:
            sc = matches.scores
            a, b = sc.get(best, 0.0), sc.get(second, 0.0)
            if max(a, b) > 0 and max(a, b) >= MATCH_RATIO * min(a, b):
                win = best if a >= b else second
                notes.append(f"{best} and {second} both present; signature match chose {win}")
                return win, (1.0 - p_win) * (1.0 - min(a, b) / max(a, b))
        notes.append(f"contradictory evidence: {best} and {second} both significant")
        return "no_call", 1.0 - 10.0 ** (-(s1 - s2))
    return best, (1.0 - p_win) * (1.0 - 10.0 ** (-(s1 - max(s2, 0.0))))


def _match(
    evidence: dict[str, FamilyEvidence],
    geometry: Any,
    fr: float,
    load_n: float | None,
    store: Any,
) -> Any:
    from model.diagnosis.match import score_signatures
    from model.diagnosis.signatures import build_signature_library

    library = build_signature_library(geometry, shaft_speed_hz=fr, load_n=load_n, store=store)
    return score_signatures(evidence, library)


def _assemble(
    verdict: str,
    conf: float,
    speed: SpeedEstimate,
    ff: Any,
    scan: BandScan,
    found: dict[str, FamilyEvidence],
    sig: dict[str, float],
    matches: Any,
    model_matching: bool,
    notes: list[str],
    size: Any = None,
) -> Diagnosis:
    threshold = -math.log10(FALSE_ALARM_PROBABILITY)
    evidence = tuple(
        EvidenceLine(ev.family, h.harmonic, h.expected_hz, h.found_hz, h.snr_db)
        for ev in found.values()
        if sig[ev.family] >= threshold
        for h in ev.harmonics
        if not h.coincident
    )
    if verdict in found:
        band = found[verdict].band_hz
    else:
        band = scan.kurtogram.best_band_hz
    match_scores: dict[str, float] = {}
    if matches is not None:
        match_scores = dict(matches.scores)
        match_scores["healthy"] = float(np.prod([1.0 - v for v in matches.scores.values()]))
    elif model_matching is False:
        notes.append("model matching off: no signature scores")
    return Diagnosis(
        verdict=verdict,
        confidence=float(np.clip(conf, 0.0, 1.0)),
        shaft_speed_hz=speed.shaft_speed_hz,
        band_hz=(float(band[0]), float(band[1])),
        fault_frequencies_hz={
            "ftf_hz": ff.ftf_hz,
            "bpfo_hz": ff.bpfo_hz,
            "bpfi_hz": ff.bpfi_hz,
            "bsf_hz": ff.bsf_hz,
        },
        evidence=evidence,
        signature_match=match_scores,
        size_mm=None if size is None else size.size_mm,
        size_interval_mm=None if size is None else size.interval_mm,
        size_resolution_mm=None if size is None else size.resolution_mm,
        size_below_resolution=False if size is None else size.below_resolution,
        algorithm_version=ALGORITHM_VERSION,
        shaft_speed_uncertainty_hz=speed.uncertainty_hz,
        speed_refined=speed.refined,
        significance={k: float(v) for k, v in sig.items()},
        size_basis="" if size is None else size.basis,
        model_matching=model_matching,
        notes=tuple(notes),
    )
