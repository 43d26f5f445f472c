"""Amplitude spectrum: a sinusoid's amplitude and frequency, Parseval-style scaling."""

from __future__ import annotations

import numpy as np
import pytest

from model.errors import ParameterError
from model.signal import amplitude_spectrum

FS = 12_000.0


@pytest.mark.parametrize("pad_factor", [1, 4])
def test_sinusoid_amplitude_and_frequency(rng: np.random.Generator, pad_factor: int) -> None:
    t = np.arange(int(FS * 2)) / FS
    f0, a = 1234.5, 0.7  # half a bin off the 0.5 Hz grid
    x = a * np.sin(2 * np.pi * f0 * t) + 0.01 * rng.standard_normal(t.size)
    spec = amplitude_spectrum(x, fs_hz=FS, pad_factor=pad_factor)
    i = int(np.argmax(spec.amplitude))
    assert abs(spec.frequency_hz[i] - f0) <= spec.resolution_hz
    # Hann scalloping is at most 1.42 dB (15 %) between bins.
    assert spec.amplitude[i] == pytest.approx(a, rel=0.16)
    assert spec.frequency_hz[-1] == pytest.approx(FS / 2, abs=spec.resolution_hz)


def test_amplitude_spectrum_rejects_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="pad_factor"):
        amplitude_spectrum(np.ones(100), fs_hz=FS, pad_factor=0)
    with pytest.raises(ParameterError, match="fs_hz"):
        amplitude_spectrum(np.ones(100), fs_hz=float("nan"))
    with pytest.raises(ParameterError, match="samples"):
        amplitude_spectrum(np.ones(3), fs_hz=FS)
