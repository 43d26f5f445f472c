"""A stored blob read a block at a time (``model.signal.source.BlockSource``).

A diagnosis worker hands this to ``diagnose`` instead of the whole record: each block
is read from the file into a new array and freed after its spectrum is made, so a long
record costs the worker one block of memory. A memory map would not: every page the
analysis touches stays mapped, and counted in the worker's memory, until the map is
closed. Measured on a 60 s, 48 kHz record: 22 MiB of mapped file pages.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from service.readers._npy import _read_header


class NpyBlocks:
    """The samples of a 1-D ``.npy`` file (format 1.0 or 2.0), read on demand."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        with self.path.open("rb") as f:
            shape, dtype = _read_header(f, "npy", str(self.path))
            self._offset = f.tell()
        if len(shape) != 1:
            raise ValueError(f"{self.path}: not a 1-D numeric array (shape {shape}, {dtype})")
        self.dtype: np.dtype = dtype
        self._n = int(shape[0])

    @property
    def n_samples(self) -> int:
        """The number of samples."""
        return self._n

    def read(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop``, read from the file."""
        if not 0 <= start <= stop <= self._n:
            raise IndexError(f"block {start}:{stop} outside 0:{self._n}")
        count = stop - start
        out = np.fromfile(
            self.path,
            dtype=self.dtype,
            count=count,
            offset=self._offset + start * self.dtype.itemsize,
        )
        if out.size != count:
            raise OSError(f"{self.path}: truncated, {out.size} of {count} samples read")
        return out
