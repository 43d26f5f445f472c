"""Queries over records: look-ups scoped to an organization, the latest diagnosis of each
record, and keyset pages ordered by ``(measured_at, id)``, newest first."""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import ColumnElement, Select, and_, exists, or_, select
from sqlalchemy.orm import Session, aliased

from service.orm.diagnoses import Diagnosis, DiagnosisJob
from service.orm.records import Record


@dataclass(frozen=True)
class RecordFilters:
    """What ``GET /v1/records`` narrows to; ``None`` means no condition."""

    point_id: uuid.UUID | None = None
    asset_id: uuid.UUID | None = None
    since: datetime | None = None
    until: datetime | None = None
    verdict: str | None = None


@dataclass(frozen=True)
class Position:
    """Sort key of the last record of a page."""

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
    """Order ``query`` by ``(measured_at, id)`` and keep the rows strictly after ``after``.

    Keyset (not offset) paging: a page never repeats or skips rows inserted meanwhile.
    """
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


def latest_diagnoses(
    session: Session, org_id: uuid.UUID, record_ids: Sequence[uuid.UUID]
) -> dict[uuid.UUID, Diagnosis]:
    """The latest diagnosis of each of ``record_ids`` that has one."""
    if not record_ids:
        return {}
    rows = session.scalars(
        select(Diagnosis).where(
            Diagnosis.organization_id == org_id,
            Diagnosis.record_id.in_(record_ids),
            is_latest_diagnosis(),
        )
    )
    return {row.record_id: row for row in rows}


def job_statuses(
    session: Session, org_id: uuid.UUID, record_ids: Sequence[uuid.UUID]
) -> dict[uuid.UUID, str]:
    """The diagnosis-queue status (pending, done, failed) of each of ``record_ids``."""
    if not record_ids:
        return {}
    rows = session.execute(
        select(DiagnosisJob.record_id, DiagnosisJob.status).where(
            DiagnosisJob.organization_id == org_id, DiagnosisJob.record_id.in_(record_ids)
        )
    )
    return {row.record_id: row.status for row in rows}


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
