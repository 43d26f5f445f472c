"""Records read a block at a time: the same diagnosis, one block of memory."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from bcm_synthetic import fault_orders_of, impulse_train_record

from model.bearing import get_bearing
from model.diagnosis import diagnose
from model.diagnosis.classify import MAX_BLOCK_SAMPLES
from model.errors import ParameterError
from model.signal.bandselect import record_blocks
from model.signal.source import BlockSource, RecordSource

FS = 12_000.0
BEARING = "6205-2RS JEM SKF"
RPM = 1800.0


class ArrayBlocks:
    """A block source over an array that records every read."""

    def __init__(self, x: np.ndarray) -> None:
        self.x = x
        self.reads: list[tuple[int, int]] = []

    @property
    def n_samples(self) -> int:
        return self.x.size

    def read(self, start: int, stop: int) -> np.ndarray:
        self.reads.append((start, stop))
        return self.x[start:stop].copy()


def _long_outer_record(rng: np.random.Generator) -> np.ndarray:
    return impulse_train_record(
        rng,
        fs_hz=FS,
        duration_s=2.3 * MAX_BLOCK_SAMPLES / FS,
        rate_hz=fault_orders_of(BEARING)["outer"] * RPM / 60.0,
        snr_db=-15.0,
    )


def _diagnose(samples: np.ndarray | BlockSource):
    return diagnose(
        samples,
        fs_hz=FS,
        geometry=get_bearing(BEARING),
        shaft_speed_hz=RPM / 60.0,
        model_matching=False,
    )


def test_block_source_is_read_once_in_bounded_blocks_and_diagnosed_as_the_array(rng) -> None:
    x = _long_outer_record(rng)
    source = ArrayBlocks(x)
    assert isinstance(source, BlockSource)
    from_source, from_array = _diagnose(source), _diagnose(x)
    assert from_array.verdict == "outer"
    assert from_source.to_dict() == from_array.to_dict()
    # consecutive blocks of at most MAX_BLOCK_SAMPLES, then the remainder: every
    # sample read exactly once
    starts = [a for a, _ in source.reads]
    assert starts == sorted(starts)
    assert all(b - a <= MAX_BLOCK_SAMPLES for a, b in source.reads)
    assert sum(b - a for a, b in source.reads) == x.size
    assert source.reads[-1][1] == x.size


def test_float32_record_is_converted_block_by_block_with_the_same_result(rng) -> None:
    x = _long_outer_record(rng).astype(np.float32)
    assert _diagnose(x).to_dict() == _diagnose(x.astype(np.float64)).to_dict()


@pytest.mark.parametrize("where", [0, -1])
def test_non_finite_sample_anywhere_in_a_block_source_is_refused(rng, where: int) -> None:
    # -1: the last sample, in the remainder that no block covers
    x = rng.standard_normal(3 * MAX_BLOCK_SAMPLES + 2)
    x[where] = np.nan
    with pytest.raises(ParameterError, match="finite"):
        _diagnose(ArrayBlocks(x))


@pytest.mark.parametrize("bad", [np.inf, np.nan])
def test_non_finite_array_is_refused_before_any_analysis(rng, bad: float) -> None:
    x = rng.standard_normal(40_000).astype(np.float32)
    x[-1] = bad
    with pytest.raises(ParameterError, match="finite"):
        _diagnose(x)


def test_shape_and_length_are_checked() -> None:
    with pytest.raises(ParameterError, match="1-D"):
        RecordSource("samples", np.zeros((2, 300)))
    with pytest.raises(ParameterError, match="at least 256"):
        RecordSource("samples", ArrayBlocks(np.zeros(255)), min_length=256)
    with pytest.raises(ParameterError, match="outside"):
        RecordSource("samples", np.zeros(300)).block(200, 301)


def test_a_source_that_reads_short_is_an_error() -> None:
    class Short(ArrayBlocks):
        def read(self, start: int, stop: int) -> np.ndarray:
            return super().read(start, stop)[:-1]

    with pytest.raises(ParameterError, match="read 99 samples, expected 100"):
        RecordSource("samples", Short(np.zeros(300))).block(0, 100)


def test_a_block_is_read_into_the_callers_buffer_and_observed_there() -> None:
    x = np.arange(100, dtype=np.float32)
    for samples in (x, ArrayBlocks(x)):
        source = RecordSource("samples", samples)
        seen: list[np.ndarray] = []
        source.observers.append(seen.append)
        out = np.full(30, np.nan)
        block = source.block(10, 40, out=out)
        assert block is out and seen[0] is out
        np.testing.assert_array_equal(out, np.arange(10, 40, dtype=np.float64))
        with pytest.raises(ParameterError, match="out must be float64"):
            source.block(10, 40, out=np.empty(29))


def test_head_of_a_block_source_is_the_copy_kept_as_block_0_was_read() -> None:
    x = np.arange(1000, dtype=np.float32)
    source = RecordSource("samples", ArrayBlocks(x), min_length=16)
    with pytest.raises(ParameterError, match="no head kept"):
        source.head(10)
    source.keep_head(300)
    source.block(0, 500)
    source.block(500, 1000)
    np.testing.assert_array_equal(source.head(200), x[:200])
    assert source.head(400).size == 300  # only what was asked to be kept
    assert RecordSource("samples", x).head(5).tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_a_long_block_source_is_diagnosed_in_a_few_copies_of_one_block(rng) -> None:
    # Each block is read straight into its FFT buffer, checked with one scratch copy,
    # whitened in place and its envelopes squared batch by batch: the arrays a
    # diagnosis allocates (tracemalloc sees numpy's) stay within a few float64 copies
    # of one block, however many blocks the record has.
    x = _long_outer_record(rng).astype(np.float32)
    n_blocks, _ = record_blocks(
        x, fs_hz=FS, shaft_speed_hz=RPM / 60.0, max_samples=MAX_BLOCK_SAMPLES
    )
    assert n_blocks >= 3
    block_bytes = 8 * (x.size // n_blocks)
    _diagnose(ArrayBlocks(x))  # caches (windows, ramps) filled, as in a warm worker
    tracemalloc.start()
    try:
        _diagnose(ArrayBlocks(x))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4.5 * block_bytes
