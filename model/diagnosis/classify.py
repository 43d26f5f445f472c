"""``diagnose``: one record in, one ``Diagnosis`` out.

1. Speed: refined from shaft-rate lines of the raw record (``refine_from_spectrum``);
   the slip search range widens with its uncertainty (at most ``MAX_TOLERANCE``).
2. Kinematics at that speed, then the cepstrally whitened record's 1/3-binary tree of
   bands is searched for three combs (``scan_spectrum``): BPFO harmonics; BPFI
   harmonics with +/- f_r sidebands; 2 x BSF harmonics with +/- FTF sidebands.
3. Record quality (``model.signal.quality``): a failing flag makes a ``no_call``.
4. Each family gets a ``Strength``: it counts when it is significant after the search
   correction and survives losing its strongest line, keeps its carriers, beats its
   decoy combs, rests on lines of its own (ball) and can be told from a shaft
   harmonic. None counts: ``healthy`` (``no_call`` when one was weak or could not be
   seen, or the record is too short); one, or one ahead by ``MARGIN_DECADES``: that
   family, unless the two rest on the same carriers: then the modulation decides
   (``_by_modulation``); else the simulated signatures decide (``MATCH_RATIO``) or
   ``no_call``.
5. Size of a fault from the entry-to-exit delay on its band (``sizing``).

The confidence is the probability that the verdict is right, from a logistic model
fitted on a simulated bank (``model.diagnosis.calibration``); 0 for ``no_call``.

References
----------
Randall R.B., Antoni J., "Rolling element bearing diagnostics - A tutorial", MSSP 25
(2011) 485-520.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from model._validate import instance, positive
from model.bearing import BearingGeometry, FaultFrequencies, fault_frequencies
from model.diagnosis.calibration import calibrated_confidence
from model.diagnosis.entry_exit import sizing_span_s
from model.diagnosis.match import MatchResult, score_signatures
from model.diagnosis.result import ALGORITHM_VERSION, Diagnosis, EvidenceLine
from model.diagnosis.signatures import SignatureStore, build_signature_library
from model.diagnosis.sizing import SizeEstimate, estimate_size
from model.errors import ParameterError
from model.signal._filterbank import RecordSpectrum, record_spectrum, whitened_spectrum
from model.signal.bandselect import (
    BandScan,
    FamilySpec,
    record_blocks,
    required_band_hz,
    scan_spectrum,
    segment_length_s,
)
from model.signal.evidence import (
    DEFAULT_SLIP_TOLERANCE,
    FALSE_ALARM_PROBABILITY,
    ROBUST_P,
    FamilyEvidence,
    carrier_log10_p,
    decoy_rank,
    log10_p_at,
    robust_log10_p,
    sideband_log10_p,
)
from model.signal.order_tracking import AngleResampled, angle_resampled
from model.signal.quality import (
    LOW_BAND_ENERGY_SHARE,
    QualityMonitor,
    RecordQuality,
    band_energy_share,
)
from model.signal.source import BlockSource, RecordSource, prepended
from model.signal.speed import (
    SpeedEstimate,
    block_speeds,
    block_speeds_of,
    low_rate,
    refine_from_spectrum,
    speed_range,
)

_THRESHOLD = -math.log10(FALSE_ALARM_PROBABILITY)
# A family counts only if at most this share of decoy combs (``decoy_rank``)
# stands out as much: the exchangeability p-value of the fault comb among combs
# of the same shape at other orders of the same spectrum.
DECOY_P = 0.05
# Decades of false-alarm probability by which the winner must lead a second
# significant family (a likelihood ratio of 10, "substantial" on Jeffreys' scale).
MARGIN_DECADES = 1.0
# Match-score ratio that lets model matching settle a contradictory case.
MATCH_RATIO = 2.0
# Harmonics per comb. The unmodulated outer-race comb takes up to 6 (the
# harmonics the signature library predicts, ``signatures.N_HARMONICS``) where
# the band reaches them: its impacts are nearly periodic, so its energy spreads
# over many harmonics. The inner and ball combs keep the first three (Randall &
# Antoni 2011) with +/- 1 sideband each: beyond the third harmonic their terms
# cover the spectrum at f_r or FTF spacing, and a comb that dense matches any
# line pattern. Every band holds the first three harmonics of each comb
# (``bandselect.BAND_HARMONICS``).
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
# (10.9 s at 48 kHz), the envelope spectra of the blocks averaged: the memory a
# diagnosis holds stays that of one block whatever the record's length, and
# nothing of the record is left out.
MAX_BLOCK_SAMPLES = 2**19


def diagnose(
    samples: np.ndarray | BlockSource,
    *,
    fs_hz: float,
    geometry: BearingGeometry,
    shaft_speed_hz: float,
    load_n: float | None = None,
    model_matching: bool = True,
    signature_store: SignatureStore | None = None,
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
    shaft_speed_hz : float
        Nominal shaft speed, Hz, > 0 (refined from the signal, +/- 10 %).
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

    Notes
    -----
    A record whose shaft speed, refined in blocks, changes by more than a steady
    record's slip window (``2 * DEFAULT_SLIP_TOLERANCE``) is resampled at equal
    shaft-angle steps (``model.signal.order_tracking``) when its once-per-turn line
    gives an angle that the blocks confirm, and diagnosed at its mean speed, flagged
    ``order_tracked``. Otherwise a change beyond the widest window
    (``2 * MAX_TOLERANCE``) makes the verdict ``no_call``, flagged ``speed_varying``.
    """
    return _diagnose(
        samples,
        fs_hz=fs_hz,
        geometry=geometry,
        shaft_speed_hz=shaft_speed_hz,
        load_n=load_n,
        model_matching=model_matching,
        signature_store=signature_store,
        order_tracking=True,
    )


