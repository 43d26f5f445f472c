"""A stored blob read a block at a time by the diagnosis workers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from model.signal.source import BlockSource
from service.storage.npy_blocks import NpyBlocks


@pytest.mark.parametrize("dtype", ["<f8", "<f4", "<i2"])
def test_blocks_are_the_saved_samples(tmp_path: Path, dtype: str) -> None:
    x = (np.random.default_rng(3).standard_normal(10_001) * 1000).astype(dtype)
    path = tmp_path / "x.npy"
    np.save(path, x)
    blocks = NpyBlocks(path)
    assert isinstance(blocks, BlockSource)
    assert blocks.n_samples == x.size
    for start, stop in [(0, 1), (0, 10_001), (4_000, 7_123), (10_000, 10_001)]:
        got = blocks.read(start, stop)
        assert got.dtype == x.dtype
        np.testing.assert_array_equal(got, x[start:stop])


def test_version_2_header_is_read(tmp_path: Path) -> None:
    x = np.arange(50.0)
    path = tmp_path / "v2.npy"
    with path.open("wb") as f:
        np.lib.format.write_array(f, x, version=(2, 0))
    np.testing.assert_array_equal(NpyBlocks(path).read(10, 50), x[10:])


def test_not_one_dimensional_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "m.npy"
    np.save(path, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="not a 1-D numeric array"):
        NpyBlocks(path)


def test_truncated_file_and_bad_bounds_are_errors(tmp_path: Path) -> None:
    path = tmp_path / "t.npy"
    np.save(path, np.arange(1000.0))
    blocks = NpyBlocks(path)
    with path.open("r+b") as f:
        f.truncate(path.stat().st_size - 8 * 10)
    with pytest.raises(OSError, match="truncated, 990 of 1000"):
        blocks.read(0, 1000)
    with pytest.raises(IndexError, match="outside"):
        blocks.read(5, 1001)
