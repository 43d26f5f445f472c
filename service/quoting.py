"""How much of a client's input an answer may quote: a bounded part, never all of it."""

from __future__ import annotations

# The most characters of a detail or a message an answer quotes.
MAX_QUOTED_CHARS = 2000


def quoted(text: str, limit: int = MAX_QUOTED_CHARS) -> str:
    """``text``, cut to ``limit`` characters with a note of how many were left out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"
