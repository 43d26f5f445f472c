"""MATLAB records: v5 files (our bounds-checked reader, ``_mat5``) and v7.3 files (HDF5).

Variables are listed with their shapes first (the v5 element headers / the HDF5 headers)
and only the chosen ones are read, after the size check. CWRU layout: ``X105_DE_time``,
``X105_FE_time``, ``X105_BA_time`` and ``X105RPM``; ``channel`` is a variable name or
``DE``/``FE``/``BA`` (default: the drive-end series when there is one, else the only 1-D
numeric variable). The speed comes from a ``*RPM`` scalar, the rate from ``fs``/``fs_hz``.
"""

from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from service.readers import _mat5
from service.readers._base import (
    DecodedRecord,
    Input,
    ReaderError,
    check_count,
    check_layout,
    finish,
    positive_number,
)

MAT5_MAGIC = b"MATLAB 5.0 MAT-file"
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
# HDF5 looks for its signature at 0, 512, 1024, ...; MATLAB v7.3 puts a 512-byte header first.
_HDF5_OFFSETS = (0, 512, 1024, 2048)

_NUMERIC_CLASSES = {
    "double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
}  # fmt: skip
_CWRU_CHANNELS = ("DE", "FE", "BA")
_FS_NAMES = ("fs", "fs_hz", "sampling_rate", "sample_rate", "samplerate")
_RPM = re.compile(r"rpm$", re.IGNORECASE)


@dataclass(frozen=True)
class _Variable:
    name: str
    shape: tuple[int, ...]
    numeric: bool
    kind: str  # the MATLAB class, e.g. "double", "char", "complex single"

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def prefix(self) -> str:
        return re.split(r"_|RPM", self.name, maxsplit=1, flags=re.IGNORECASE)[0]


def is_hdf5(head: bytes) -> bool:
    return any(head[o : o + len(HDF5_MAGIC)] == HDF5_MAGIC for o in _HDF5_OFFSETS)


def _cwru_series(series: list[_Variable], channel: str, fmt: str) -> _Variable | None:
    pattern = re.compile(rf"_{channel}_time$", re.IGNORECASE)
    found = [v for v in series if pattern.search(v.name)]
    if len(found) > 1:
        raise ReaderError(
            f"{fmt}: several {channel} series ({', '.join(v.name for v in found)}): "
            "name one with channel",
            source_format=fmt,
        )
    return found[0] if found else None


def _pick_signal(variables: list[_Variable], channel: str | int | None, fmt: str) -> _Variable:
    names = ", ".join(f"{v.name}: {v.kind} {'x'.join(map(str, v.shape))}" for v in variables)
    names = names or "none"
    series = [v for v in variables if v.numeric and v.size > 1]
    if channel is not None:
        wanted = str(channel).strip()
        for matches in (
            lambda v: v.name == wanted,
            lambda v: v.name.lower() == wanted.lower(),
        ):
            found = [v for v in variables if matches(v)]
            if found:
                return found[0]
        if wanted.upper() in _CWRU_CHANNELS:
            chosen = _cwru_series(series, wanted.upper(), fmt)
            if chosen is not None:
                return chosen
        raise ReaderError(f"{fmt}: no variable {wanted!r} (variables: {names})", source_format=fmt)
    chosen = _cwru_series(series, "DE", fmt)
    if chosen is not None:
        return chosen
    if len(series) == 1:
        return series[0]
    if not series:
        raise ReaderError(
            f"{fmt}: no numeric series among the variables ({names})", source_format=fmt
        )
    raise ReaderError(
        f"{fmt}: several series ({', '.join(v.name for v in series)}): choose one with "
        "channel (a variable name, or DE/FE/BA)",
        source_format=fmt,
    )


def _scalars(variables: list[_Variable], signal: _Variable) -> tuple[_Variable | None, ...]:
    single = [v for v in variables if v.numeric and v.size == 1]
    fs = next((v for v in single if v.name.lower() in _FS_NAMES), None)
    rpms = [v for v in single if _RPM.search(v.name)]
    rpm = next((v for v in rpms if v.prefix == signal.prefix), rpms[0] if len(rpms) == 1 else None)
    return fs, rpm


def _select(
    variables: list[_Variable], channel: str | int | None, max_samples: int | None, fmt: str
) -> tuple[_Variable, _Variable | None, _Variable | None]:
    signal = _pick_signal(variables, channel, fmt)
    if not signal.numeric:
        raise ReaderError(
            f"{fmt}: variable {signal.name!r} is not a real numeric array (it is {signal.kind})",
            source_format=fmt,
        )
    what = f"variable {signal.name!r}"
    squeezed = check_layout(signal.shape, np.dtype(np.float64), fmt, what)
    check_count(squeezed[0], max_samples, fmt, what)
    return (signal, *_scalars(variables, signal))  # type: ignore[return-value]