def _diagnose(
    samples: np.ndarray | BlockSource,
    *,
    fs_hz: float,
    geometry: BearingGeometry,
    shaft_speed_hz: float,
    load_n: float | None,
    model_matching: bool,
    signature_store: SignatureStore | None,
    order_tracking: bool,
) -> Diagnosis:
    """``diagnose``; with ``order_tracking`` a record whose speed changes is resampled
    in shaft angle and diagnosed again (once: that record's speed is steady)."""
    fs = positive("fs_hz", fs_hz)
    x = RecordSource("samples", samples, min_length=256)
    nominal_hz = positive("shaft_speed_hz", shaft_speed_hz)
    if load_n is not None:
        positive("load_n", load_n)
    instance("geometry", geometry, BearingGeometry)
    if not isinstance(model_matching, bool):
        raise ParameterError(f"model_matching must be a bool, got {model_matching!r}")

    notes: list[str] = []
    # The sizing's span at the slowest fault rate the speed search allows, kept as the
    # first block is read (a block source is read once).
    nominal_ff = fault_frequencies(geometry, shaft_speed_hz=nominal_hz)
    slowest = min(nominal_ff.bpfo_hz, nominal_ff.bpfi_hz, 2.0 * nominal_ff.bsf_hz)
    x.keep_head(math.ceil(sizing_span_s(slowest / (1.0 + SPEED_SEARCH_FRACTION)) * fs))
    monitor = QualityMonitor(fs_hz=fs)
    x.observers.append(monitor)
    n_blocks, raws = record_blocks(
        x, fs_hz=fs, shaft_speed_hz=nominal_hz, max_samples=MAX_BLOCK_SAMPLES
    )
    raw = next(raws)
    if set(monitor.result().flags) & _DEAD:
        # nothing to analyse: read the rest for the sample checks, then say so
        x.observers.remove(monitor)
        dead = _dead_record(x, raw.n_samples, monitor)
        return _unscanned(dead, _nominal(nominal_hz, SPEED_SEARCH_FRACTION), nominal_ff, notes)
    if n_blocks > 1:
        notes.append(
            f"long record analysed in {n_blocks} blocks of {raw.n_samples / fs:.1f} s, "
            "their envelope spectra averaged"
        )
    # The first block's spectrum resolves the shaft lines well enough (>= 5 s).
    speed = refine_from_spectrum(raw, nominal_hz=nominal_hz, search_fraction=SPEED_SEARCH_FRACTION)
    if not speed.refined:
        notes.append("no shaft-rate line found: nominal speed used")
    # The speed in blocks, before the spectra are whitened in place: of a one-block
    # record here; of a longer one over all its blocks as the scan reads them (the
    # low-rate record of each joined). A speed that changes by more than the widest
    # slip window, either way, moves the fault lines out of any window the combs search.
    lows: list[tuple[np.ndarray, float]] = []
    if n_blocks == 1:
        blocks = block_speeds(raw, nominal_hz=nominal_hz, search_fraction=SPEED_SEARCH_FRACTION)
    else:
        blocks = []
        lows.append(low_rate(raw, nominal_hz=nominal_hz))
        raws = _tapped(raws, lows, nominal_hz)
    drift = speed_range(blocks)
    # Beyond the window a steady record's combs search, the shaft angle is tracked (a
    # one-block record only: the others have no blocks yet); taken only if it confirms
    # the change. The blocks' own estimates spread by a few per cent on a steady shaft,
    # the tracked angle's far less: the tracking is tried from half that window on, the
    # tracked speeds must span all of it.
    if order_tracking and drift is not None and _spans(drift, DEFAULT_SLIP_TOLERANCE / 2):
        for rest in raws:  # none: one block; the source's remainder is checked
            del rest
        if monitor.result().ok:
            tracked = angle_resampled(raw, blocks)
            if tracked is not None and _spans(
                (tracked.min_speed_hz, tracked.max_speed_hz), DEFAULT_SLIP_TOLERANCE
            ):
                return _tracked(
                    tracked,
                    fs_hz=fs,
                    geometry=geometry,
                    load_n=load_n,
                    model_matching=model_matching,
                    signature_store=signature_store,
                    record_quality=monitor.result(),
                )
    fr = speed.shaft_speed_hz
    ff = fault_frequencies(geometry, shaft_speed_hz=fr)
    tol = min(DEFAULT_SLIP_TOLERANCE + 2.0 * speed.uncertainty_hz / fr, MAX_TOLERANCE)
    specs = (
        FamilySpec("outer", ff.bpfo_hz, 0.0, N_HARMONICS_OUTER, 0),
        FamilySpec("inner", ff.bpfi_hz, fr, N_HARMONICS_MODULATED, 1),
        FamilySpec("ball", 2.0 * ff.bsf_hz, ff.ftf_hz, N_HARMONICS_MODULATED, 1),
    )
    seg_s = segment_length_s(x.n_samples / fs, fr)
    need_hz = required_band_hz(specs, slip_tolerance=tol, segment_s=seg_s)
    if need_hz > fs / 2:
        # no band to demodulate: read the rest for the sample checks, then say so
        for block in raws:
            del block
        quality = monitor.result().with_flag("fs_too_low", required_fs_hz=2.0 * need_hz)
        return _unscanned(quality, speed, ff, notes)
    energy_share = band_energy_share(
        np.abs(raw.bins) ** 2, np.arange(raw.bins.size) * raw.resolution_hz, need_hz
    )

    # Only the whitened record: the raw one's discrete machine lines beat with each
    # other into envelope lines. Strictly periodic impacts, discrete lines too, are
    # flattened with them: a known limit (README).
    # Each block's raw spectrum is needed no more once whitened: in place.
    whitened = map(functools.partial(whitened_spectrum, overwrite=True), prepended(raw, raws))
    del raw  # freed once the scan has moved past the first block
    scan = scan_spectrum(
        whitened, families=specs, shaft_speed_hz=fr, slip_tolerance=tol, duration_s=x.n_samples / fs
    )
    quality = monitor.result()
    x.observers.remove(monitor)
    if lows:  # read in blocks: the speed over all of them, now that the scan read them
        joined = np.concatenate([low for low, _ in lows])
        fs_low = lows[0][1]
        drift = speed_range(
            block_speeds_of(
                joined,
                fs_low,
                duration_s=joined.size / fs_low,
                nominal_hz=nominal_hz,
                search_fraction=SPEED_SEARCH_FRACTION,
            )
        )
    if energy_share < LOW_BAND_ENERGY_SHARE and quality.ok:
        quality = quality.with_flag("low_band_energy", band_energy_share=energy_share)
    if not speed.refined:
        quality = quality.with_flag("speed_unconfirmed")
    if drift is not None and _spans(drift, MAX_TOLERANCE):
        quality = quality.with_flag("speed_varying", min_speed_hz=drift[0], max_speed_hz=drift[1])
    view = _weigh(scan, specs, fr, tol)
    evidence, sig, weak, decoy_p = scan.evidence, view.sig, view.weak, view.decoy_p
    blind = _indistinguishable(specs, speed, tol, scan.segment_s)
    for family, on in scan.on_shaft_hz.items():
        if family not in blind and sig[family] < _THRESHOLD:
            blind[family] = (
                f"the strongest line of its search window, at {on:.2f} Hz, sits on shaft "
                f"harmonic {round(on / fr)}: this record cannot tell them apart, so that "
                "family's absence says nothing"
            )
    for family, why in blind.items():
        weak.setdefault(family, why)
    notes.extend(f"{family}: {why}" for family, why in weak.items())
    strength = _strengths(sig, weak)
    matches = _match(evidence, geometry, fr, load_n, signature_store) if model_matching else None
    verdict = _decide(
        sig,
        strength,
        matches,
        notes,
        evidence=evidence,
        segment_s=scan.segment_s,
        n_searches=len(specs),
    )
    n_revs = x.n_samples / fs * fr
    if verdict == "healthy" and n_revs < MIN_REVOLUTIONS_HEALTHY:
        # Absence of evidence in a few revolutions is no evidence of health.
        notes.append(f"record holds {n_revs:.1f} revolutions: too short for a healthy verdict")
        verdict = "no_call"
    if not quality.ok:
        notes.append(quality.message)
        verdict = "no_call"
    conf = calibrated_confidence(
        verdict,
        {f: v for f, v in sig.items() if strength[f].at_face_value},
        speed_refined=speed.refined,
        n_revolutions=n_revs,
        decoy_p=decoy_p.get(verdict, 1.0),
    )
    size = _size(x, fs, verdict, evidence, geometry, speed)
    return _assemble(
        verdict,
        conf,
        speed,
        ff,
        scan,
        evidence,
        sig,
        strength,
        weak,
        decoy_p,
        matches,
        model_matching,
        notes,
        quality,
        size,
    )


