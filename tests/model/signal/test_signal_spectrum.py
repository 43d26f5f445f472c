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


def test_a_sinusoid_on_a_bin_reads_its_amplitude_exactly() -> None:
    # the record's own bins k fs / n, and the periodic window's coherent gain divided out
    t = np.arange(1000) / 1000.0
    spec = amplitude_spectrum(0.3 * np.sin(2 * np.pi * 50.0 * t) + 2.0, fs_hz=1000.0)
    assert spec.frequency_hz.size == 501
    assert spec.resolution_hz == pytest.approx(1.0, rel=1e-12)
    assert spec.fs_hz == 1000.0
    assert spec.frequency_hz[50] == pytest.approx(50.0, rel=1e-12)
    assert spec.amplitude[50] == pytest.approx(0.3, rel=1e-9)
    assert spec.amplitude[0] == pytest.approx(0.0, abs=1e-12)  # the mean is removed


def test_amplitude_spectrum_rejects_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="pad_factor must be >= 1, got 0"):
        amplitude_spectrum(np.ones(100), fs_hz=FS, pad_factor=0)
    with pytest.raises(ParameterError, match="pad_factor must be an integer, got True"):
        amplitude_spectrum(np.ones(100), fs_hz=FS, pad_factor=True)
    with pytest.raises(ParameterError, match="fs_hz"):
        amplitude_spectrum(np.ones(100), fs_hz=float("nan"))
    with pytest.raises(ParameterError, match="samples"):
        amplitude_spectrum(np.ones(3), fs_hz=FS)
