"""Signal analysis for bearing diagnosis (numpy and scipy only).

Modules
-------
spectrum
    ``Spectrum`` and ``amplitude_spectrum``: Hann amplitude spectrum with its axis.
whitening
    ``cepstral_prewhiten``: removes discrete lines and the path's colour.
envelope
    ``EnvelopeSpectrum`` and ``squared_envelope_spectrum`` (full resolution);
    ``averaged_ses`` (Welch-averaged, known noise statistics) for detection.
kurtogram
    ``fast_kurtogram``: Antoni's 1/3-binary tree of spectral kurtosis, guarded
    against narrow deep bands, edge transients and single bursts.
bandselect
    ``select_bands``: the tree's bands scored by periodicity at the candidate
    fault frequencies (and by kurtosis), best band per family.
speed
    ``refine_speed``: shaft speed from shaft-rate lines near the nominal value.
evidence
    ``FamilyEvidence`` and friends (the contract with ``model.diagnosis``),
    ``normalise_ses``, ``search_family``: harmonic combs with sidebands, SNR
    and false-alarm probability.
"""

from model.signal.envelope import (
    AveragedSES,
    EnvelopeSpectrum,
    averaged_ses,
    squared_envelope_spectrum,
)
from model.signal.evidence import (
    FALSE_ALARM_PROBABILITY,
    FAMILIES,
    FamilyEvidence,
    HarmonicLine,
    NormalisedSES,
    Sideband,
    normalise_ses,
    search_family,
)
from model.signal.spectrum import Spectrum, amplitude_spectrum
from model.signal.whitening import cepstral_prewhiten

__all__ = [
    "FALSE_ALARM_PROBABILITY",
    "FAMILIES",
    "AveragedSES",
    "EnvelopeSpectrum",
    "FamilyEvidence",
    "HarmonicLine",
    "NormalisedSES",
    "Sideband",
    "Spectrum",
    "amplitude_spectrum",
    "averaged_ses",
    "cepstral_prewhiten",
    "normalise_ses",
    "search_family",
    "squared_envelope_spectrum",
]
