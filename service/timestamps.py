"""The instants the API accepts: aware datetimes that exist in UTC.

``datetime`` spans the years 1-9999 in every time zone, so ``0001-01-01T00:00:00+14:00``
parses but has no UTC form (``astimezone`` raises ``OverflowError``), and the database
columns hold UTC. Every time the API reads (``measured_at``, ``since``, ``until``, the
date in a cursor) goes through :func:`utc_instant`, which names the accepted range.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated

from pydantic import AfterValidator, AwareDatetime

EARLIEST = datetime.min.replace(tzinfo=UTC)
LATEST = datetime.max.replace(tzinfo=UTC)
RANGE_TEXT = (
    f"{EARLIEST.isoformat().replace('+00:00', 'Z')} to {LATEST.isoformat().replace('+00:00', 'Z')}"
)


def utc_instant(value: datetime) -> datetime:
    """``value`` (aware) in UTC; ``ValueError`` naming the range when it has no UTC form."""
    try:
        return value.astimezone(UTC)
    except OverflowError:
        raise ValueError(
            f"{value.isoformat()} is outside the accepted range {RANGE_TEXT} (in UTC)"
        ) from None


# An ISO 8601 time with a zone that exists in UTC; validated to its UTC form.
Instant = Annotated[AwareDatetime, AfterValidator(utc_instant)]
