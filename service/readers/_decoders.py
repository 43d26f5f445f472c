"""The decoder of each format (whole records), for this process and the decoding child."""

from __future__ import annotations

from collections.abc import Callable

from service.readers import _csv, _json, _mat, _npy, _raw, _wav
from service.readers._base import DecodedRecord

Decoder = Callable[..., DecodedRecord]

DECODERS: dict[str, Decoder] = {
    "raw": _raw.decode_raw,
    "npy": _npy.decode_npy,
    "npz": _npy.decode_npz,
    "wav": _wav.decode_wav,
    "csv": _csv.decode_csv,
    "mat": _mat.decode_mat,
    "json": _json.decode_json,
}
