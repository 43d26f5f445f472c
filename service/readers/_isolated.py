"""Decode a record in a child process that can read nothing but the record.

The decoders of the self-describing formats (npz, WAV, CSV, MAT, JSON, and HDF5 above
all: an HDF5 file may name other files to read, and libhdf5 is a large C library) run in
a short-lived Python child per record. The child imports every
decoder and decodes a small file of each kind, so that nothing is loaded later; then it
locks itself down before it reads a byte of the record:

* every descriptor but its three pipes is closed and ``RLIMIT_NOFILE`` is 0, so no file,
  socket or pipe can be opened (``open``, ``dlopen``, ``mmap`` of a file all need one);
* run as root, it becomes ``nobody`` (no capability to raise the limits again), with
  ``PR_SET_NO_NEW_PRIVS``; it can start no process (``RLIMIT_NPROC`` 0), write no file
  (``RLIMIT_FSIZE`` 0) and its working directory is an empty directory;
* its address space and CPU time are bounded (``RLIMIT_AS``, ``RLIMIT_CPU``), and the
  parent kills it past a wall-clock timeout.

It then reads the request and the record's bytes from stdin and writes one JSON line
and the samples (in their ``sample_dtype``) to stdout, which the parent copies to a
temporary file a chunk at a time: the server never holds a record whole, whatever its
format.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import weakref
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import IO, Any, BinaryIO

import numpy as np

from service.readers._base import (
    SAMPLE_DTYPES,
    DecodedRecord,
    Input,
    ReaderError,
    StreamedRecord,
    TooManyBytes,
    TooManySamples,
    _stream_values,
)

_CHUNK_BYTES = 1 << 20
# The reply's first line (what the record is) is JSON; longer than this is not ours.
_MAX_REPLY_LINE = 1 << 20
# A record's metadata (column names, ...) longer than this comes back truncated.
_MAX_METADATA_CHARS = 64 * 1024
_NOBODY = 65534
_PR_SET_NO_NEW_PRIVS = 38

_CHILD_MAIN = "import sys; from service.readers._child import main; sys.exit(main(sys.argv[1:]))"
# True in the child: the decoders run here instead of starting another child.
INSIDE = False


class DecodeLimit(ReaderError):
    """Decoding the record needs more memory or time than the decoder is given (413)."""


@dataclass(frozen=True)
class Limits:
    """What one decoder child may use: address space beyond its imports, CPU and wall time."""

    memory_bytes: int = 2 << 30
    cpu_s: int = 60
    wall_s: float = 120.0


# --- the parent side ---------------------------------------------------------------------


def _child_env() -> dict[str, str]:
    package_root = str(Path(__file__).resolve().parents[2])
    path = os.pathsep.join(p for p in (package_root, os.environ.get("PYTHONPATH")) if p)
    return {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "PYTHONPATH": path,
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONHASHSEED": "random",
        # one thread: the limits are per process, and the decoders need no BLAS threads
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "MALLOC_ARENA_MAX": "1",
        "HDF5_PLUGIN_PATH": "",
    }


def _feed(stdin: IO[bytes], request: bytes, source: Input) -> None:
    """Write the request and the record to the child; it may stop reading (refused, died)."""
    with contextlib.suppress(BrokenPipeError, OSError, ValueError):
        stdin.write(request)
        with source.open() as f:
            while chunk := f.read(_CHUNK_BYTES):
                stdin.write(chunk)
    with contextlib.suppress(BrokenPipeError, OSError):
        stdin.close()


def _copy_samples(stdout: IO[bytes], n_bytes: int, spool_dir: Path | None) -> BinaryIO:
    out = tempfile.TemporaryFile(prefix="decoded-", dir=spool_dir)
    left = n_bytes
    while left:
        chunk = stdout.read(min(left, _CHUNK_BYTES))
        if not chunk:
            out.close()
            raise RuntimeError(f"the decoder process stopped with {left} bytes of samples unsent")
        out.write(chunk)
        left -= len(chunk)
    out.seek(0)
    return out  # type: ignore[return-value]


def _failure(reply: dict[str, Any], fmt: str) -> Exception:
    kind, message = reply.get("error"), str(reply.get("message", ""))
    if kind == "too_many_samples":
        return TooManySamples(
            message,
            source_format=fmt,
            n_samples=int(reply["n_samples"]),
            max_samples=int(reply["max_samples"]),
        )
    if kind == "too_many_bytes":
        return TooManyBytes(message, source_format=fmt)
    if kind == "reader":
        return ReaderError(message, source_format=reply.get("source_format") or fmt)
    if kind == "unsupported":
        from service.readers._base import UnsupportedFormat

        return UnsupportedFormat(message, source_format=fmt)
    if kind == "memory":
        return DecodeLimit(
            f"{fmt}: decoding the record needs more memory than the decoder is given",
            source_format=fmt,
        )
    return RuntimeError(f"the {fmt} decoder process failed: {message}")


def _died(status: int, fmt: str, limits: Limits, timed_out: bool) -> ReaderError:
    if timed_out or status in (-signal.SIGXCPU, -signal.SIGKILL):
        return DecodeLimit(
            f"{fmt}: decoding the record takes longer than the decoder is given "
            f"({limits.cpu_s} s of CPU, {limits.wall_s:g} s)",
            source_format=fmt,
        )
    # a decoder that crashes (libhdf5 on a crafted file, an allocation that failed where
    # Python cannot raise) was undone by its input
    return ReaderError(
        f"{fmt}: the file cannot be decoded (its decoder ended with status {status})",
        source_format=fmt,
    )


def decode_isolated(
    source: Input,
    fmt: str,
    *,
    dtype: Any = None,
    channel: str | int | None = None,
    max_samples: int | None = None,
    max_bytes: int | None = None,
    limits: Limits | None = None,
    spool_dir: Path | None = None,
) -> StreamedRecord:
    """Decode ``source`` as ``fmt`` in a locked-down child; its samples in a temporary file.

    The errors are those of the decoder (``ReaderError`` and its subclasses, raised here
    as they were in the child), and ``DecodeLimit`` when the child runs out of memory or
    time. The returned record reads its samples (float16, float32 or float64, as the
    decoder kept them) from a temporary file in ``spool_dir`` (unlinked already; it goes
    with the record).
    """
    limits = limits or Limits()
    request = json.dumps(
        {
            "fmt": fmt,
            "dtype": None if dtype is None else str(dtype),
            "channel": channel,
            "max_samples": max_samples,
            "max_bytes": max_bytes,
            "size": source.size,
        }
    ).encode()
    empty = tempfile.mkdtemp(prefix="bcm-decoder-")  # the child's working directory
    process = subprocess.Popen(
        [
            sys.executable,
            "-c",
            _CHILD_MAIN,
            fmt,
            str(limits.memory_bytes),
            str(limits.cpu_s),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        cwd=empty,
        env=_child_env(),
        close_fds=True,
    )
    assert process.stdin is not None and process.stdout is not None
    expired = threading.Event()

    def expire() -> None:
        expired.set()
        process.kill()

    timer = threading.Timer(limits.wall_s, expire)
    timer.daemon = True
    timer.start()
    feeder = threading.Thread(
        target=_feed, args=(process.stdin, request + b"\n", source), daemon=True
    )
    feeder.start()
    try:
        line = process.stdout.readline(_MAX_REPLY_LINE)
        reply = json.loads(line) if line.endswith(b"\n") else None
        samples = None
        if reply is not None and reply.get("ok"):
            dtype = SAMPLE_DTYPES[reply["dtype"]]
            samples = _copy_samples(
                process.stdout, int(reply["n_samples"]) * dtype.itemsize, spool_dir
            )
        process.stdout.close()
        status = process.wait()
    except BaseException:
        process.kill()
        process.wait()
        raise
    finally:
        timer.cancel()
        feeder.join()
        shutil.rmtree(empty, ignore_errors=True)
    if reply is None or (samples is None and "error" not in reply) or expired.is_set():
        if samples is not None:
            samples.close()
        raise _died(status, fmt, limits, expired.is_set())
    if samples is None:
        raise _failure(reply, fmt)
    n_samples = int(reply["n_samples"])
    record = StreamedRecord(
        n_samples=n_samples,
        fs_hz=reply["fs_hz"],
        rpm=reply["rpm"],
        source_format=reply["source_format"],
        dtype=dtype,
        read_chunks=partial(
            _stream_values,
            Input(fileobj=samples),
            offset=0,
            dtype=dtype,
            to=dtype,
            count=n_samples,
            fmt=reply["source_format"],
            what="samples",
        ),
        channel=reply["channel"],
        metadata=reply["metadata"],
    )
    weakref.finalize(record, samples.close)  # the file goes with the record
    return record


# --- the child side ----------------------------------------------------------------------


def _warm_up_inputs(fmt: str) -> list[bytes]:
    """Small files of ``fmt`` (good and bad) whose decoding loads every module it needs."""
    x = np.linspace(-1.0, 1.0, 64)
    if fmt == "mat":
        import h5py

        image = io.BytesIO()
        with h5py.File(image, "w") as h5:
            h5.create_dataset("X1_DE_time", data=x[:, None], compression="gzip", shuffle=True)
            h5["X1_DE_time"].attrs["MATLAB_class"] = np.bytes_(b"double")
            h5["fs"] = np.array([[1000.0]])
        return [image.getvalue(), b"\x89HDF\r\n\x1a\n" + b"\0" * 64, b"MATLAB 5.0 MAT-file"]
    if fmt == "npz":
        archive = io.BytesIO()
        np.savez_compressed(archive, signal=x, fs=np.array(1000.0))
        return [archive.getvalue(), b"PK\x03\x04"]
    if fmt == "wav":
        from scipy.io import wavfile

        wav = io.BytesIO()
        wavfile.write(wav, 1000, (x * 1000).astype(np.int16))
        return [wav.getvalue(), b"RIFF"]
    if fmt == "csv":
        rows = b"".join(b"%d,%g\n" % (i, v) for i, v in enumerate(x))
        return [b"# fs_hz = 1000\ntime,signal\n" + rows, b"a;b\n1;x\n", b"1\n2,5\n"]
    if fmt == "json":
        return [json.dumps({"samples": list(x), "fs_hz": 1000}).encode(), b"[1, 2, null]"]
    return []


# Every codec a decoder may meet: json.loads picks UTF-8/16/32 from the bytes, CSV falls
# back to Latin-1. A codec is imported on first use, which the locked-down child cannot.
_CODECS = (
    "ascii",
    "latin-1",
    "utf-8",
    "utf-8-sig",
    "utf-16",
    "utf-16-le",
    "utf-16-be",
    "utf-32",
    "utf-32-le",
    "utf-32-be",
)


def _warm_up(fmt: str, decoders: Mapping[str, Callable[..., DecodedRecord]]) -> None:
    """Decode small files of ``fmt``, so that every module and library it needs is loaded."""
    for codec in _CODECS:
        "0".encode(codec).decode(codec)

    for data in _warm_up_inputs(fmt):
        with contextlib.suppress(ReaderError):  # the error paths load modules of their own
            decoders[fmt](Input(data=data), dtype=None, channel=None, max_samples=None)
    if fmt == "mat":
        import h5py

        while h5py.h5pl.size():  # no filter plugin is ever looked for
            h5py.h5pl.remove(0)


def lock_down(memory_bytes: int, cpu_s: int) -> None:
    """Leave this process able to use its open pipes, its memory and CPU, and nothing else."""
    os.closerange(3, resource.getrlimit(resource.RLIMIT_NOFILE)[0])
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)
    with open("/proc/self/statm", "rb") as statm:
        mapped_bytes = int(statm.read().split()[0]) * resource.getpagesize()
    if os.geteuid() == 0:
        os.setgroups([])
        os.setgid(_NOBODY)
        os.setuid(_NOBODY)
    for limit, value in (
        (resource.RLIMIT_AS, mapped_bytes + memory_bytes),
        (resource.RLIMIT_CPU, cpu_s),
        (resource.RLIMIT_FSIZE, 0),
        (resource.RLIMIT_CORE, 0),
        (resource.RLIMIT_NPROC, 0),
        (resource.RLIMIT_NOFILE, 0),
    ):
        resource.setrlimit(limit, (value, value))


def _reply(out: BinaryIO, message: dict[str, Any]) -> None:
    out.write(json.dumps(message).encode() + b"\n")


def _read_exactly(stream: BinaryIO, n: int) -> bytes:
    buffer = bytearray(n)
    view, got = memoryview(buffer), 0
    while got < n:
        read = stream.readinto(view[got:])  # type: ignore[attr-defined]
        if not read:
            break
        got += read
    return bytes(buffer[:got]) if got < n else bytes(buffer)


def _serve(
    stdin: BinaryIO, stdout: BinaryIO, decoders: Mapping[str, Callable[..., DecodedRecord]]
) -> None:
    from service.readers._base import UnsupportedFormat

    request = json.loads(stdin.readline(_MAX_REPLY_LINE))
    data = _read_exactly(stdin, int(request["size"]))
    try:
        record: DecodedRecord = decoders[request["fmt"]](
            Input(data=data),
            dtype=request["dtype"],
            channel=request["channel"],
            max_samples=request["max_samples"],
            max_bytes=request["max_bytes"],
        )
    except TooManySamples as exc:
        _reply(
            stdout,
            {
                "error": "too_many_samples",
                "message": str(exc),
                "n_samples": exc.n_samples,
                "max_samples": exc.max_samples,
            },
        )
        return
    except UnsupportedFormat as exc:
        _reply(stdout, {"error": "unsupported", "message": str(exc)})
        return
    except TooManyBytes as exc:
        _reply(stdout, {"error": "too_many_bytes", "message": str(exc)})
        return
    except DecodeLimit:
        _reply(stdout, {"error": "memory"})
        return
    except ReaderError as exc:
        _reply(stdout, {"error": "reader", "message": str(exc), "source_format": exc.source_format})
        return
    except MemoryError:
        _reply(stdout, {"error": "memory"})
        return
    del data
    metadata = record.metadata
    if len(json.dumps(metadata)) > _MAX_METADATA_CHARS:  # e.g. 1024 long column names
        metadata = {"dtype": metadata.get("dtype"), "truncated": True}
    _reply(
        stdout,
        {
            "ok": True,
            "n_samples": record.n_samples,
            "fs_hz": record.fs_hz,
            "rpm": record.rpm,
            "source_format": record.source_format,
            "channel": record.channel,
            "metadata": metadata,
            "dtype": record.dtype.name,
        },
    )
    samples = record.samples
    per_write = _CHUNK_BYTES // samples.dtype.itemsize
    for start in range(0, samples.shape[0], per_write):
        stdout.write(memoryview(samples[start : start + per_write]))
    stdout.flush()


def main(argv: list[str], decoders: Mapping[str, Callable[..., DecodedRecord]]) -> int:
    """The child: warm up, lock down, decode the one record of stdin to stdout."""
    global INSIDE
    INSIDE = True
    fmt, memory_bytes, cpu_s = argv[0], int(argv[1]), int(argv[2])
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    _warm_up(fmt, decoders)
    lock_down(memory_bytes, cpu_s)
    try:
        _serve(stdin, stdout, decoders)  # type: ignore[arg-type]
    except MemoryError:
        with contextlib.suppress(Exception):
            _reply(stdout, {"error": "memory"})  # type: ignore[arg-type]
    except Exception as exc:
        with contextlib.suppress(Exception):
            _reply(stdout, {"error": "bug", "message": f"{type(exc).__name__}: {exc}"})  # type: ignore[arg-type]
    stdout.flush()
    return 0
