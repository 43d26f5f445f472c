"""Frequency-domain band extraction shared by the envelope and the kurtogram.

A band is cut out of one real FFT of the whole record and brought to base band
by an inverse FFT of just its bins, twice oversampled so that the squared
envelope (whose spectrum reaches the band width) is not aliased. One forward FFT
serves every band of the kurtogram tree, which is what keeps the tree fast;
``band_envelopes`` also runs the inverse FFTs of a level's bands in one batched
call (pocketfft transforms several rows at once; the numbers are the same).
The filter is circular: the wrap-around between the record's end and start acts
like a transient at both edges, so callers discard ``edge_samples`` at each end.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft

# Share of the band's bins tapered by a raised cosine at each edge: softens the
# sinc ringing of a brick-wall mask, small enough to keep the band's width.
_TAPER_FRACTION = 0.1
# Edge guard, in units of the filter's time constant 1 / bandwidth.
_EDGE_TIME_CONSTANTS = 8.0
# Envelope samples per batched inverse FFT (4 MiB of complex128): batching pays
# for the many short bands of a deep level, and bounds the memory held.
_BATCH_ELEMENTS = 2**18
# Complex samples squared per pass in ``BandEnvelope.power`` (a 128 KiB scratch).
_POWER_CHUNK = 2**13
# Threads for a batch's transforms (pocketfft splits the rows among them, the
# numbers do not change): two halve the wall time of a deep level on a 2-core
# machine; more would only crowd a service that diagnoses records in parallel.
_FFT_WORKERS = 2


@dataclass(frozen=True)
class RecordSpectrum:
    """One-sided FFT of a record, kept to extract many bands from."""

    bins: np.ndarray  # complex, shape (n_fft // 2 + 1,)
    n_fft: int
    n_samples: int
    fs_hz: float

    @property
    def resolution_hz(self) -> float:
        return self.fs_hz / self.n_fft


@dataclass(frozen=True)
class BandEnvelope:
    """Complex envelope of one band, sampled at ``fs_hz``, edges already cut."""

    envelope: np.ndarray  # complex, shape (n,)
    fs_hz: float
    band_hz: tuple[float, float]

    def power(self) -> np.ndarray:
        """Squared envelope ``|c|^2 = re^2 + im^2``, shape (n,).

        Squared on the interleaved float view: contiguous passes, several times
        faster than ``c.real**2 + c.imag**2`` on long bands, the same numbers. The
        squares go through a small scratch buffer a chunk at a time, so that no
        float copy of the whole envelope is made beside the result.
        """
        parts = self.envelope.view(np.float64)
        out = np.empty(self.envelope.size)
        scratch = np.empty(min(2 * _POWER_CHUNK, parts.size))
        for lo in range(0, out.size, _POWER_CHUNK):
            hi = min(lo + _POWER_CHUNK, out.size)
            sq = np.square(parts[2 * lo : 2 * hi], out=scratch[: 2 * (hi - lo)])
            np.add(sq[0::2], sq[1::2], out=out[lo:hi])
        return out


@dataclass(frozen=True)
class BandPower:
    """Squared envelope of one band (``BandEnvelope.power``), sampled at ``fs_hz``."""

    power: np.ndarray  # real, shape (n,)
    fs_hz: float
    band_hz: tuple[float, float]


def record_spectrum(samples: np.ndarray, fs_hz: float) -> RecordSpectrum:
    """FFT of the mean-removed record at a fast length (zero padded)."""
    n = samples.shape[-1]
    n_fft = sfft.next_fast_len(n, real=True)
    return RecordSpectrum(bins=centred_rfft(samples, n_fft), n_fft=n_fft, n_samples=n, fs_hz=fs_hz)


def record_spectrum_of_buffer(buf: np.ndarray, n_samples: int, fs_hz: float) -> RecordSpectrum:
    """``record_spectrum`` of the record in ``buf[:n_samples]``, computed in ``buf``.

    ``buf`` (float64, length ``next_fast_len(n_samples, real=True)``) is overwritten:
    a reader that writes a block straight into it spares the record's own float64
    copy beside the FFT buffer. The same numbers as ``record_spectrum``.
    """
    n_fft = sfft.next_fast_len(n_samples, real=True)
    if buf.dtype != np.float64 or buf.shape != (n_fft,):
        raise ValueError(f"buf must be float64 of shape ({n_fft},), got {buf.dtype} {buf.shape}")
    x = buf[:n_samples]
    np.subtract(x, x.mean(), out=x)
    buf[n_samples:] = 0.0
    bins = sfft.rfft(buf, overwrite_x=True)
    return RecordSpectrum(bins=bins, n_fft=n_fft, n_samples=n_samples, fs_hz=fs_hz)


def centred_rfft(x: np.ndarray, n_fft: int) -> np.ndarray:
    """``rfft(x - mean(x), n_fft)``: one zero-padded buffer, transformed in place."""
    buf = np.empty(n_fft)
    np.subtract(x, x.mean(), out=buf[: x.size])
    buf[x.size :] = 0.0
    return sfft.rfft(buf, overwrite_x=True)


def band_envelope(
    spec: RecordSpectrum, band_hz: tuple[float, float], *, max_cyclic_hz: float | None = None
) -> BandEnvelope:
    """Complex envelope of ``band_hz`` (analytic, base band, amplitude in signal units).

    The squared envelope is free of aliasing below ``max_cyclic_hz`` (default:
    the band width, i.e. everywhere): the rate is band width + that reach.
    """
    return next(band_envelopes(spec, (band_hz,), max_cyclic_hz=max_cyclic_hz))


def band_envelopes(
    spec: RecordSpectrum,
    bands_hz: Sequence[tuple[float, float]],
    *,
    max_cyclic_hz: float | Sequence[float | None] | None = None,
) -> Iterator[BandEnvelope]:
    """``band_envelope`` of each band in turn (the same numbers), batched.

    ``max_cyclic_hz`` is one value for all bands or one per band. Consecutive
    bands of one envelope length (a level of the kurtogram tree) share one
    inverse FFT call, which runs several transforms at once; at most
    ``_BATCH_ELEMENTS`` samples are held per call.
    """
    for batch in _batches(spec, bands_hz, max_cyclic_hz):
        yield from _envelopes(spec, batch)


def band_powers(
    spec: RecordSpectrum,
    bands_hz: Sequence[tuple[float, float]],
    *,
    max_cyclic_hz: float | Sequence[float | None] | None = None,
) -> Iterator[BandPower]:
    """The squared envelope of each band of ``band_envelopes`` in turn (the same numbers).

    A batch's complex envelopes are squared as soon as its inverse FFT is done and
    then freed: while a caller works on one band's squared envelope, only the real
    ones of its batch (half the batch's size) are held, not the complex batch too.
    """
    for batch in _batches(spec, bands_hz, max_cyclic_hz):
        powers = [BandPower(e.power(), e.fs_hz, e.band_hz) for e in _envelopes(spec, batch)]
        powers.reverse()
        while powers:  # each one is let go of by the time the next is handed out
            yield powers.pop()


def _batches(
    spec: RecordSpectrum,
    bands_hz: Sequence[tuple[float, float]],
    max_cyclic_hz: float | Sequence[float | None] | None,
) -> Iterator[list[_BandCut]]:
    """The bands' cuts in runs of one envelope length, at most ``_BATCH_ELEMENTS``
    samples a run (one batched inverse FFT each)."""
    if max_cyclic_hz is None or isinstance(max_cyclic_hz, (int, float, np.number)):
        reaches: Sequence[float | None] = [max_cyclic_hz] * len(bands_hz)
    else:
        reaches = max_cyclic_hz
    cuts = [_band_cut(spec, band, reach) for band, reach in zip(bands_hz, reaches, strict=True)]
    start = 0
    while start < len(cuts):
        n_out = cuts[start].n_out
        rows = max(_BATCH_ELEMENTS // n_out, 1)
        stop = start + 1
        while stop < len(cuts) and stop - start < rows and cuts[stop].n_out == n_out:
            stop += 1
        yield cuts[start:stop]
        start = stop


@dataclass(frozen=True)
class _BandCut:
    """Where one band sits in the record's FFT and in its envelope buffer."""

    i_lo: int
    n_band: int
    n_out: int
    edge: int
    n_keep: int
    fs_env_hz: float


def _band_cut(
    spec: RecordSpectrum, band_hz: tuple[float, float], max_cyclic_hz: float | None
) -> _BandCut:
    lo, hi = band_hz
    df = spec.resolution_hz
    i_lo = max(int(np.ceil(lo / df)), 1)
    i_hi = min(int(np.floor(hi / df)), spec.bins.size - 1)
    n_band = max(i_hi - i_lo + 1, 2)
    n_reach = n_band if max_cyclic_hz is None else min(int(np.ceil(max_cyclic_hz / df)) + 1, n_band)
    n_out = sfft.next_fast_len(n_band + n_reach)
    fs_env = n_out * df
    # Only the span that holds the record, not the zero padding.
    n_keep = round(spec.n_samples * fs_env / spec.fs_hz)
    edge = int(np.ceil(_EDGE_TIME_CONSTANTS * fs_env / max(hi - lo, df)))
    if n_keep - 2 * edge < 16:
        edge = max((n_keep - 16) // 2, 0)
    return _BandCut(i_lo, n_band, n_out, edge, n_keep, fs_env)


def _envelopes(spec: RecordSpectrum, cuts: Sequence[_BandCut]) -> Iterator[BandEnvelope]:
    """Envelopes of bands of one length ``n_out``, one batched inverse FFT."""
    n_out = cuts[0].n_out
    df = spec.resolution_hz
    buf = np.empty((len(cuts), n_out), dtype=np.complex128)
    for row, cut in zip(buf, cuts, strict=True):
        # 2/N for the analytic signal of a real record, in the taper: the inverse
        # FFT then runs unscaled ("forward" norm) and in place.
        scale = 2.0 / spec.n_fft
        # Band centre at zero frequency: positive half first, negative half wrapped.
        i_lo, n_band, half = cut.i_lo, cut.n_band, cut.n_band // 2
        band = spec.bins[i_lo : i_lo + n_band]
        _tapered(band, half, n_band, scale, out=row[: n_band - half])
        _tapered(band, 0, half, scale, out=row[n_out - half :])
        row[n_band - half : n_out - half] = 0.0
    env = sfft.ifft(
        buf, axis=-1, norm="forward", overwrite_x=True, workers=min(len(cuts), _FFT_WORKERS)
    )
    for row, cut in zip(env, cuts, strict=True):
        yield BandEnvelope(
            envelope=row[cut.edge : cut.n_keep - cut.edge],
            fs_hz=cut.fs_env_hz,
            # the top bin may be Nyquist's, whose i * df can round above fs / 2
            band_hz=(cut.i_lo * df, min((cut.i_lo + cut.n_band - 1) * df, spec.fs_hz / 2)),
        )


def _tapered(band: np.ndarray, start: int, stop: int, scale: float, *, out: np.ndarray) -> None:
    """``out = band[start:stop] * w[start:stop]``, ``w`` the band's taper (``_ramp``).

    The taper is ``scale`` but over ``_TAPER_FRACTION`` of the band's bins at each
    edge, where it rises and falls as a raised cosine. Applied a piece at a time
    (the edges by the cached ramp, the rest by ``scale`` itself): each product is
    the one a whole-band taper array gives, and no such array is made or kept.
    """
    n = band.size
    n_taper = int(n * _TAPER_FRACTION)
    ramp = _ramp(n_taper, scale)
    for lo, hi, w in ((0, n_taper, ramp), (n_taper, n - n_taper, None), (n - n_taper, n, ramp)):
        a, b = max(lo, start), min(hi, stop)
        if a >= b:
            continue
        dst = out[a - start : b - start]
        if w is None:
            np.multiply(band[a:b], scale, out=dst)
        elif lo == 0:
            np.multiply(band[a:b], w[a:b], out=dst)
        else:  # the falling edge: the ramp reversed
            np.multiply(band[a:b], w[::-1][a - lo : b - lo], out=dst)


@functools.lru_cache(maxsize=64)
def _ramp(n_taper: int, scale: float) -> np.ndarray:
    """Rising raised-cosine edge of ``n_taper`` bins, times ``scale``."""
    ramp = (0.5 - 0.5 * np.cos(np.pi * (np.arange(n_taper) + 0.5) / n_taper)) * scale
    ramp.setflags(write=False)
    return ramp


def whitened_spectrum(raw: RecordSpectrum, *, overwrite: bool = False) -> RecordSpectrum:
    """Spectrum of the cepstrally pre-whitened record, ``X / |X|``, unit variance.

    Equal to ``record_spectrum(cepstral_prewhiten(x))`` up to the truncation of
    the zero padding, without the two extra FFTs. With ``overwrite`` the bins of
    ``raw`` are whitened in place (``raw`` is then the whitened spectrum's bins):
    no second complex spectrum is held beside it.
    """
    mag = np.abs(raw.bins)
    tiny = np.finfo(float).tiny
    # The floor, a share of the median, is at most that share of the largest
    # magnitude: when no bin but the (zeroed) DC one is below the latter, the
    # floor cannot act and the median is not needed.
    if mag.size > 1 and mag[1:].min() >= 1e-12 * max(float(mag.max()), tiny):
        mag[0] = 1.0
    else:
        np.maximum(mag, 1e-12 * max(float(np.median(mag)), tiny), out=mag)
    # One real gain per bin, sqrt(N) / |X|, then one complex pass.
    gain = np.divide(np.sqrt(raw.n_fft), mag, out=mag)
    bins = np.multiply(raw.bins, gain, out=raw.bins if overwrite else None)
    bins[0] = 0.0
    return RecordSpectrum(bins=bins, n_fft=raw.n_fft, n_samples=raw.n_samples, fs_hz=raw.fs_hz)
