"""A bounds-checked reader of MATLAB v5 files, for numeric arrays only.

``scipy.io.loadmat`` crashes the interpreter (segmentation fault) on some damaged files,
e.g. a data element whose type byte is out of range, so an uploaded file must never reach
it. This reader follows the MAT-File Format reference (MathWorks, "MAT-File Format",
Level 5): it lists the top-level variables from their headers (decompressing only the
first bytes of a compressed one), and reads the data of a chosen variable with every size
checked and decompression bounded by the declared size.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import IO

import numpy as np

from service.readers._base import ReaderError

_FMT = "mat"
HEADER_BYTES = 128

# Data types of the elements (Table 1-1 of the reference).
_MI_MATRIX = 14
_MI_COMPRESSED = 15
_MI_NUMERIC = {
    1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 9: "f8", 12: "i8", 13: "u8",
}  # fmt: skip
# Array classes (Table 1-3): the numeric ones and their dtype; names for the others.
_NUMERIC_CLASSES = {
    6: "f8", 7: "f4", 8: "i1", 9: "u1", 10: "i2", 11: "u2", 12: "i4", 13: "u4", 14: "i8", 15: "u8",
}  # fmt: skip
_CLASS_NAMES = {1: "cell", 2: "struct", 3: "object", 4: "char", 5: "sparse", 16: "function"}
_COMPLEX_FLAG = 0x0800
_LOGICAL_FLAG = 0x0200
# Decompressed bytes needed for a variable's flags, dimensions and name.
_HEADER_PEEK = 4096


@dataclass(frozen=True)
class Mat5Variable:
    name: str
    shape: tuple[int, ...]
    class_name: str
    class_code: int
    numeric: bool
    offset: int  # of the top-level element in the file
    nbytes: int  # of its data, as the tag declares
    compressed: bool


class _Cursor:
    """Sub-elements of a buffer, read with every length checked against what is there."""

    def __init__(self, data: bytes, order: str, what: str) -> None:
        self.data, self.order, self.what, self.pos = data, order, what, 0

    def element(self) -> tuple[int, memoryview]:
        if self.pos + 8 > len(self.data):
            raise ReaderError(f"mat: {self.what}: truncated (a tag is cut off)", source_format=_FMT)
        first, second = np.frombuffer(self.data, f"{self.order}u4", 2, self.pos)
        first, second = int(first), int(second)
        if first >> 16:  # small element: type and size share the first word
            size, mdtype = first >> 16, first & 0xFFFF
            if size > 4:
                raise ReaderError(f"mat: {self.what}: bad small element", source_format=_FMT)
            start, self.pos = self.pos + 4, self.pos + 8
        else:
            mdtype, size = first, second
            start = self.pos + 8
            self.pos = start + size + (-size % 8)
        if start + size > len(self.data):
            raise ReaderError(
                f"mat: {self.what}: truncated (an element declares {size} bytes, "
                f"{len(self.data) - start} remain)",
                source_format=_FMT,
            )
        return mdtype, memoryview(self.data)[start : start + size]

    def numbers(self, expected: str | None = None) -> np.ndarray:
        mdtype, raw = self.element()
        if mdtype not in _MI_NUMERIC:
            raise ReaderError(
                f"mat: {self.what}: unknown data type {mdtype} where numbers were expected",
                source_format=_FMT,
            )
        dtype = np.dtype(_MI_NUMERIC[mdtype]).newbyteorder(self.order)
        if len(raw) % dtype.itemsize:
            raise ReaderError(
                f"mat: {self.what}: {len(raw)} bytes is not a whole number of {dtype.name}",
                source_format=_FMT,
            )
        return np.frombuffer(raw, dtype)


def _byte_order(header: bytes) -> str:
    if len(header) < HEADER_BYTES:
        raise ReaderError(
            f"mat: {len(header)} bytes is too short for a MATLAB v5 file (its header alone is "
            "128 bytes; v4 files are not read)",
            source_format=_FMT,
        )
    order = {b"IM": "<", b"MI": ">"}.get(header[126:128])
    if order is None or int(np.frombuffer(header, f"{order}u2", 1, 124)[0]) != 0x0100:
        raise ReaderError(
            "mat: not a MATLAB v5 file (no v5 header; v4 files are not read) nor v7.3 (HDF5)",
            source_format=_FMT,
        )
    return order


def _inflate(raw: bytes, limit: int, what: str) -> bytes:
    """At most ``limit`` bytes of a zlib stream (a bomb stops at the limit)."""
    try:
        return zlib.decompressobj().decompress(raw, limit)
    except zlib.error as exc:
        raise ReaderError(f"mat: {what}: bad compressed data: {exc}", source_format=_FMT) from exc


def _matrix_header(cursor: _Cursor) -> tuple[int, int, tuple[int, ...], str]:
    """(class, flags, shape, name) from the first sub-elements of a miMATRIX."""
    flags_words = cursor.numbers()
    if flags_words.size < 2:
        raise ReaderError(f"mat: {cursor.what}: bad array flags", source_format=_FMT)
    flags = int(flags_words[0])
    dims = cursor.numbers()
    if dims.size < 2 or dims.size > 32 or np.any(dims < 0):
        raise ReaderError(f"mat: {cursor.what}: bad dimensions {dims.tolist()}", source_format=_FMT)
    _, name_raw = cursor.element()
    name = bytes(name_raw).decode("latin-1").rstrip("\x00")
    return flags & 0xFF, flags, tuple(int(n) for n in dims), name


def _tags(f: IO[bytes], size: int, order: str) -> list[tuple[int, int, int]]:
    """(offset, type, nbytes) of each top-level element, each checked to end in the file."""
    tags = []
    position = HEADER_BYTES
    while position + 8 <= size:
        f.seek(position)
        mdtype, nbytes = (int(v) for v in np.frombuffer(f.read(8), f"{order}u4"))
        end = position + 8 + nbytes
        if end > size:
            raise ReaderError(
                f"mat: truncated file: the data element at byte {position} declares "
                f"{nbytes} bytes, only {size - position - 8} remain",
                source_format=_FMT,
            )
        tags.append((position, mdtype, nbytes))
        position = end if mdtype == _MI_COMPRESSED else end + (-nbytes % 8)
    return tags


def list_variables(f: IO[bytes], size: int) -> list[Mat5Variable]:
    order = _byte_order(f.read(HEADER_BYTES))
    variables = []
    for offset, mdtype, nbytes in _tags(f, size, order):
        if mdtype not in (_MI_MATRIX, _MI_COMPRESSED):
            continue  # e.g. the subsystem data: not a variable
        f.seek(offset + 8)
        what = f"the variable at byte {offset}"
        if mdtype == _MI_COMPRESSED:
            head = _inflate(f.read(min(nbytes, _HEADER_PEEK)), _HEADER_PEEK, what)
            inner = _Cursor(head, order, what)
            inner_type, _ = _peek_tag(inner)
            if inner_type != _MI_MATRIX:
                continue
            inner.pos = 8
        else:
            inner = _Cursor(f.read(min(nbytes, _HEADER_PEEK)), order, what)
        cls, flags, shape, name = _matrix_header(inner)
        numeric = cls in _NUMERIC_CLASSES and not flags & (_COMPLEX_FLAG | _LOGICAL_FLAG)
        class_name = _class_name(cls, flags)
        variables.append(
            Mat5Variable(
                name, shape, class_name, cls, numeric, offset, nbytes, mdtype == _MI_COMPRESSED
            )
        )
    return variables


def _peek_tag(cursor: _Cursor) -> tuple[int, int]:
    if len(cursor.data) < 8:
        raise ReaderError(f"mat: {cursor.what}: truncated compressed data", source_format=_FMT)
    mdtype, nbytes = np.frombuffer(cursor.data, f"{cursor.order}u4", 2)
    return int(mdtype), int(nbytes)


def _class_name(cls: int, flags: int) -> str:
    if flags & _LOGICAL_FLAG:
        return "logical"
    if cls in _NUMERIC_CLASSES:
        name = np.dtype(_NUMERIC_CLASSES[cls]).name
        name = {"float64": "double", "float32": "single"}.get(name, name)
        return f"complex {name}" if flags & _COMPLEX_FLAG else name
    return _CLASS_NAMES.get(cls, f"class {cls}")


def read_variable(f: IO[bytes], variable: Mat5Variable) -> np.ndarray:
    """The data of a numeric variable, in its class's dtype and MATLAB's shape."""
    f.seek(0)
    order = _byte_order(f.read(HEADER_BYTES))
    what = f"variable {variable.name!r}"
    f.seek(variable.offset + 8)
    raw = f.read(variable.nbytes)
    cls_dtype = np.dtype(_NUMERIC_CLASSES[variable.class_code])
    count = math.prod(variable.shape)
    if variable.compressed:
        # The matrix: a tag, flags, dims, name and the data with its tag; all padded.
        limit = 8 + 16 + 8 + 8 * len(variable.shape) + 8 + 64 + 8 + count * 8 + 16
        body = _inflate(raw, limit, what)
        cursor = _Cursor(body, order, what)
        cursor.pos = 8
    else:
        cursor = _Cursor(raw, order, what)
    _matrix_header(cursor)
    values = cursor.numbers()
    if values.size != count:
        raise ReaderError(
            f"mat: {what}: {values.size} values stored for a {'x'.join(map(str, variable.shape))} "
            "array (truncated or damaged)",
            source_format=_FMT,
        )
    # MATLAB may store a double array as smaller integers; the class says what it is.
    if np.can_cast(values.dtype, cls_dtype, "safe"):
        converted = values.astype(cls_dtype, copy=False)
    else:
        # Stored wider than the class (e.g. doubles in an int16 array): only a damaged
        # file does that, and the values must survive the cast unchanged.
        with np.errstate(invalid="ignore", over="ignore"):
            converted = values.astype(cls_dtype)
            intact = np.array_equal(converted.astype(values.dtype), values)
        if not intact:
            raise ReaderError(
                f"mat: {what}: stored values do not fit its class "
                f"{np.dtype(cls_dtype).name} (damaged file)",
                source_format=_FMT,
            )
    return converted.reshape(variable.shape, order="F")
