"""The record-quality checks of one block: their numbers, in one scratch copy."""

from __future__ import annotations

import tracemalloc

import numpy as np

from model.signal.quality import QualityMonitor, _longest_run

FS = 12_000.0


def _reference_longest_run(x: np.ndarray) -> int:
    """The longest run of equal samples, from the differences (the direct way)."""
    if x.size < 2:
        return int(x.size)
    change = np.flatnonzero(np.diff(x) != 0)
    return int(np.max(np.diff(np.concatenate(([-1], change, [x.size - 1])))))


def test_longest_run_by_chunks_is_the_direct_one(rng: np.random.Generator) -> None:
    for n in (1, 2, 3, 100, 2**16, 2**16 + 1, 2**16 + 2, 200_003):
        x = np.round(rng.standard_normal(n) * 2.0)
        if n > 50:
            x[n // 2 - 40 : n // 2 + 3] = 7.0  # a run across a chunk's edge, for 2**17
            x[-9:] = x[-10]  # a run to the end
        assert _longest_run(x) == _reference_longest_run(x)
    assert _longest_run(np.zeros(2**16 + 5)) == 2**16 + 5


def test_a_blocks_checks_hold_one_scratch_copy_and_leave_it_unchanged(
    rng: np.random.Generator,
) -> None:
    block = rng.standard_normal(400_000)
    block[1000:1040] = 0.0  # a stuck run
    block[5000] = 80.0  # a spike
    kept = block.copy()
    monitor = QualityMonitor(fs_hz=FS)
    monitor(block[:1000])  # warm the code paths
    tracemalloc.start()
    try:
        monitor(block)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # one scratch of the block's length and a boolean mask, not a copy per check
    assert peak < 1.6 * block.nbytes
    np.testing.assert_array_equal(block, kept)
    assert monitor._longest_run == 40 and monitor._spikes == 1
    assert monitor._abs_min_nonzero == float(np.min(np.abs(block[block != 0])))