def _tapped(
    blocks: Iterator[RecordSpectrum], lows: list[tuple[np.ndarray, float]], nominal_hz: float
) -> Iterator[RecordSpectrum]:
    """``blocks``, each one's ``low_rate`` record appended to ``lows`` as it passes."""
    for block in blocks:
        lows.append(low_rate(block, nominal_hz=nominal_hz))
        yield block


def _spans(speeds_hz: tuple[float, float], tolerance: float) -> bool:
    """Whether a speed range is wider than a slip window of +/- ``tolerance``."""
    lo, hi = speeds_hz
    return hi - lo > tolerance * (lo + hi)


def _tracked(
    tracked: AngleResampled,
    *,
    fs_hz: float,
    geometry: BearingGeometry,
    load_n: float | None,
    model_matching: bool,
    signature_store: SignatureStore | None,
    record_quality: RecordQuality,
) -> Diagnosis:
    """The diagnosis of a record resampled in shaft angle, at its mean speed.

    Its samples were read and checked as recorded (``record_quality``, all passed):
    those flags are kept, with ``order_tracked`` and the speeds it spanned.
    """
    d = _diagnose(
        tracked.samples,
        fs_hz=fs_hz,
        geometry=geometry,
        shaft_speed_hz=tracked.mean_speed_hz,
        load_n=load_n,
        model_matching=model_matching,
        signature_store=signature_store,
        order_tracking=False,
    )
    quality = RecordQuality(
        flags=tuple(dict.fromkeys((*record_quality.flags, *d.quality.flags))),
        details={**record_quality.details, **d.quality.details},
    ).with_flag(
        "order_tracked",
        min_speed_hz=tracked.min_speed_hz,
        max_speed_hz=tracked.max_speed_hz,
    )
    note = (
        f"the shaft speed moved between {tracked.min_speed_hz:.2f} and "
        f"{tracked.max_speed_hz:.2f} Hz: the record was resampled at equal shaft-angle "
        f"steps (the speed tracked on its once-per-turn line) and diagnosed at the mean "
        f"speed, {tracked.mean_speed_hz:.2f} Hz; frequencies are at that speed"
    )
    return replace(d, quality=quality, notes=(note, *d.notes))


