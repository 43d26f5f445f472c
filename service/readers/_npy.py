"""NumPy ``.npy`` and ``.npz``: headers parsed and checked before any data is read.

``np.load`` is never called: the header gives dtype and shape, object arrays are refused
(so no pickle can run), and the declared size is checked against ``max_samples`` before a
byte of data is read or decompressed (an npz member cannot inflate into a bomb): the
header's shape must fit in the size the zip declares for its member (which bounds the
decompression), and those sizes count against ``max_bytes`` as if sent uncompressed.
"""

from __future__ import annotations

import math
import zipfile
from typing import IO, Any

import numpy as np

from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    StreamedRecord,
    TooManyBytes,
    check_count,
    check_layout,
    finish,
    positive_number,
)

NPY_MAGIC = b"\x93NUMPY"
ZIP_MAGIC = b"PK\x03\x04"
EMPTY_ZIP_MAGIC = b"PK\x05\x06"

# The arrays of an npz that carry the rate and the speed, not samples.
_FS_NAMES = ("fs", "fs_hz")
_RPM_NAMES = ("rpm",)
# An npz may hold many arrays; reading more headers than this is not a record.
_MAX_MEMBERS = 256


def _read_header(f: IO[bytes], fmt: str, what: str) -> tuple[tuple[int, ...], np.dtype]:
    magic = f.read(len(NPY_MAGIC))
    if magic != NPY_MAGIC:
        raise ReaderError(
            f"{fmt}: {what} is not a .npy array (no {NPY_MAGIC!r} magic string)",
            source_format=fmt,
        )
    try:
        version = tuple(f.read(2))
        if len(version) != 2:
            raise ValueError("it ends inside the magic string")
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f"unsupported format version {version}")
    except Exception as exc:  # numpy raises ValueError, SyntaxError, ... on a bad header
        raise ReaderError(
            f"{fmt}: {what} has a malformed .npy header: {exc}", source_format=fmt
        ) from exc
    if dtype.hasobject:
        raise ReaderError(
            f"{fmt}: {what} holds Python objects (dtype {dtype.str!r}); pickled data is never "
            "loaded",
            source_format=fmt,
        )
    if any(n < 0 for n in shape):
        raise ReaderError(
            f"{fmt}: {what} has a malformed .npy header: negative shape {shape}",
            source_format=fmt,
        )
    return tuple(int(n) for n in shape), dtype


def _read_array(
    f: IO[bytes], shape: tuple[int, ...], dtype: np.dtype, fmt: str, what: str
) -> np.ndarray:
    count = math.prod(shape)
    data = f.read(count * dtype.itemsize)
    _check_complete(count, dtype, len(data), fmt, what)
    return np.frombuffer(data, dtype=dtype, count=count).reshape(shape)


def _check_complete(count: int, dtype: np.dtype, n_following: int, fmt: str, what: str) -> None:
    nbytes = count * dtype.itemsize
    if n_following < nbytes:
        raise ReaderError(
            f"{fmt}: {what} is truncated: header declares {count} values of {dtype.name} "
            f"({nbytes} bytes) but only {n_following} bytes follow",
            source_format=fmt,
        )


