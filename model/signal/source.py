"""Records read a block at a time.

A diagnosis analyses a long record in blocks (``bandselect.record_blocks``), so it
never needs the whole record as float64 in memory: a :class:`BlockSource` (a file
read on demand, say) gives its length and any block, and an array is converted one
block at a time. Either way :class:`RecordSource` checks what it hands out: 1-D,
long enough, finite.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Protocol, TypeVar, runtime_checkable

import numpy as np

from model._validate import _finite_1d, real_1d, signal_1d
from model.errors import ParameterError

T = TypeVar("T")


@runtime_checkable
class BlockSource(Protocol):
    """A 1-D record that need not be held in memory: its length and any block of it."""

    @property
    def n_samples(self) -> int:
        """The number of samples."""
        ...

    def read(self, start: int, stop: int) -> np.ndarray:
        """Samples ``start:stop`` (0 <= start < stop <= n_samples), any real dtype."""
        ...


class RecordSource:
    """A record as checked float64 blocks, from an array or a :class:`BlockSource`.

    An array is checked whole at once (shape, length, finite) without a float64 copy
    of it; a block source is checked block by block as it is read, and every sample
    of it is read once by :meth:`check_rest` at the latest.
    """

    def __init__(
        self, name: str, samples: np.ndarray | BlockSource, *, min_length: int = 16
    ) -> None:
        self.name = name
        self._source: BlockSource | None = None
        self._array: np.ndarray | None = None
        if isinstance(samples, BlockSource):
            n = int(samples.n_samples)
            self._source = samples
        else:
            self._array = real_1d(name, samples, min_length=min_length)
            n = self._array.size
        if n < min_length:
            raise ParameterError(f"{name} must hold at least {min_length} samples, got {n}")
        self.n_samples = n
        self._read_to = 0  # a block source: every sample before this one was checked
        # called with every block handed out (record quality checks)
        self.observers: list[Callable[[np.ndarray], None]] = []
        self._head_wanted = 0
        self._head: np.ndarray | None = None

    def block(self, start: int, stop: int, *, out: np.ndarray | None = None) -> np.ndarray:
        """Samples ``start:stop`` as a finite 1-D float64 array.

        With ``out`` (float64, shape ``(stop - start,)``) the samples are written there
        and ``out`` is returned: a caller that needs them in a buffer of its own (an FFT's,
        say) then holds no second float64 copy of the block.
        """
        if not 0 <= start < stop <= self.n_samples:
            raise ParameterError(f"{self.name}: block {start}:{stop} outside 0:{self.n_samples}")
        if out is not None and (out.dtype != np.float64 or out.shape != (stop - start,)):
            raise ParameterError(
                f"{self.name}: out must be float64 of shape ({stop - start},), "
                f"got {out.dtype} {out.shape}"
            )
        if self._array is not None:
            block = _float64_block(self._array[start:stop], out)
            for observe in self.observers:
                observe(block)
            return block
        assert self._source is not None
        read = _checked_read(self.name, self._source.read(start, stop))
        if read.size != stop - start:
            raise ParameterError(
                f"{self.name}: block {start}:{stop} read {read.size} samples, "
                f"expected {stop - start}"
            )
        out = _float64_block(read, out)
        del read  # a narrower read is freed before the block is used
        if start <= self._read_to:
            self._read_to = max(self._read_to, stop)
        if start == 0 and self._head_wanted and self._head is None:
            self._head = out[: self._head_wanted].copy()
        for observe in self.observers:
            observe(out)
        return out

    def keep_head(self, n: int) -> None:
        """Keep a copy of the first ``n`` samples when block 0 is read (see :meth:`head`)."""
        self._head_wanted = max(int(n), 0)

    def head(self, n: int) -> np.ndarray:
        """The first ``n`` samples (fewer if the first block read was shorter), float64.

        From the array, or from the copy :meth:`keep_head` asked for: a block source
        is not read a second time.
        """
        if self._array is not None:
            return np.asarray(self._array[: min(n, self.n_samples)], dtype=np.float64)
        if self._head is None:
            raise ParameterError(f"{self.name}: no head kept (call keep_head before reading)")
        return self._head[:n]

    def check_rest(self) -> None:
        """Read and check the samples no block has covered (a block source's tail)."""
        if self._source is not None and self._read_to < self.n_samples:
            self.block(self._read_to, self.n_samples)


def _float64_block(samples: np.ndarray, out: np.ndarray | None) -> np.ndarray:
    """``samples`` as float64: in ``out`` when given (and ``out`` returned), else a new
    array (or ``samples`` itself when already float64)."""
    if out is None:
        return np.asarray(samples, dtype=np.float64)
    np.copyto(out, samples, casting="unsafe")
    return out


def _checked_read(name: str, samples: object) -> np.ndarray:
    """A block source's samples as a finite 1-D real array, in their own dtype when it
    converts to float64 exactly (float16, float32, float64), else as float64."""
    arr = np.asarray(samples)
    if arr.dtype.kind == "f" and arr.dtype.itemsize <= 8:
        return _finite_1d(name, arr, 1)
    return signal_1d(name, arr, min_length=1)


def prepended(first: T, rest: Iterator[T]) -> Iterator[T]:
    """``first``, then ``rest``; unlike ``itertools.chain([first], rest)``, which keeps
    its arguments to the end, it lets go of ``first`` once ``first`` is taken (a block
    spectrum held for nothing while the next ones are made)."""
    held = [first]
    del first
    yield held.pop()
    yield from rest