def _size(
    x: RecordSource,
    fs: float,
    verdict: str,
    found: dict[str, FamilyEvidence],
    geometry: BearingGeometry,
    speed: SpeedEstimate,
) -> SizeEstimate | None:
    """Entry/exit size of the verdict's defect on its band (``sizing.estimate_size``),
    from the first ``sizing_span_s`` of the record (enough passes, a short FFT)."""
    if verdict not in ("outer", "inner", "ball") or verdict not in found:
        return None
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


# Flags of samples that no analysis can be made of (checked on the first block).
_DEAD = frozenset({"flat_line", "dc_only", "extreme_values"})


def _dead_record(x: RecordSource, start: int, monitor: QualityMonitor) -> RecordQuality:
    """The quality of a dead record: samples from ``start`` on read through ``monitor``.

    A flat, constant or overflowed first block makes no spectrum worth analysing;
    the rest is read once, for its checks only, so that the flags cover every sample.
    """
    for lo in range(start, x.n_samples, MAX_BLOCK_SAMPLES):
        monitor(x.block(lo, min(lo + MAX_BLOCK_SAMPLES, x.n_samples)))
    return monitor.result()


def _nominal(nominal_hz: float, search_fraction: float) -> SpeedEstimate:
    """The nominal speed as an unconfirmed estimate (uniform over the search range)."""
    return SpeedEstimate(
        shaft_speed_hz=nominal_hz,
        uncertainty_hz=nominal_hz * search_fraction / math.sqrt(3.0),
        nominal_hz=nominal_hz,
        refined=False,
        n_harmonics_found=0,
    )


