"""Known answers of the averaged display spectra."""

from __future__ import annotations

import numpy as np
import pytest

from model.errors import ParameterError
from model.signal import squared_envelope_spectrum
from model.signal.display import display_spectra

FS_HZ = 48_000.0


def _am_record(duration_s: float, rng: np.random.Generator) -> np.ndarray:
    t = np.arange(int(duration_s * FS_HZ)) / FS_HZ
    carrier = (1.0 + 0.3 * np.cos(2 * np.pi * 107.3 * t)) * np.cos(2 * np.pi * 3500.0 * t)
    return 0.5 * np.sin(2 * np.pi * 100.0 * t) + carrier + 0.1 * rng.standard_normal(t.size)


def _peak(values: np.ndarray, step_hz: float, f_hz: float, bins: int = 3) -> float:
    i = round(f_hz / step_hz)
    return float(values[i - bins : i + bins + 1].max())


def test_amplitude_and_envelope_lines_have_their_known_heights(rng) -> None:
    x = _am_record(30.0, rng)
    spectra = display_spectra(x, fs_hz=FS_HZ, band_hz=(2000.0, 5000.0), segment_s=5.0)
    assert spectra.n_segments == 6
    assert spectra.amplitude_step_hz == pytest.approx(0.2)
    assert _peak(spectra.amplitude, spectra.amplitude_step_hz, 100.0) == pytest.approx(
        0.5, rel=0.01
    )
    # |c|^2 = (1 + m cos)^2 = 1 + 2m cos + (m^2 / 2)(1 + cos 2): lines 2m and m^2 / 2
    assert spectra.envelope is not None
    ses, step = spectra.envelope, spectra.envelope_step_hz
    assert _peak(ses, step, 107.3) == pytest.approx(0.6, rel=0.02)
    assert _peak(ses, step, 214.6) == pytest.approx(0.045, rel=0.05)
    # and the same height as the whole-record squared envelope spectrum of the model
    whole = squared_envelope_spectrum(x, fs_hz=FS_HZ, band_hz=(2000.0, 5000.0))
    assert _peak(ses, step, 107.3) == pytest.approx(
        _peak(whole.amplitude, whole.resolution_hz, 107.3, bins=60), rel=0.02
    )


def test_a_short_record_is_one_segment_and_no_band_no_envelope(rng) -> None:
    x = rng.standard_normal(4000)
    spectra = display_spectra(x, fs_hz=FS_HZ)
    assert spectra.n_segments == 1 and spectra.envelope is None
    assert spectra.amplitude.size == 2001 and spectra.amplitude.dtype == np.float32


def test_rejects_bad_arguments(rng) -> None:
    x = rng.standard_normal(48_000)
    with pytest.raises(ParameterError, match="fs_hz"):
        display_spectra(x, fs_hz=0.0)
    with pytest.raises(ParameterError, match="band_hz"):
        display_spectra(x, fs_hz=FS_HZ, band_hz=(5000.0, 2000.0))
    with pytest.raises(ParameterError, match="too narrow"):
        display_spectra(x, fs_hz=FS_HZ, band_hz=(2000.0, 2001.0))
    with pytest.raises(ParameterError, match="segment_s"):
        display_spectra(x, fs_hz=FS_HZ, segment_s=1e-5)
