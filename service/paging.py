"""Keyset paging: the sort key of a page's last row, and the opaque cursor that carries it.

Every listing (records, diagnoses, trends, alarms) orders by ``(time, id)`` and pages
strictly after the last row a client saw, so a page never repeats or skips rows inserted
meanwhile.
"""

from __future__ import annotations

import base64
import binascii
import json
import uuid
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Select, and_, or_

from service.errors import Unprocessable
from service.timestamps import utc_instant


@dataclass(frozen=True)
class Position:
    """Sort key of the last row of a page."""

    measured_at: datetime
    id: uuid.UUID


def keyset_page(
    query: Select[Any],
    measured_at: Any,
    id_: Any,
    after: Position | None,
    *,
    newest_first: bool = True,
) -> Select[Any]:
    """Order ``query`` by ``(measured_at, id)`` and keep the rows strictly after ``after``."""
    if after is not None:
        if newest_first:
            beyond = or_(
                measured_at < after.measured_at,
                and_(measured_at == after.measured_at, id_ < after.id),
            )
        else:
            beyond = or_(
                measured_at > after.measured_at,
                and_(measured_at == after.measured_at, id_ > after.id),
            )
        query = query.where(beyond)
    if newest_first:
        return query.order_by(measured_at.desc(), id_.desc())
    return query.order_by(measured_at.asc(), id_.asc())


def encode_cursor(position: Position) -> str:
    """The opaque text a client sends back as ``cursor``."""
    raw = json.dumps([position.measured_at.isoformat(), str(position.id)]).encode()
    return base64.urlsafe_b64encode(raw).decode().rstrip("=")


def decode_cursor(cursor: str) -> Position:
    """The position ``cursor`` stands for; 422 for anything ``encode_cursor`` did not make."""
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4))
        measured_at, row_id = json.loads(raw)
        position = Position(datetime.fromisoformat(measured_at), uuid.UUID(row_id))
    except (binascii.Error, ValueError, TypeError, UnicodeDecodeError) as exc:
        raise Unprocessable(f"cursor {cursor!r} is not a cursor this API returned") from exc
    if position.measured_at.tzinfo is None:
        raise Unprocessable(f"cursor {cursor!r} is not a cursor this API returned")
    try:
        measured_at_utc = utc_instant(position.measured_at)
    except ValueError as exc:
        raise Unprocessable(f"cursor {cursor!r}: {exc}") from None
    return Position(measured_at_utc, position.id)
