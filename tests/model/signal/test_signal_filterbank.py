"""The shared band extraction: batched envelopes and the whitened spectrum."""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from model.signal._filterbank import (
    _TAPER_FRACTION,
    _tapered,
    band_envelope,
    band_envelopes,
    band_powers,
    record_spectrum,
    record_spectrum_of_buffer,
    whitened_spectrum,
)
from model.signal.kurtogram import tree_bands
from model.signal.whitening import cepstral_prewhiten

FS = 12_000.0


def test_batched_envelopes_equal_one_band_at_a_time(rng: np.random.Generator) -> None:
    # An awkward length (zero padding) and the bands of a tree, whose levels batch.
    spec = record_spectrum(rng.standard_normal(24_011), FS)
    bands = [(lo, hi) for _lv, lo, hi in tree_bands(FS, min_bandwidth_hz=400.0)]
    reach = [min(300.0 + 10.0 * i, hi - lo) for i, (lo, hi) in enumerate(bands)]
    batched = list(band_envelopes(spec, bands, max_cyclic_hz=reach))
    assert len(batched) == len(bands)
    for band, r, env in zip(bands, reach, batched, strict=True):
        one = band_envelope(spec, band, max_cyclic_hz=r)
        assert env.fs_hz == one.fs_hz
        assert env.band_hz == one.band_hz
        np.testing.assert_array_equal(env.envelope, one.envelope)


def test_envelope_power_is_re2_plus_im2(rng: np.random.Generator) -> None:
    env = band_envelope(record_spectrum(rng.standard_normal(6_000), FS), (1_000.0, 2_000.0))
    c = env.envelope
    np.testing.assert_array_equal(env.power(), c.real**2 + c.imag**2)


def test_band_envelope_of_a_tone_is_its_analytic_amplitude() -> None:
    n = 12_000
    t = np.arange(n) / FS
    x = 0.7 * np.cos(2 * np.pi * 2_000.0 * t)
    env = band_envelope(record_spectrum(x, FS), (1_500.0, 2_500.0))
    np.testing.assert_allclose(np.abs(env.envelope), 0.7, rtol=1e-9)


def test_whitened_spectrum_is_unit_magnitude_times_sqrt_n(rng: np.random.Generator) -> None:
    x = rng.standard_normal(4_096)  # a fast length: no zero padding
    raw = record_spectrum(x, FS)
    white = whitened_spectrum(raw)
    assert white.bins[0] == 0.0
    np.testing.assert_allclose(np.abs(white.bins[1:]), np.sqrt(raw.n_fft), rtol=1e-12)
    # The spectrum of the record whitened in the time domain, up to its scale.
    ref = record_spectrum(cepstral_prewhiten(x), FS).bins[1:]
    ref = ref * (np.sqrt(raw.n_fft) / np.abs(ref).mean())
    np.testing.assert_allclose(white.bins[1:], ref, rtol=0, atol=1e-9 * np.sqrt(raw.n_fft))


def test_whitened_spectrum_floors_bins_far_below_the_median(
    rng: np.random.Generator,
) -> None:
    n_fft = sfft.next_fast_len(4_096, real=True)
    bins = rng.standard_normal(n_fft // 2 + 1) + 1j * rng.standard_normal(n_fft // 2 + 1)
    bins[100:110] = 0.0  # the round trip leaves them ~1e-16, far below 1e-12 of the median
    raw = record_spectrum(sfft.irfft(bins, n=n_fft), FS)
    white = whitened_spectrum(raw)
    mag = np.abs(raw.bins)
    floor = 1e-12 * np.median(mag)
    expected = raw.bins / np.maximum(mag, floor) * np.sqrt(raw.n_fft)
    np.testing.assert_allclose(white.bins[1:], expected[1:], rtol=1e-12, atol=0)
    # Held down by the floor instead of raised to sqrt(N) like the others.
    assert np.all(np.abs(white.bins[100:110]) < 1e-2 * np.sqrt(raw.n_fft))


def test_band_powers_are_the_batched_envelopes_squared(rng: np.random.Generator) -> None:
    spec = record_spectrum(rng.standard_normal(24_011), FS)
    bands = [(lo, hi) for _lv, lo, hi in tree_bands(FS, min_bandwidth_hz=400.0)]
    envelopes = list(band_envelopes(spec, bands, max_cyclic_hz=300.0))
    powers = list(band_powers(spec, bands, max_cyclic_hz=300.0))
    assert len(powers) == len(envelopes)
    for env, band in zip(envelopes, powers, strict=True):
        assert (band.fs_hz, band.band_hz) == (env.fs_hz, env.band_hz)
        np.testing.assert_array_equal(band.power, env.power())


def test_piecewise_taper_is_bit_identical_to_a_whole_band_taper(
    rng: np.random.Generator,
) -> None:
    # The raised-cosine taper as one array, the way the bands were once weighted.
    for n in (2, 9, 10, 11, 1_001, 40_000):
        scale = 2.0 / 48_000
        n_taper = int(n * _TAPER_FRACTION)
        w = np.full(n, scale)
        if n_taper:
            ramp = (0.5 - 0.5 * np.cos(np.pi * (np.arange(n_taper) + 0.5) / n_taper)) * scale
            w[:n_taper], w[n - n_taper :] = ramp, ramp[::-1]
        band = rng.standard_normal(n) + 1j * rng.standard_normal(n)
        band.real[::7] = -0.0
        for start, stop in ((0, n // 2), (n // 2, n), (0, n)):
            out = np.empty(stop - start, dtype=complex)
            _tapered(band, start, stop, scale, out=out)
            expected = band[start:stop] * w[start:stop]
            np.testing.assert_array_equal(out.view(np.int64), expected.view(np.int64))


def test_spectrum_of_a_buffer_and_in_place_whitening_change_no_number(
    rng: np.random.Generator,
) -> None:
    x = rng.standard_normal(24_011)
    spec = record_spectrum(x, FS)
    buf = np.empty(spec.n_fft)
    buf[: x.size] = x
    in_buf = record_spectrum_of_buffer(buf, x.size, FS)
    assert (in_buf.n_fft, in_buf.n_samples) == (spec.n_fft, spec.n_samples)
    np.testing.assert_array_equal(in_buf.bins, spec.bins)
    white = whitened_spectrum(spec)
    in_place = whitened_spectrum(in_buf, overwrite=True)
    assert in_place.bins is in_buf.bins
    np.testing.assert_array_equal(in_place.bins, white.bins)


def test_a_band_up_to_nyquist_reports_an_edge_at_most_fs_over_two() -> None:
    # 155538 samples at 51.2 kHz: an FFT of 156250 points, whose top bin index times
    # fs / n rounds above 25600 Hz; the reported edge must still pass as a band
    from model._validate import band

    fs = 51_200.0
    spec = record_spectrum(np.random.default_rng(0).standard_normal(155_538), fs)
    env = band_envelope(spec, (12_800.0, fs / 2))
    assert env.band_hz[1] <= fs / 2
    assert band("band_hz", env.band_hz, fs_hz=fs) == env.band_hz
