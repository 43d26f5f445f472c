"""Decoders of accelerometer records: bytes or a file into samples, in the float type the
file stores (float16, float32 or float64) or float64 (integers, scaled PCM, text).

Modules
-------
_base
    ``DecodedRecord``, the errors (``ReaderError`` and its subclasses ``TooManySamples``
    and ``UnsupportedFormat``), the checks every decoder ends with (1-D, non-empty,
    finite, under ``max_samples``) and ``sample_dtype``: which of ``SAMPLE_DTYPES`` a
    record's samples are kept in.
_dispatch
    ``decode_samples``: picks the decoder from the content type, the file name or the
    magic number; ``stream_samples``, the same handing out ``StreamedRecord`` chunks (raw
    and ``.npy`` read from their source a chunk at a time, never whole);
    ``supported_content_types()`` for 415 answers.
_isolated
    ``decode_isolated``: a record decoded in a short-lived child process that can open no
    file and whose memory and time are bounded (``DecoderLimits``; ``DecodeLimit`` past
    them). ``stream_samples`` decodes every format but raw and ``.npy`` there, and HDF5
    is never decoded anywhere else.
_raw, _npy, _wav, _csv, _mat, _json
    Raw little-endian float32/float64; ``.npy``/``.npz`` (headers parsed by hand, never
    ``np.load``, never a pickle); WAV (PCM and float, scipy); CSV/text (numpy, locale-free);
    MATLAB v4/v5 (scipy) and v7.3/HDF5 (h5py); small JSON.

Every failure is a ``ReaderError`` (a ``ValueError``) whose message starts with the format
and says what is wrong.
"""

from service.readers._base import (
    CHUNK_SAMPLES,
    SAMPLE_DTYPES,
    DecodedRecord,
    ReaderError,
    StreamedRecord,
    TooManyBytes,
    TooManySamples,
    UnsupportedFormat,
    sample_dtype,
)
from service.readers._dispatch import (
    decode_samples,
    detect_format,
    stream_samples,
    supported_content_types,
    supported_extensions,
)
from service.readers._isolated import DecodeLimit
from service.readers._isolated import Limits as DecoderLimits

__all__ = [
    "CHUNK_SAMPLES",
    "SAMPLE_DTYPES",
    "DecodeLimit",
    "DecodedRecord",
    "DecoderLimits",
    "ReaderError",
    "StreamedRecord",
    "TooManyBytes",
    "TooManySamples",
    "UnsupportedFormat",
    "decode_samples",
    "detect_format",
    "sample_dtype",
    "stream_samples",
    "supported_content_types",
    "supported_extensions",
]
