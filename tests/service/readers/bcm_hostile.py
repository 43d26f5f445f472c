"""HDF5 files that try to make a reader read other files (for the reader and API tests)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

SECRET = b"secret-line-that-must-never-come-back\n" * 64


def secret_file(tmp_path: Path) -> Path:
    path = tmp_path / "secret.bin"
    path.write_bytes(SECRET)
    return path


def h5_external(target: Path, n_bytes: int) -> bytes:
    """A MAT v7.3-like file whose ``X100_DE_time`` keeps its uint8 data in ``target``."""
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5.create_dataset(
            "X100_DE_time", shape=(n_bytes,), dtype="u1", external=[(str(target), 0, n_bytes)]
        )
        h5["fs"] = np.array([[1000.0]])
    return buffer.getvalue()


def h5_source(tmp_path: Path) -> Path:
    import h5py

    path = tmp_path / "source.h5"
    with h5py.File(path, "w") as h5:
        h5["secret"] = np.frombuffer(SECRET, dtype="u1")
    return path


def h5_virtual(tmp_path: Path) -> bytes:
    import h5py

    n = len(SECRET)
    layout = h5py.VirtualLayout(shape=(n,), dtype="u1")
    layout[:] = h5py.VirtualSource(str(h5_source(tmp_path)), "secret", shape=(n,))
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5.create_virtual_dataset("X100_DE_time", layout, fillvalue=0)
        h5["fs"] = np.array([[1000.0]])
    return buffer.getvalue()


def h5_external_link(tmp_path: Path) -> bytes:
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5["X100_DE_time"] = h5py.ExternalLink(str(h5_source(tmp_path)), "/secret")
        h5["fs"] = np.array([[1000.0]])
    return buffer.getvalue()


def h5_soft_link() -> bytes:
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5["data"] = np.zeros(2000)
        h5["X100_DE_time"] = h5py.SoftLink("/data")
        h5["fs"] = np.array([[1000.0]])
    return buffer.getvalue()


def h5_plugin_filter() -> bytes:
    import h5py

    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as h5:
        h5.create_dataset("X100_DE_time", data=np.zeros(2000), compression="lzf")
        h5["fs"] = np.array([[1000.0]])
    return buffer.getvalue()
