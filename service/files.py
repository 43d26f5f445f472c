"""Files replaced whole: a reader sees the old content or the new, never half of either."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def replacing(target: Path, *, binary: bool = False) -> Iterator[IO[Any]]:
    """A file to write ``target``'s new content to: a temporary file beside it, renamed
    over ``target`` when the block ends (removed if the block raises)."""
    text: dict[str, Any] = {} if binary else {"encoding": "utf-8", "newline": ""}
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **text) as out:
            yield out
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
