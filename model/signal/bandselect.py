"""Band selection: every band of the kurtogram tree scored by periodicity.

Kurtosis finds impulsiveness, not repetition at a fault rate, and is fooled by
a single burst or by noise bursts at other rates. Following the idea of the
IESFOgram (Mauricio, Smith, Randall, Antoni, Gryllias, MSSP 144 (2020)), each
band of the 1/3-binary tree is also demodulated and its averaged squared
envelope spectrum is searched for each candidate family's harmonic comb; the
band where a family is most significant is that family's band. Because the
search runs over all bands, each family's false-alarm probability is
corrected for the number of bands searched (``n_searches``).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

from model._validate import in_range, positive, signal_1d
from model.errors import ParameterError
from model.signal._filterbank import (
    RecordSpectrum,
    band_powers,
    record_spectrum,
    record_spectrum_of_buffer,
)
from model.signal.envelope import AveragedSES, ses_of_power
from model.signal.evidence import (
    _FLOOR_BINS,
    DEFAULT_SLIP_TOLERANCE,
    FAMILIES,
    CombFit,
    FamilyEvidence,
    _comb,
    comb_evidence,
    line_on_shaft_harmonic,
    normalise_ses,
    without_shaft_lines,
)
from model.signal.kurtogram import DEFAULT_MAX_LEVEL, Kurtogram, kurtosis_of_power, tree_bands
from model.signal.source import BlockSource, RecordSource, prepended

# Averaging segment, in shaft revolutions: at least 8 (resolution f_r / 8 keeps
# the +/- f_r sidebands 8 bins from their carrier), at most 64 (f_r / 64: a
# fault line 1-2 % of an order away from a shaft harmonic, as BPFO = 3.05 f_r
# of the 6203 with slip, is still more than one bin from it), and otherwise a
# quarter of the record so that ~7 half-overlapping averages fix the noise law.
MIN_SEGMENT_REVOLUTIONS = 8.0
MAX_SEGMENT_REVOLUTIONS = 64.0
_SEGMENTS_PER_RECORD = 4.0
# A band is built when its SES reaches the first BAND_HARMONICS harmonics of
# every comb (with their sidebands); in wider bands a comb takes as many of its
# ``n_harmonics`` as the band reaches.
BAND_HARMONICS = 3


@dataclass(frozen=True)
class FamilySpec:
    """What to look for: a fault family's comb and its modulation."""

    family: str
    fault_hz: float
    modulation_hz: float = 0.0
    n_harmonics: int = 3
    n_sidebands: int = 0

    def reach_hz(self, slip_tolerance: float, n_harmonics: int | None = None) -> float:
        """Highest cyclic frequency the comb (or its first ``n_harmonics``) touches, Hz."""
        k = self.n_harmonics if n_harmonics is None else min(n_harmonics, self.n_harmonics)
        return k * self.fault_hz * (1 + slip_tolerance) + self.n_sidebands * self.modulation_hz


@dataclass(frozen=True)
class BandScan:
    """Outcome of ``select_bands``.

    Attributes
    ----------
    kurtogram : Kurtogram
        Kurtosis of every band scanned.
    log10_p : ndarray, shape (n_bands, n_families)
        Corrected false-alarm probability (log10) of each family in each band.
    families : tuple of str
        Column order of ``log10_p``.
    evidence : dict of str to FamilyEvidence
        Each family's evidence in its best band.
    segment_s : float
        Averaging segment of the SES, s.
    fits : dict of str to CombFit
        Each family's fitted comb in its best band (with that band's spectrum).
    on_shaft_hz : dict of str to float
        Per family, where the strongest line of its search window sits on a shaft
        harmonic's bins in some band (``line_on_shaft_harmonic``): the record cannot
        tell that family from the shaft there.
    """

    kurtogram: Kurtogram
    log10_p: np.ndarray
    families: tuple[str, ...]
    evidence: dict[str, FamilyEvidence]
    segment_s: float
    fits: dict[str, CombFit]
    on_shaft_hz: dict[str, float]