def stream_npy(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> StreamedRecord:
    """The header checked (layout, the count limit, every value present), the values read
    a chunk at a time: a 1-D array's data are in order whatever its ``fortran_order``."""
    fmt, what = "npy", "array"
    with source.open() as f:
        shape, dtype = _read_header(f, fmt, what)
        squeezed = check_layout(shape, dtype, fmt, what)
        check_count(squeezed[0], max_samples, fmt, what)
        offset = f.tell()
    n_samples = squeezed[0]
    _check_complete(n_samples, dtype, max(source.size - offset, 0), fmt, what)
    return StreamedRecord.stored(
        source, offset=offset, dtype=dtype, n_samples=n_samples, fmt=fmt, what=what
    )


def decode_npy(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    return stream_npy(source, channel=channel, max_samples=max_samples).decode()


class _Member:
    """One array of an npz, its header read, its data not yet."""

    def __init__(self, archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
        self.archive = archive
        self.info = info
        self.name = info.filename.removesuffix(".npy")
        self.what = f"array {self.name!r}"
        with archive.open(info) as f:
            self.shape, self.dtype = _read_header(f, "npz", self.what)
            self.n_bytes = f.tell() + math.prod(self.shape) * self.dtype.itemsize

    @property
    def is_series(self) -> bool:
        return self.dtype.kind in "fiu" and math.prod(self.shape) > 1

    def read(self) -> np.ndarray:
        with self.archive.open(self.info) as f:
            _read_header(f, "npz", self.what)
            return _read_array(f, self.shape, self.dtype, "npz", self.what)


def _open_zip(f: IO[bytes]) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(f)
    except MemoryError:
        raise
    except Exception as exc:  # BadZipFile, OSError, ValueError, EOFError, ...
        raise ReaderError(f"npz: not a readable zip archive: {exc}", source_format="npz") from exc


def _pick_signal(members: dict[str, _Member], channel: str | int | None) -> _Member:
    names = sorted(members)
    if channel is not None:
        name = str(channel)
        if name not in members:
            raise ReaderError(
                f"npz: no array named {name!r} (arrays: {', '.join(names)})",
                source_format="npz",
            )
        return members[name]
    if "signal" in members:
        return members["signal"]
    series = [m for n, m in members.items() if m.is_series and n not in _FS_NAMES + _RPM_NAMES]
    if len(series) == 1:
        return series[0]
    if not series:
        raise ReaderError(
            f"npz: no array of samples (arrays: {', '.join(names) or 'none'}); store it as "
            "'signal'",
            source_format="npz",
        )
    raise ReaderError(
        f"npz: several arrays ({', '.join(sorted(m.name for m in series))}) and none named "
        "'signal': choose one with channel",
        source_format="npz",
    )


def _scalar(members: dict[str, _Member], names: tuple[str, ...], what: str) -> float | None:
    for name in names:
        if name in members:
            member = members[name]
            if math.prod(member.shape) != 1:
                raise ReaderError(
                    f"npz: {what} array {name!r} must hold one number, has shape {member.shape}",
                    source_format="npz",
                )
            return positive_number(member.read(), "npz", f"{what} array {name!r}")
    return None


def _check_declared(members: list[_Member], max_bytes: int | None) -> None:
    """What the members to be read declare, uncompressed, counts against ``max_bytes``; a
    header must fit in its member (the zip's size bounds what is decompressed)."""
    for member in members:
        if member.n_bytes > member.info.file_size:
            raise ReaderError(
                f"npz: {member.what} is truncated: its header declares {member.n_bytes} "
                f"bytes, the archive says the member holds {member.info.file_size}",
                source_format="npz",
            )
    declared = sum(m.info.file_size for m in members)
    if max_bytes is not None and declared > max_bytes:
        raise TooManyBytes(
            f"npz: {', '.join(m.what for m in members)} declare {declared} bytes uncompressed, "
            f"more than the limit of {max_bytes} bytes",
            source_format="npz",
        )


def decode_npz(
    source: Input,
    *,
    channel: str | int | None,
    max_samples: int | None,
    max_bytes: int | None = None,
    **_: Any,
) -> DecodedRecord:
    with source.open() as f, _open_zip(f) as archive:
        try:
            infos = [i for i in archive.infolist() if i.filename.endswith(".npy")]
            if len(infos) > _MAX_MEMBERS:
                raise ReaderError(
                    f"npz: {len(infos)} arrays, more than the {_MAX_MEMBERS} a record may hold",
                    source_format="npz",
                )
            members = {m.name: m for m in (_Member(archive, i) for i in infos)}
            if not members:
                raise ReaderError("npz: the archive holds no .npy arrays", source_format="npz")
            signal = _pick_signal(members, channel)
            squeezed = check_layout(signal.shape, signal.dtype, "npz", signal.what)
            check_count(squeezed[0], max_samples, "npz", signal.what)
            _check_declared(
                [signal, *(members[n] for n in _FS_NAMES + _RPM_NAMES if n in members)],
                max_bytes,
            )
            fs_hz = _scalar(members, _FS_NAMES, "sampling rate")
            rpm = _scalar(members, _RPM_NAMES, "speed")
            values = signal.read()
        except ReaderError:
            raise
        except MemoryError:
            raise
        except Exception as exc:
            # zipfile raises BadZipFile, zlib/lzma errors, RuntimeError (an encrypted member),
            # NotImplementedError (an unknown compression), EOFError, ... on a damaged archive
            raise ReaderError(f"npz: damaged archive: {exc}", source_format="npz") from exc
    others = sorted(n for n in members if n != signal.name and n not in _FS_NAMES + _RPM_NAMES)
    return finish(
        values,
        fmt="npz",
        what=signal.what,
        max_samples=max_samples,
        fs_hz=fs_hz,
        rpm=rpm,
        channel=signal.name,
        metadata={"other_arrays": others},
    )
