"""Squared envelope spectrum and pre-whitening: known answers and validation."""

from __future__ import annotations

import numpy as np
import pytest
from bcm_synthetic import impulse_train_record

from model.errors import ParameterError
from model.signal import EnvelopeSpectrum, cepstral_prewhiten, squared_envelope_spectrum
from model.signal.envelope import ses_of_power

FS = 12_000.0


def test_ses_of_am_tone_has_line_at_modulation_with_amplitude_a_squared() -> None:
    t = np.arange(int(FS * 4)) / FS
    a, f_mod = 0.5, 37.0
    # squared envelope a^2 (1 + cos) -> line a^2 at f_mod
    x = a * np.sqrt(1 + np.cos(2 * np.pi * f_mod * t)) * np.cos(2 * np.pi * 3000 * t)
    ses = squared_envelope_spectrum(x, fs_hz=FS, band_hz=(2000, 4000))
    assert isinstance(ses, EnvelopeSpectrum)
    i = int(np.argmax(ses.amplitude[5:])) + 5
    assert abs(ses.frequency_hz[i] - f_mod) <= ses.resolution_hz
    assert ses.amplitude[i] == pytest.approx(a**2, rel=0.1)


@pytest.mark.parametrize("whiten", [False, True])
def test_ses_peak_of_impulse_train_within_one_bin(rng: np.random.Generator, whiten: bool) -> None:
    rate = 107.36
    # Slip jitter makes the train cyclostationary; a strictly periodic one is a
    # set of discrete lines, which whitening is meant to remove.
    jitter = 0.01 if whiten else 0.0
    x = impulse_train_record(rng, fs_hz=FS, duration_s=5.0, rate_hz=rate, snr_db=0.0, jitter=jitter)
    ses = squared_envelope_spectrum(x, fs_hz=FS, band_hz=(2000, 4000), whiten=whiten)
    sel = (ses.frequency_hz > 20) & (ses.frequency_hz < 150)
    f_peak = ses.frequency_hz[sel][np.argmax(ses.amplitude[sel])]
    assert abs(f_peak - rate) <= ses.resolution_hz
    assert ses.band_hz[0] == pytest.approx(2000, abs=1) and ses.fs_hz == FS


def test_ses_axis_reaches_band_width(rng: np.random.Generator) -> None:
    ses = squared_envelope_spectrum(rng.standard_normal(6000), fs_hz=FS, band_hz=(1000, 2500))
    assert ses.frequency_hz[-1] <= 1500 + ses.resolution_hz
    assert ses.frequency_hz[-1] > 1400
    assert ses.frequency_hz.shape == ses.amplitude.shape


def test_prewhitening_flattens_spectrum_and_suppresses_tone(rng: np.random.Generator) -> None:
    t = np.arange(int(FS * 2)) / FS
    x = 10 * np.sin(2 * np.pi * 60 * t) + rng.standard_normal(t.size)
    w = cepstral_prewhiten(x)
    spec = np.abs(np.fft.rfft(w))
    i60 = round(60 * t.size / FS)
    assert spec[i60] < 5 * np.median(spec)
    assert w.std() == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fs_hz": -1.0, "band_hz": (1, 2)}, "fs_hz"),
        ({"fs_hz": FS, "band_hz": (3000, 2000)}, "band_hz"),
        ({"fs_hz": FS, "band_hz": (1000, 7000)}, "band_hz"),
        ({"fs_hz": FS, "band_hz": "wide"}, "band_hz"),
    ],
)
def test_ses_rejects_bad_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        squared_envelope_spectrum(np.ones(1000), **kwargs)


def test_ses_rejects_nan_and_2d_samples() -> None:
    x = np.ones(1000)
    x[3] = np.nan
    with pytest.raises(ParameterError, match="samples"):
        squared_envelope_spectrum(x, fs_hz=FS, band_hz=(1, 2))
    with pytest.raises(ParameterError, match="samples"):
        squared_envelope_spectrum(np.ones((2, 100)), fs_hz=FS, band_hz=(1, 2))


def _noise_power(rng: np.random.Generator, n: int) -> np.ndarray:
    """Squared envelope of complex white Gaussian noise: exponential, mean 1."""
    return np.abs(rng.standard_normal(n) + 1j * rng.standard_normal(n)) ** 2 / 2.0


def _scatter_dof(ses) -> float:
    """Degrees of freedom implied by the scatter of noise-only bins: 2 mean^2 / var."""
    p = ses.power[2:]
    return 2.0 * p.mean() ** 2 / p.var()


def test_averaged_ses_leaves_out_a_burst_and_keeps_the_noise_law(rng: np.random.Generator) -> None:
    fs, seg_s = 2_000.0, 0.25
    clean = _noise_power(rng, int(fs * 20.0))
    knocked = clean.copy()
    # One knock: 50 ms a thousand times the noise's power; with 50 % overlap it
    # falls in three segments of 250 ms.
    start = int(fs * 9.1)
    knocked[start : start + 100] *= 1_000.0
    ref = ses_of_power(clean, fs_hz=fs, band_hz=(0.0, fs), segment_s=seg_s)
    got = ses_of_power(knocked, fs_hz=fs, band_hz=(0.0, fs), segment_s=seg_s)
    # The segments the knock touches are left out, no more.
    per_segment = 2.0 / (1.0 + 2.0 * 0.167**2)
    assert ref.dof - 3.1 * per_segment < got.dof < ref.dof - 1.9 * per_segment
    # The bins scatter as the stated dof says (chi2(dof)/dof), the level is the clean one's.
    assert _scatter_dof(got) == pytest.approx(got.dof, rel=0.25)
    assert got.power[2:].mean() == pytest.approx(ref.power[2:].mean(), rel=0.05)


def test_averaged_ses_keeps_a_level_change_many_segments_share(rng: np.random.Generator) -> None:
    fs, seg_s = 2_000.0, 0.25
    n = int(fs * 20.0)
    # The level swings by 3x over the record (load, speed or an intermittent fault).
    level = 1.0 + 0.5 * np.sin(2 * np.pi * 0.2 * np.arange(n) / fs)
    sq = _noise_power(rng, n) * level
    plain = ses_of_power(_noise_power(rng, n), fs_hz=fs, band_hz=(0.0, fs), segment_s=seg_s)
    got = ses_of_power(sq, fs_hz=fs, band_hz=(0.0, fs), segment_s=seg_s)
    assert got.dof == plain.dof