def required_band_hz(
    families: Sequence[FamilySpec], *, slip_tolerance: float, segment_s: float
) -> float:
    """Narrowest band, Hz, whose SES reaches every comb's first ``BAND_HARMONICS``."""
    floor_hz = (_FLOOR_BINS // 2 + 2) / segment_s
    return max(s.reach_hz(slip_tolerance, BAND_HARMONICS) for s in families) + floor_hz


def segment_length_s(duration_s: float, shaft_speed_hz: float) -> float:
    """SES averaging segment for a record of ``duration_s`` at ``shaft_speed_hz``, s."""
    revs = duration_s * shaft_speed_hz / _SEGMENTS_PER_RECORD
    revs = float(np.clip(revs, MIN_SEGMENT_REVOLUTIONS, MAX_SEGMENT_REVOLUTIONS))
    return revs / shaft_speed_hz


def select_bands(
    samples: np.ndarray,
    *,
    fs_hz: float,
    families: Sequence[FamilySpec],
    shaft_speed_hz: float,
    slip_tolerance: float = DEFAULT_SLIP_TOLERANCE,
    max_level: int = DEFAULT_MAX_LEVEL,
) -> BandScan:
    """Scan the 1/3-binary tree and find each family's most significant band.

    Parameters
    ----------
    samples : ndarray, shape (n,)
        Record (usually pre-whitened), n >= 256.
    fs_hz : float
        Sampling rate, Hz, > 0.
    families : sequence of FamilySpec
        The combs to search (unique families from ``FAMILIES``).
    shaft_speed_hz : float
        Shaft speed, Hz, > 0 (sets the SES segment and the shaft-line guard).
    slip_tolerance : float
        Relative search range of each fault frequency, (0, 0.2].
    max_level : int
        Deepest binary level of the tree, 0-12.

    Returns
    -------
    BandScan

    Notes
    -----
    Bands narrower than the reach of the widest comb's first ``BAND_HARMONICS``
    harmonics (plus half the noise-floor window) are not built: the SES of a
    band only reaches its width. Wider bands give a comb more of its harmonics.
    """
    fs = positive("fs_hz", fs_hz)
    x = signal_1d("samples", samples, min_length=256)
    fr = positive("shaft_speed_hz", shaft_speed_hz)
    specs = tuple(families)
    names = tuple(s.family for s in specs)
    if not specs or len(set(names)) != len(names) or not set(names) <= set(FAMILIES):
        raise ParameterError(f"families must be unique members of {FAMILIES}, got {names!r}")
    in_range("slip_tolerance", slip_tolerance, 0.0, 0.2, low_open=True, high_open=False)
    return scan_spectrum(
        record_spectrum(x, fs),
        families=specs,
        shaft_speed_hz=fr,
        slip_tolerance=slip_tolerance,
        max_level=max_level,
    )


def scan_spectrum(
    spec: RecordSpectrum | Iterable[RecordSpectrum],
    *,
    families: tuple[FamilySpec, ...],
    shaft_speed_hz: float,
    slip_tolerance: float,
    max_level: int = DEFAULT_MAX_LEVEL,
    duration_s: float | None = None,
) -> BandScan:
    """``select_bands`` on a record's FFT (arguments already checked).

    ``spec`` may also be the FFTs of consecutive, equally long blocks of one
    long record (``record_blocks``), produced one at a time: each band's
    averaged SES then pools the Welch segments of every block (its degrees of
    freedom add up) and its kurtosis is the blocks' mean, so the memory held
    is that of one block whatever the record's length. ``duration_s`` is the
    whole record's (it sets the averaging segment); default the one spectrum's.
    """
    blocks = iter([spec] if isinstance(spec, RecordSpectrum) else spec)
    first = next(blocks)
    fs = first.fs_hz
    fr = shaft_speed_hz
    seg_s = segment_length_s(first.n_samples / fs if duration_s is None else duration_s, fr)
    blocks = prepended(first, blocks)
    del first  # one block's spectrum held at a time
    floor_hz = (_FLOOR_BINS // 2 + 2) / seg_s
    reach = max(s.reach_hz(slip_tolerance, BAND_HARMONICS) for s in families)
    reach_all = max(s.reach_hz(slip_tolerance) for s in families)
    need = required_band_hz(families, slip_tolerance=slip_tolerance, segment_s=seg_s)
    if need > fs / 2:
        raise ParameterError(f"fs_hz = {fs:g} is too low for fault combs reaching {need:.1f} Hz")
    bands = list(tree_bands(fs, min_bandwidth_hz=need, max_level=max_level))
    # The SES of a band reaches its width: the combs take what fits.
    reach_of = [min(reach_all, max(hi - lo - floor_hz, reach)) for _lv, lo, hi in bands]
    kurt = np.zeros(len(bands))
    pooled: list[AveragedSES] = []

    def add_block(block: RecordSpectrum) -> None:
        """Each band's kurtosis and SES of one block, pooled with the earlier ones'."""
        powers = band_powers(
            block,
            [(lo, hi) for _lv, lo, hi in bands],
            max_cyclic_hz=[r + floor_hz for r in reach_of],
        )
        first = not pooled
        for i, band in enumerate(powers):
            kurt[i] += kurtosis_of_power(band.power)
            ses = ses_of_power(
                band.power,
                fs_hz=band.fs_hz,
                band_hz=band.band_hz,
                segment_s=seg_s,
                max_frequency_hz=reach_of[i] + floor_hz,
            )
            if first:
                pooled.append(ses)
            else:
                pooled[i] = _pool(pooled[i], ses)
            del band  # freed before the next band's is handed out

    n_blocks = 0
    for block in blocks:
        n_blocks += 1
        add_block(block)
        del block  # freed, with its envelopes, before the next block is made
    kurt /= n_blocks
    logp = np.zeros((len(bands), len(families)))
    best: dict[str, CombFit] = {}
    on_shaft: dict[str, float] = {}
    for i, band_ses in enumerate(pooled):
        nses = normalise_ses(band_ses, max_frequency_hz=reach_of[i])

        nses = without_shaft_lines(nses, fr)
        for fam in families:
            if fam.family not in on_shaft:
                hit = line_on_shaft_harmonic(
                    nses, fault_hz=fam.fault_hz, shaft_speed_hz=fr, slip_tolerance=slip_tolerance
                )
                if hit is not None:
                    on_shaft[fam.family] = hit
        for j, fam in enumerate(families):
            fit = _comb(
                nses,
                fam.family,
                fam.fault_hz,
                fr,
                fam.modulation_hz,
                fam.n_harmonics,
                fam.n_sidebands,
                slip_tolerance,
                len(bands),
            )
            logp[i, j] = fit.log10_p
            cur = best.get(fam.family)
            if cur is None or (fit.log10_p, -fit.statistic) < (cur.log10_p, -cur.statistic):
                best[fam.family] = fit
    evidence = {name: comb_evidence(fit) for name, fit in best.items()}
    arr = np.array(bands)
    kg = Kurtogram(
        level=arr[:, 0], band_lo_hz=arr[:, 1], band_hi_hz=arr[:, 2], kurtosis=kurt, fs_hz=fs
    )
    names = tuple(f.family for f in families)
    return BandScan(
        kurtogram=kg,
        log10_p=logp,
        families=names,
        evidence=evidence,
        segment_s=seg_s,
        fits=best,
        on_shaft_hz=on_shaft,
    )


def _pool(a: AveragedSES, b: AveragedSES) -> AveragedSES:
    """Two averaged SES of the same band and axis as one: segments weighted by dof."""
    if a.power.shape != b.power.shape:
        raise ParameterError("blocks of one record must have the same length")
    w = a.dof / (a.dof + b.dof)
    power = a.power * w + b.power * (1.0 - w)
    return AveragedSES(
        frequency_hz=a.frequency_hz, power=power, dof=a.dof + b.dof, band_hz=a.band_hz
    )


def record_blocks(
    samples: np.ndarray | BlockSource | RecordSource,
    *,
    fs_hz: float,
    shaft_speed_hz: float,
    max_samples: int,
) -> tuple[int, Iterator[RecordSpectrum]]:
    """Split a long record into equal consecutive blocks, each FFT made when needed.

    A block holds at most ``max_samples`` samples, or four SES averaging
    segments (``segment_length_s``) if that is more, so that each block
    still averages. Returns the number of blocks and an iterator over their
    spectra (``record_spectrum``); a remainder shorter than the number of
    blocks is dropped (a block source's is still read, to be checked). Only
    one block is converted to float64 at a time, straight into its FFT buffer,
    and a ``BlockSource`` is read a block at a time.
    """
    source = (
        samples
        if isinstance(samples, RecordSource)
        else RecordSource("samples", samples, min_length=256)
    )
    n = source.n_samples
    seg = segment_length_s(n / fs_hz, shaft_speed_hz)
    min_length = int(np.ceil(4.0 * seg * fs_hz))
    n_blocks = max(min(int(np.ceil(n / max_samples)), n // min_length), 1)
    length = n // n_blocks

    n_fft = sfft.next_fast_len(length, real=True)

    def read(b: int) -> np.ndarray:
        """Block ``b`` in a new FFT buffer of its own (no float64 copy beside it)."""
        buf = np.empty(n_fft)
        source.block(b * length, (b + 1) * length, out=buf[:length])
        return buf

    def spectra() -> Iterator[RecordSpectrum]:
        for b in range(n_blocks):
            # no name here holds the buffer or the spectrum while the caller uses it
            yield record_spectrum_of_buffer(read(b), length, fs_hz)
        source.check_rest()

    return n_blocks, spectra()
