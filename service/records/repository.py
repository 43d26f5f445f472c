"""Queries over records: look-ups scoped to an organization, and keyset pages ordered by
``(measured_at, id)``, newest first."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import ColumnElement, and_, exists, or_, select
from sqlalchemy.orm import Session, aliased

from service.orm.diagnoses import Diagnosis
from service.orm.records import Record
from service.paging import Position, keyset_page


@dataclass(frozen=True)
class RecordFilters:
    """What ``GET /v1/records`` narrows to; ``None`` means no condition."""

    point_id: uuid.UUID | None = None
    asset_id: uuid.UUID | None = None
    since: datetime | None = None
    until: datetime | None = None
    verdict: str | None = None


def add_record(session: Session, record: Record) -> Record:
    session.add(record)
    session.flush()
    return record


def get_record(session: Session, org_id: uuid.UUID, record_id: uuid.UUID) -> Record | None:
    return session.scalars(
        select(Record).where(Record.organization_id == org_id, Record.id == record_id)
    ).one_or_none()


def get_by_idempotency_key(session: Session, org_id: uuid.UUID, key: str) -> Record | None:
    return session.scalars(
        select(Record).where(Record.organization_id == org_id, Record.idempotency_key == key)
    ).one_or_none()


def is_latest_diagnosis() -> ColumnElement[bool]:
    """True for a diagnosis no later diagnosis of the same record supersedes.

    Ties in ``created_at`` are broken by id, as the record listings do.
    """
    newer = aliased(Diagnosis)
    return ~exists(
        select(newer.id).where(
            newer.record_id == Diagnosis.record_id,
            or_(
                newer.created_at > Diagnosis.created_at,
                and_(newer.created_at == Diagnosis.created_at, newer.id > Diagnosis.id),
            ),
        )
    )


def list_records(
    session: Session,
    org_id: uuid.UUID,
    filters: RecordFilters,
    *,
    after: Position | None,
    limit: int,
) -> list[Record]:
    """One page, newest measurement first, strictly after ``after``."""
    query = select(Record).where(Record.organization_id == org_id)
    if filters.point_id is not None:
        query = query.where(Record.point_id == filters.point_id)
    if filters.asset_id is not None:
        query = query.where(Record.asset_id == filters.asset_id)
    if filters.since is not None:
        query = query.where(Record.measured_at >= filters.since)
    if filters.until is not None:
        query = query.where(Record.measured_at < filters.until)
    if filters.verdict is not None:
        query = query.where(
            select(Diagnosis.id)
            .where(
                Diagnosis.record_id == Record.id,
                Diagnosis.verdict == filters.verdict,
                is_latest_diagnosis(),
            )
            .exists()
        )
    query = keyset_page(query, Record.measured_at, Record.id, after).limit(limit)
    return list(session.scalars(query))
