"""Field types shared by request bodies and query parameters: one rule, one message.

A name is stripped and must keep a character; control characters (NUL above all, which
PostgreSQL cannot store in text) are refused in names and free text alike.
"""

from __future__ import annotations

import unicodedata
from typing import Annotated

from pydantic import AfterValidator, Field, StringConstraints

# The largest radial load any request may give, N.
MAX_LOAD_N = 1e8
_TEXT_CONTROLS = "\t\n\r"


def control_character(value: str, allowed: str = "") -> str | None:
    """The first control character of ``value`` not in ``allowed``, if any."""
    return next(
        (c for c in value if unicodedata.category(c) == "Cc" and c not in allowed),
        None,
    )


def no_control_characters(value: str) -> str:
    found = control_character(value)
    if found is not None:
        raise ValueError(f"must not contain control characters (found U+{ord(found):04X})")
    return value


def _text_controls_only(value: str) -> str:
    found = control_character(value, _TEXT_CONTROLS)
    if found is not None:
        raise ValueError(
            f"must not contain control characters other than tab and newline "
            f"(found U+{ord(found):04X})"
        )
    return value


Name = Annotated[
    str,
    StringConstraints(strip_whitespace=True, min_length=1, max_length=200),
    AfterValidator(no_control_characters),
]
"""A name (asset, point, bearing): 1 to 200 characters once stripped, none a control."""

FreeText = Annotated[str, StringConstraints(max_length=2000), AfterValidator(_text_controls_only)]
"""A description: up to 2000 characters, tab and newline the only controls."""

LoadN = Annotated[
    float,
    Field(gt=0, le=MAX_LOAD_N, allow_inf_nan=False),
]
"""A radial load on a bearing, N: finite, > 0 and at most ``MAX_LOAD_N``."""
