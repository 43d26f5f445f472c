"""Signal analysis for bearing diagnosis (numpy and scipy only).

Modules
-------
spectrum
    ``Spectrum`` and ``amplitude_spectrum``: the amplitude spectrum of model/ (periodic
    Hann window, coherent gain divided out), with its frequency axis.
whitening
    ``cepstral_prewhiten``: removes discrete lines and the path's colour.
envelope
    ``EnvelopeSpectrum`` and ``squared_envelope_spectrum`` (full resolution);
    ``averaged_ses`` (Welch-averaged, known noise statistics, segments holding
    a burst left out) for detection.
kurtogram
    ``fast_kurtogram``: Antoni's 1/3-binary tree of spectral kurtosis, guarded
    against narrow deep bands, edge transients and single bursts.
bandselect
    ``select_bands``: every band of the tree demodulated and scored by
    periodicity (comb significance at the candidate fault frequencies), best
    band per family; the tree's kurtosis comes with it.
speed
    ``refine_speed``: shaft speed from shaft-rate lines near the nominal value.
source
    ``BlockSource``: a record read a block at a time (a long record in a file);
    ``RecordSource`` checks the blocks a diagnosis takes from it or from an array.
evidence
    ``FamilyEvidence`` and friends (the contract with ``model.diagnosis``),
    ``normalise_ses``, ``search_family``: harmonic combs with sidebands, SNR
    and false-alarm probability.
"""

from model.signal.bandselect import BandScan, FamilySpec, segment_length_s, select_bands
from model.signal.envelope import (
    AveragedSES,
    EnvelopeSpectrum,
    averaged_ses,
    squared_envelope_spectrum,
)
from model.signal.evidence import (
    FALSE_ALARM_PROBABILITY,
    FAMILIES,
    ROBUST_P,
    FamilyEvidence,
    HarmonicLine,
    NormalisedSES,
    Sideband,
    normalise_ses,
    robust_log10_p,
    search_family,
)
from model.signal.kurtogram import Kurtogram, fast_kurtogram
from model.signal.source import BlockSource, RecordSource
from model.signal.spectrum import Spectrum, amplitude_spectrum
from model.signal.speed import SpeedEstimate, refine_speed
from model.signal.whitening import cepstral_prewhiten

__all__ = [
    "FALSE_ALARM_PROBABILITY",
    "FAMILIES",
    "ROBUST_P",
    "AveragedSES",
    "BandScan",
    "BlockSource",
    "EnvelopeSpectrum",
    "FamilyEvidence",
    "FamilySpec",
    "HarmonicLine",
    "Kurtogram",
    "NormalisedSES",
    "RecordSource",
    "Sideband",
    "Spectrum",
    "SpeedEstimate",
    "amplitude_spectrum",
    "averaged_ses",
    "cepstral_prewhiten",
    "fast_kurtogram",
    "normalise_ses",
    "refine_speed",
    "robust_log10_p",
    "search_family",
    "segment_length_s",
    "select_bands",
    "squared_envelope_spectrum",
]
