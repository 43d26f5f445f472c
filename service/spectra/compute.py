"""The envelope spectrum a client sees: bounded in length, fault lines marked."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from model.errors import ParameterError
from model.signal import squared_envelope_spectrum
from service.errors import Unprocessable

# Cursor families and the key of their fundamental in ``fault_frequencies_hz``.
FAMILY_KEYS: tuple[tuple[str, str], ...] = (
    ("bpfo", "bpfo_hz"),
    ("bpfi", "bpfi_hz"),
    ("bsf", "bsf_hz"),
    ("ftf", "ftf_hz"),
)


@dataclass(frozen=True)
class Marker:
    """Harmonic ``harmonic`` of ``family`` at ``frequency_hz``, read at the nearest bin."""

    family: str
    harmonic: int
    frequency_hz: float
    amplitude: float


@dataclass(frozen=True)
class SpectrumView:
    """A squared envelope spectrum cut at ``max_hz`` and decimated to a bounded length."""

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    band_hz: tuple[float, float]
    fs_hz: float
    resolution_hz: float
    max_hz: float
    decimation: int
    fault_frequencies_hz: dict[str, float]
    markers: tuple[Marker, ...]


def envelope_view(
    samples: np.ndarray,
    *,
    fs_hz: float,
    band_hz: tuple[float, float],
    fault_frequencies_hz: Mapping[str, float | None],
    max_hz: float | None,
    harmonics: int,
    max_points: int,
    whiten: bool = False,
) -> SpectrumView:
    """Squared envelope spectrum of ``samples`` in ``band_hz`` up to ``max_hz``."""
    try:
        ses = squared_envelope_spectrum(samples, fs_hz=fs_hz, band_hz=band_hz, whiten=whiten)
    except ParameterError as exc:
        raise Unprocessable(str(exc)) from exc
    faults = {
        k: float(v)
        for k, v in fault_frequencies_hz.items()
        if v is not None and math.isfinite(float(v))
    }
    extent = float(ses.frequency_hz[-1])
    if max_hz is None:
        # the harmonics asked for of the highest fault frequency, and a little room
        top = max((faults.get(key, 0.0) for _, key in FAMILY_KEYS), default=0.0)
        max_hz = (harmonics + 0.5) * top if top > 0 else extent
    upper = min(float(max_hz), extent)
    keep = ses.frequency_hz <= upper
    freq, amp = ses.frequency_hz[keep], ses.amplitude[keep]
    markers = _markers(freq, amp, faults, harmonics=harmonics, upper_hz=upper)
    freq_out, amp_out, factor = _decimate(freq, amp, max_points)
    return SpectrumView(
        frequency_hz=freq_out,
        amplitude=amp_out,
        band_hz=(float(ses.band_hz[0]), float(ses.band_hz[1])),
        fs_hz=float(fs_hz),
        resolution_hz=ses.resolution_hz,
        max_hz=upper,
        decimation=factor,
        fault_frequencies_hz=faults,
        markers=markers,
    )


def _markers(
    freq: np.ndarray,
    amp: np.ndarray,
    faults: Mapping[str, float],
    *,
    harmonics: int,
    upper_hz: float,
) -> tuple[Marker, ...]:
    out: list[Marker] = []
    if freq.size == 0:
        return ()
    step = float(freq[1] - freq[0]) if freq.size > 1 else 1.0
    for family, key in FAMILY_KEYS:
        f0 = faults.get(key)
        if not f0 or f0 <= 0:
            continue
        for k in range(1, harmonics + 1):
            f = k * f0
            if f > upper_hz:
                break
            i = min(round((f - float(freq[0])) / step), freq.size - 1)
            out.append(Marker(family, k, f, float(amp[i])))
    return tuple(out)


def _decimate(
    freq: np.ndarray, amp: np.ndarray, max_points: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Keep the largest bin of each block: lines survive, the length is bounded."""
    n = freq.size
    if n <= max_points:
        return freq, amp, 1
    factor = math.ceil(n / max_points)
    n_blocks = math.ceil(n / factor)
    padded = np.full(n_blocks * factor, -np.inf)
    padded[:n] = amp
    blocks = padded.reshape(n_blocks, factor)
    best = blocks.argmax(axis=1) + np.arange(n_blocks) * factor
    return freq[best], amp[best], factor