def _frequencies_hz(ff: FaultFrequencies) -> dict[str, float]:
    """The ``fault_frequencies_hz`` field of a result."""
    return {"ftf_hz": ff.ftf_hz, "bpfo_hz": ff.bpfo_hz, "bpfi_hz": ff.bpfi_hz, "bsf_hz": ff.bsf_hz}


def _unscanned(
    quality: RecordQuality, speed: SpeedEstimate, ff: FaultFrequencies, notes: list[str]
) -> Diagnosis:
    """The ``no_call`` of a record that could not be scanned at all."""
    notes.append(quality.message)
    return Diagnosis(
        verdict="no_call",
        confidence=0.0,
        shaft_speed_hz=speed.shaft_speed_hz,
        band_hz=(math.nan, math.nan),  # no band was demodulated: null in the JSON
        fault_frequencies_hz=_frequencies_hz(ff),
        evidence=(),
        signature_match={},
        size_mm=None,
        size_interval_mm=None,
        shaft_speed_uncertainty_hz=speed.uncertainty_hz,
        speed_refined=speed.refined,
        notes=tuple(notes),
        quality=quality,
    )


@dataclass(frozen=True)
class _View:
    """What one scan's families weigh: significance, the weak ones and why, decoy p."""

    sig: dict[str, float]
    weak: dict[str, str]
    decoy_p: dict[str, float]


class Strength(Enum):
    """Where a family's evidence stands in the decision."""

    COUNTS = "counts"  # significant, and no reason not to count: it may make the call
    WEAK = "weak"  # significant by its lines, but it does not count (why: in ``weak``)
    SILENT = "silent"  # not significant, but this record could not have shown it
    ABSENT = "absent"  # not significant

    @property
    def at_face_value(self) -> bool:
        """Whether the family's significance enters the confidence as measured."""
        return self in (Strength.COUNTS, Strength.ABSENT)


def _strengths(sig: dict[str, float], weak: dict[str, str]) -> dict[str, Strength]:
    """Each family's ``Strength`` from its significance and the reasons it is ``weak``."""
    out = {}
    for family in {**sig, **weak}:
        if sig.get(family, 0.0) >= _THRESHOLD:
            out[family] = Strength.WEAK if family in weak else Strength.COUNTS
        else:
            out[family] = Strength.SILENT if family in weak else Strength.ABSENT
    return out


def _weigh(scan: BandScan, specs: tuple[FamilySpec, ...], fr: float, tol: float) -> _View:
    """Each family's significance over all searches, and why a significant one is weak."""
    n_searches = len(specs)  # Bonferroni over the families as well
    evidence = scan.evidence
    sig = {f: max(_significance(ev.log10_p, n_searches), 0.0) for f, ev in evidence.items()}
    weak: dict[str, str] = {}
    decoy_p: dict[str, float] = {}
    for family, ev in evidence.items():
        if sig[family] < _THRESHOLD:
            continue
        reason = _weakness(ev, n_searches)
        if reason is None:
            p_d, n_d = decoy_rank(
                scan.fits[family],
                shaft_speed_hz=fr,
                slip_tolerance=tol,
                avoid_hz=tuple(sp.fault_hz for sp in specs),
            )
            decoy_p[family] = p_d
            if p_d > DECOY_P:
                reason = (
                    f"its comb stands out no more than decoy combs of the same shape at "
                    f"other orders of this spectrum (decoy p = {p_d:.2f} of {n_d}): machine lines"
                )
        if reason is not None:
            weak[family] = reason
    explaining = _race_comb_explaining_ball(sig, weak, evidence, n_searches, scan.segment_s)
    if explaining is not None:
        weak["ball"] = f"significant only through lines of the {explaining} race comb"
    for family, by in _explained_by_stronger(sig, weak, evidence, n_searches, scan.segment_s):
        weak[family] = (
            f"significant only through lines of the {by} fault's harmonic series "
            f"(k x {evidence[by].found_fault_hz:.2f} Hz and its comb)"
        )
    return _View(sig=sig, weak=weak, decoy_p=decoy_p)


