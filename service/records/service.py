"""Stored records: look one up, list them a page at a time, find their samples.

Storing a record is ``service.ingest``; a record with its diagnosis is
``service.diagnoses``.
"""

from __future__ import annotations

import uuid
from pathlib import Path

from sqlalchemy.orm import Session

from service.config import Settings
from service.errors import NotFound
from service.orm.records import Record
from service.paging import Position, decode_cursor, encode_cursor
from service.records import repository
from service.storage import BlobStore


def get_record(session: Session, org_id: uuid.UUID, record_id: uuid.UUID) -> Record:
    """The record, or 404 (also for another organization's record)."""
    record = repository.get_record(session, org_id, record_id)
    if record is None:
        raise NotFound(f"no record {record_id}")
    return record


def list_records(
    session: Session,
    org_id: uuid.UUID,
    filters: repository.RecordFilters,
    *,
    cursor: str | None,
    limit: int,
) -> tuple[list[Record], str | None]:
    """One page of records, newest measurement first, and the cursor of the next."""
    after = decode_cursor(cursor) if cursor else None
    rows = repository.list_records(session, org_id, filters, after=after, limit=limit + 1)
    page, more = rows[:limit], len(rows) > limit
    next_cursor = encode_cursor(Position(page[-1].measured_at, page[-1].id)) if more else None
    return page, next_cursor


def samples_path(
    session: Session, org_id: uuid.UUID, record_id: uuid.UUID, settings: Settings
) -> tuple[Record, Path]:
    """The record and its stored ``.npy`` file."""
    record = get_record(session, org_id, record_id)
    path = BlobStore(settings.blob_dir).path(record.blob_key)
    if not path.is_file():
        # a row always has its blob; this is a lost disk, not bad input
        raise RuntimeError(f"the samples of record {record.id} are missing at {path}")
    return record, path