def _assemble(
    arrays: dict[str, np.ndarray],
    signal: _Variable,
    fs: _Variable | None,
    rpm: _Variable | None,
    variables: list[_Variable],
    fmt: str,
    max_samples: int | None,
) -> DecodedRecord:
    fs_hz = None if fs is None else positive_number(arrays[fs.name], fmt, f"variable {fs.name!r}")
    speed = (
        None if rpm is None else positive_number(arrays[rpm.name], fmt, f"variable {rpm.name!r}")
    )
    others = [v.name for v in variables if v.name not in {signal.name, *(arrays)}]
    return finish(
        arrays[signal.name],
        fmt=fmt,
        what=f"variable {signal.name!r}",
        max_samples=max_samples,
        fs_hz=fs_hz,
        rpm=speed,
        channel=signal.name,
        metadata={"other_variables": others},
    )


def _decode_v5(source: Input, channel: str | int | None, max_samples: int | None) -> DecodedRecord:
    fmt = "mat"
    with source.open() as f:
        listing = _mat5.list_variables(f, source.size)
        by_name = {v.name: v for v in listing}
        variables = [_Variable(v.name, v.shape, v.numeric, v.class_name) for v in listing]
        signal, fs, rpm = _select(variables, channel, max_samples, fmt)
        arrays = {v.name: _mat5.read_variable(f, by_name[v.name]) for v in (signal, fs, rpm) if v}
    return _assemble(arrays, signal, fs, rpm, variables, fmt, max_samples)


# The HDF5 filters a record may be stored with: deflate, shuffle, fletcher32, nbit and
# scaleoffset, all built into libhdf5; a user-defined filter would load a plugin.
_BUILTIN_FILTERS = {1, 2, 3, 5, 6}


def _refuse_outside_storage(h5: Any, fmt: str) -> dict[str, Any]:
    """The file's top-level datasets, once none can read anything but this file.

    Soft and external links, external storage, virtual datasets and user-defined filters
    all make libhdf5 read another file (or load a library): such a file is refused
    before any data is read.
    """
    import h5py

    datasets = {}
    for name in h5:
        if name.startswith("#"):
            continue
        link = h5.get(name, getlink=True)
        if not isinstance(link, h5py.HardLink):
            kind = "an external link" if isinstance(link, h5py.ExternalLink) else "a soft link"
            raise ReaderError(
                f"{fmt}: {name!r} is {kind}: links to other objects or files are not followed",
                source_format=fmt,
            )
        item = h5[name]
        if not isinstance(item, h5py.Dataset):
            continue
        plist = item.id.get_create_plist()
        if plist.get_external_count():
            raise ReaderError(
                f"{fmt}: dataset {name!r} keeps its data in external files: only data "
                "stored in the uploaded file is read",
                source_format=fmt,
            )
        if plist.get_layout() == h5py.h5d.VIRTUAL:
            raise ReaderError(
                f"{fmt}: dataset {name!r} is a virtual dataset (its data live in other "
                "files): only data stored in the uploaded file is read",
                source_format=fmt,
            )
        for index in range(plist.get_nfilters()):
            code = plist.get_filter(index)[0]
            if code not in _BUILTIN_FILTERS:
                raise ReaderError(
                    f"{fmt}: dataset {name!r} is stored with HDF5 filter {code}, not one "
                    "built into HDF5 (deflate, shuffle, fletcher32, nbit, scaleoffset)",
                    source_format=fmt,
                )
        datasets[name] = item
    return datasets


def _decode_hdf5(
    source: Input, channel: str | int | None, max_samples: int | None
) -> DecodedRecord:
    """Decode in this process: the isolated decoder's child calls this (``decode_mat``)."""
    import h5py

    fmt = "mat73"
    try:
        with io.BytesIO(source.read()) as f, h5py.File(f, "r", locking=False) as h5:
            datasets = _refuse_outside_storage(h5, fmt)
            variables = []
            for name, item in datasets.items():
                cls = item.attrs.get("MATLAB_class", b"")
                cls = cls.decode() if isinstance(cls, bytes) else str(cls)
                numeric = item.dtype.kind in "fiu" and (not cls or cls in _NUMERIC_CLASSES)
                shape = tuple(int(n) for n in reversed(item.shape))  # MATLAB is column-major
                kind = cls or item.dtype.name
                variables.append(_Variable(name, shape, numeric, kind))
            signal, fs, rpm = _select(variables, channel, max_samples, fmt)
            arrays = {v.name: np.asarray(datasets[v.name][()]) for v in (signal, fs, rpm) if v}
    except (ReaderError, MemoryError):
        raise
    except Exception as exc:  # h5py raises OSError, KeyError, ValueError, ... on damage
        raise ReaderError(f"mat73: unreadable HDF5 file: {exc}", source_format=fmt) from exc
    return _assemble(arrays, signal, fs, rpm, variables, fmt, max_samples)


def decode_mat(
    source: Input, *, channel: str | int | None, max_samples: int | None, **_: Any
) -> DecodedRecord:
    if is_hdf5(source.head(_HDF5_OFFSETS[-1] + len(HDF5_MAGIC))):
        from service.readers import _isolated

        if _isolated.INSIDE:
            return _decode_hdf5(source, channel, max_samples)
        # libhdf5 never runs in a process that can read other files (see _isolated)
        return _isolated.decode_isolated(
            source, "mat", channel=channel, max_samples=max_samples
        ).decode()
    return _decode_v5(source, channel, max_samples)