def _significance(log10_p: float, n_searches: int) -> float:
    """``-log10`` of a family's p-value after the Bonferroni over the ``n_searches``
    families searched: the scale of ``significance``."""
    return -(log10_p + math.log10(n_searches))


def _weakness(ev: FamilyEvidence, n_searches: int) -> str | None:
    """Why a significant family cannot be called on its own lines, or None.

    One line is no call (``robust_log10_p`` at ``ROBUST_P``), nor are sidebands
    without their carriers (``carrier_log10_p`` at ``ROBUST_P``).
    """
    robust = -math.log10(ROBUST_P)
    if _significance(robust_log10_p(ev), n_searches) < robust:
        return "significant only through one line"
    if _significance(carrier_log10_p(ev), n_searches) < robust:
        return (
            "sidebands stand out without their carriers "
            "(machine lines at +/- the modulation, not that defect's signature)"
        )
    return None


def _indistinguishable(
    specs: tuple[FamilySpec, ...], speed: SpeedEstimate, tol: float, segment_s: float
) -> dict[str, str]:
    """Families whose fault frequency the record cannot tell from a shaft harmonic.

    When the whole slip window of the fundamental, ``f (1 +/- tol)``, lies within
    1.5 SES bins (plus twice that harmonic's uncertainty, when a shaft line
    confirmed the speed) of ``m f_r``, the fault's lines fall on the shaft line's
    bins, which never count: that family cannot be called from this record, and
    its absence says nothing.
    """
    out = {}
    fr = speed.shaft_speed_hz
    df = 1.0 / segment_s
    for sp in specs:
        m = round(sp.fault_hz / fr)
        gap = abs(sp.fault_hz - m * fr)
        u = speed.uncertainty_hz if speed.refined else 0.0
        if m >= 1 and gap + tol * sp.fault_hz <= 1.5 * df + 2.0 * m * u:
            out[sp.family] = (
                f"its frequency {sp.fault_hz:.2f} Hz ({sp.fault_hz / fr:.3f} x) lies "
                f"{gap:.2f} Hz from shaft harmonic {m} with {df:.2f} Hz bins: this record "
                "cannot tell them apart, so that family cannot be called from it"
            )
    return out


