"""Signature libraries shared by the processes of one evaluation, on a directory.

``DirectorySignatureStore`` is a ``model.diagnosis.signatures.SignatureStore``: one JSON
file a speed node, written whole and renamed into place, so a reader never sees half a
node. Its ``building(key)`` holds an exclusive ``flock`` on the key's lock file while a
node is looked up and, if missing, simulated: the first worker that needs a bearing's
node simulates it, the others wait for it and read it.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from service.files import replacing


class DirectorySignatureStore:
    """Signature nodes as files under ``root`` (created if missing)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str, suffix: str) -> Path:
        return self.root / (hashlib.sha256(key.encode()).hexdigest()[:32] + suffix)

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored node for ``key``, or ``None``."""
        try:
            value: dict[str, Any] = json.loads(self._path(key, ".json").read_text())
        except FileNotFoundError:
            return None
        return value

    def put(self, key: str, value: dict[str, Any]) -> None:
        """Store ``value`` under ``key`` (atomically: a temporary file renamed)."""
        with replacing(self._path(key, ".json")) as out:
            json.dump(value, out)

    @contextlib.contextmanager
    def building(self, key: str) -> Iterator[None]:
        """Hold the key's lock: one process at a time looks the node up or builds it."""
        with open(self._path(key, ".lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)