def _race_comb_explaining_ball(
    sig: dict[str, float],
    weak: dict[str, str],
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
    ball = evidence.get("ball")
    if ball is None or sig.get("ball", 0.0) < _THRESHOLD or "ball" in weak or not ball.term_hz:
        return None
    races = [
        (family, np.asarray(race.term_hz))
        for family in ("outer", "inner")
        if (race := evidence.get(family)) is not None
        and race.term_hz
        and race.log10_p <= math.log10(ROBUST_P)
    ]
    explained, by = _explaining(np.asarray(ball.term_hz), races, segment_s)
    if not explained.any() or _significant_without(ball, explained, n_searches):
        return None
    return max(by, key=lambda k: by[k])


def _explaining(
    terms: np.ndarray, sources: list[tuple[str, np.ndarray]], segment_s: float
) -> tuple[np.ndarray, dict[str, int]]:
    """Which ``terms`` lie within one SES bin (``1 / segment_s``) of the lines of one of
    the ``(name, lines)`` sources, and how many each source explains first (in order)."""
    explained = np.zeros(terms.size, dtype=bool)
    by: dict[str, int] = {}
    for name, lines in sources:
        hit = np.min(np.abs(terms[:, None] - lines[None, :]), axis=1) <= 1.0 / segment_s
        hit &= ~explained
        if hit.any():
            by[name] = int(hit.sum())
            explained |= hit
    return explained, by


def _significant_without(ev: FamilyEvidence, explained: np.ndarray, n_searches: int) -> bool:
    """Whether ``ev`` stays significant with its ``explained`` terms at their noise mean
    (the same statistic and search correction)."""
    statistic = float(np.where(explained, 1.0, np.asarray(ev.term_scores)).sum())
    return _significance(log10_p_at(ev, statistic), n_searches) >= _THRESHOLD


def _explained_by_stronger(
    sig: dict[str, float],
    weak: dict[str, str],
    evidence: dict[str, FamilyEvidence],
    n_searches: int,
    segment_s: float,
) -> list[tuple[str, str]]:
    """Families significant only through lines a stronger family's fault explains.

    A fault rings every harmonic of its rate, not only the few its comb tests: on a
    6205, 2 x BPFI = 10.83 f_r lies within 0.7 % (the slip range) of 3 x BPFO, so an
    inner-race fault's k BPFI lines make an outer-race comb "significant" through its
    3rd and 6th harmonics. Strongest first, each family that counts explains the
    terms of every weaker one lying within one SES bin of its harmonic series
    ``k f*`` (its fitted fundamental, as far as the weaker comb reaches) or of its own
    comb's terms (sidebands); the weaker statistic is recomputed with those terms at
    their noise mean, under the same search correction. Returns ``(family, by)`` for
    each family no longer significant; a family keeps what its own lines show (two
    faults at once stay two).
    """
    counting = sorted(
        (f for f, v in sig.items() if v >= _THRESHOLD and f not in weak),
        key=lambda f: sig[f],
        reverse=True,
    )
    out: list[tuple[str, str]] = []
    explainers: list[str] = []  # the stronger families that still count
    for family in counting:
        ev = evidence[family]
        terms = np.asarray(ev.term_hz)
        reach = float(terms.max(initial=0.0))
        series = []
        for stronger in explainers:
            f_star = evidence[stronger].found_fault_hz
            k = np.arange(1, int(reach / f_star) + 2)
            series.append((stronger, np.r_[f_star * k, evidence[stronger].term_hz]))
        explained, by = _explaining(terms, series, segment_s)
        if explained.any() and not _significant_without(ev, explained, n_searches):
            out.append((family, max(by, key=lambda k: by[k])))
        else:
            explainers.append(family)
    return out


def _same_carriers(a: FamilyEvidence, b: FamilyEvidence, segment_s: float) -> bool:
    """Whether two families' fitted fundamentals lie within one SES bin.

    On a bearing whose fault orders coincide (BPFO = 2 x BSF when the ball-to-pitch
    ratio is 2 / (Z - 2), BPFI = 2 x BSF at 2 / (Z + 2)) both combs rest on the same
    carriers, so the lead of one statistic over the other measures the comb shapes
    (six harmonics against three with sidebands), not which defect is there.
    """
    return abs(a.found_fault_hz - b.found_fault_hz) <= 1.0 / segment_s


def _sidebands_stand_out(ev: FamilyEvidence, n_searches: int) -> bool:
    """Whether a modulated family's sidebands are significant on their own (``ROBUST_P``)."""
    if ev.modulation_hz <= 0.0:
        return False
    return _significance(sideband_log10_p(ev), n_searches) >= -math.log10(ROBUST_P)


def _by_modulation(a: FamilyEvidence, b: FamilyEvidence, n_searches: int) -> str | None:
    """Of two families on the same carriers, the one the modulation singles out, or None.

    The simulator's defects differ there: an outer-race defect in the load zone gives a
    steady train (no sidebands), an inner-race one is modulated at f_r, a ball at FTF.
    The modulated family whose sidebands stand out wins over one whose do not (the
    outer race has none); an unmodulated family wins over a modulated one whose
    sidebands do not show. Both or neither modulated and showing: None.
    """
    has_a, has_b = (_sidebands_stand_out(ev, n_searches) for ev in (a, b))
    if has_a != has_b:
        return a.family if has_a else b.family
    return None


def _decide(
    sig: dict[str, float],
    strength: dict[str, Strength],
    matches: MatchResult | None,
    notes: list[str],
    *,
    evidence: dict[str, FamilyEvidence],
    segment_s: float,
    n_searches: int,
) -> str:
    """The verdict from the families that count (``Strength.COUNTS``).

    None counts -> ``healthy``, or ``no_call`` when a family is ``WEAK`` (something
    is there that cannot be called) or ``SILENT`` (the record could not have shown
    it). One counts, or one leads the next by ``MARGIN_DECADES`` -> that family,
    unless the two rest on the same carriers (``_same_carriers``): then the one
    ``_by_modulation`` singles out (whose sidebands stand out). Otherwise the
    simulated signatures decide when one hypothesis matches ``MATCH_RATIO`` times
    better, else ``no_call`` (contradictory).
    """
    strong = sorted(
        ((f, v) for f, v in sig.items() if strength[f] is Strength.COUNTS),
        key=lambda kv: kv[1],
        reverse=True,
    )
    if not strong:
        unsure = any(st in (Strength.WEAK, Strength.SILENT) for st in strength.values())
        return "no_call" if unsure else "healthy"
    best, s1 = strong[0]
    if len(strong) == 1:
        return best
    second, s2 = strong[1]
    same = _same_carriers(evidence[best], evidence[second], segment_s)
    if same:
        win = _by_modulation(evidence[best], evidence[second], n_searches)
        if win is not None:
            notes.append(
                f"{best} and {second} rest on the same lines; the modulation decides: {win}"
            )
            return win
    if same or s1 - s2 < MARGIN_DECADES:
        if matches is not None:
            sc = matches.scores
            a, b = sc.get(best, 0.0), sc.get(second, 0.0)
            if max(a, b) > 0 and max(a, b) >= MATCH_RATIO * min(a, b):
                win = best if a >= b else second
                notes.append(f"{best} and {second} both present; signature match chose {win}")
                return win
        notes.append(f"contradictory evidence: {best} and {second} both significant")
        return "no_call"
    return best


def _match_distribution(scores: dict[str, float]) -> dict[str, float]:
    """Signature scores as shares that sum to 1 over healthy and the fault hypotheses.

    A fault hypothesis weighs its score (presence x pattern fit, 0-1); healthy
    weighs the chance that no hypothesis is present, the product of ``1 - score``.
    """
    raw = {h: max(float(v), 0.0) for h, v in scores.items()}
    raw["healthy"] = float(np.prod([1.0 - min(v, 1.0) for v in raw.values()]))
    total = sum(raw.values())
    if total <= 0:
        return {h: 1.0 / len(raw) for h in raw}
    return {h: v / total for h, v in raw.items()}


def _match(
    evidence: dict[str, FamilyEvidence],
    geometry: BearingGeometry,
    fr: float,
    load_n: float | None,
    store: SignatureStore | None,
) -> MatchResult:
    library = build_signature_library(geometry, shaft_speed_hz=fr, load_n=load_n, store=store)
    return score_signatures(evidence, library)


def _assemble(
    verdict: str,
    conf: float,
    speed: SpeedEstimate,
    ff: FaultFrequencies,
    scan: BandScan,
    found: dict[str, FamilyEvidence],
    sig: dict[str, float],
    strength: dict[str, Strength],
    weak: dict[str, str],
    decoy_p: dict[str, float],
    matches: MatchResult | None,
    model_matching: bool,
    notes: list[str],
    quality: RecordQuality,
    size: SizeEstimate | None = None,
) -> Diagnosis:
    # the lines of the families that count: a called family's are always there
    evidence = tuple(
        EvidenceLine(ev.family, h.harmonic, h.expected_hz, h.found_hz, h.snr_db)
        for ev in found.values()
        if strength[ev.family] is Strength.COUNTS
        for h in ev.harmonics
        if not h.coincident
    )
    if verdict in found:
        band = found[verdict].band_hz
    else:
        band = scan.kurtogram.best_band_hz
    match_scores: dict[str, float] = {}
    if matches is not None:
        match_scores = _match_distribution(matches.scores)
    elif model_matching is False:
        notes.append("model matching off: no signature scores")
    return Diagnosis(
        verdict=verdict,
        confidence=float(np.clip(conf, 0.0, 1.0)),
        shaft_speed_hz=speed.shaft_speed_hz,
        band_hz=(float(band[0]), float(band[1])),
        fault_frequencies_hz=_frequencies_hz(ff),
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
        weak=dict(weak),
        decoy_p=dict(decoy_p),
        size_basis="" if size is None else size.basis,
        model_matching=model_matching,
        notes=tuple(notes),
        quality=quality,
    )
