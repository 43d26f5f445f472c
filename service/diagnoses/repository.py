"""Queries over diagnoses and the signature-library store (every ``select()`` lives here)."""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Select, and_, func, or_, select, update
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from service.orm.diagnoses import Diagnosis, DiagnosisJob, SignatureLibraryEntry
from service.paging import Position, keyset_page
from service.records.repository import is_latest_diagnosis


@dataclass(frozen=True)
class DiagnosisFilters:
    """What ``GET /v1/diagnoses`` narrows to; ``None`` means no condition."""

    verdict: str | None = None
    asset_id: uuid.UUID | None = None
    point_id: uuid.UUID | None = None
    record_id: uuid.UUID | None = None
    since: datetime | None = None
    until: datetime | None = None
    min_confidence: float | None = None
    latest_only: bool = True


@dataclass(frozen=True)
class Claim:
    """A process's hold on a record's diagnosis; ``attempt`` fences it against a takeover."""

    record_id: uuid.UUID
    organization_id: uuid.UUID
    attempt: int
    worker: str


def add_job(
    session: Session,
    record_id: uuid.UUID,
    org_id: uuid.UUID,
    *,
    now: datetime,
    claim_for: str | None,
    lease_until: datetime | None,
) -> Claim | None:
    """Queue the diagnosis of a new record; claimed at once by ``claim_for`` when given."""
    session.add(
        DiagnosisJob(
            record_id=record_id,
            organization_id=org_id,
            status="pending",
            attempts=1 if claim_for else 0,
            claimed_by=claim_for,
            lease_expires_at=lease_until if claim_for else None,
            created_at=now,
            updated_at=now,
        )
    )
    session.flush()
    return Claim(record_id, org_id, 1, claim_for) if claim_for else None


def claim_next(
    session: Session, *, worker: str, now: datetime, lease_until: datetime
) -> Claim | None:
    """Claim the oldest pending job that nobody holds (or whose lease has expired).

    PostgreSQL: the row is locked with ``FOR UPDATE SKIP LOCKED``, so concurrent
    claimers take different rows and never wait for each other. SQLite (which ignores
    the clause) runs the one ``UPDATE`` under its database write lock; the lease
    condition is repeated there so the statement is atomic on its own.
    """
    claimable = and_(
        DiagnosisJob.status == "pending",
        or_(DiagnosisJob.lease_expires_at.is_(None), DiagnosisJob.lease_expires_at < now),
    )
    oldest = (
        select(DiagnosisJob.record_id)
        .where(claimable)
        .order_by(DiagnosisJob.created_at, DiagnosisJob.record_id)
        .limit(1)
        .with_for_update(skip_locked=True)
    )
    statement = (
        update(DiagnosisJob)
        # '=' a scalar subquery, evaluated once; under 'IN' PostgreSQL may run it again
        # for each row it scans, and each run locks and returns one more row
        .where(DiagnosisJob.record_id == oldest.scalar_subquery(), claimable)
        .values(
            attempts=DiagnosisJob.attempts + 1,
            claimed_by=worker,
            lease_expires_at=lease_until,
            updated_at=now,
        )
        .returning(DiagnosisJob.record_id, DiagnosisJob.organization_id, DiagnosisJob.attempts)
        .execution_options(synchronize_session=False)
    )
    row = session.execute(statement).first()
    return None if row is None else Claim(row[0], row[1], row[2], worker)


def _held(claim: Claim) -> Any:
    return and_(
        DiagnosisJob.record_id == claim.record_id,
        DiagnosisJob.attempts == claim.attempt,
        DiagnosisJob.claimed_by == claim.worker,
        DiagnosisJob.status == "pending",
    )


def renew_lease(session: Session, claim: Claim, *, now: datetime, lease_until: datetime) -> bool:
    """Extend a held claim; False when it was taken over or settled meanwhile."""
    statement = (
        update(DiagnosisJob)
        .where(_held(claim))
        .values(lease_expires_at=lease_until, updated_at=now)
        .execution_options(synchronize_session=False)
    )
    return bool(session.execute(statement).rowcount)  # type: ignore[attr-defined]


def end_job(
    session: Session,
    claim: Claim,
    *,
    status: str,
    now: datetime,
    error: str | None = None,
    retry_at: datetime | None = None,
) -> bool:
    """Settle a held job (``done`` or ``failed``), or give it back (``pending``, claimable
    from ``retry_at``); False when the claim was taken over meanwhile."""
    values: dict[str, Any] = {"status": status, "lease_expires_at": retry_at, "updated_at": now}
    if error is not None:
        values["last_error"] = error[:2000]
    statement = (
        update(DiagnosisJob)
        .where(_held(claim))
        .values(**values)
        .execution_options(synchronize_session=False)
    )
    return bool(session.execute(statement).rowcount)  # type: ignore[attr-defined]


def settle_job(session: Session, record_id: uuid.UUID, *, now: datetime) -> None:
    """Mark a record's job done (a re-run has diagnosed it), whoever held it."""
    session.execute(
        update(DiagnosisJob)
        .where(DiagnosisJob.record_id == record_id, DiagnosisJob.status != "done")
        .values(status="done", lease_expires_at=None, updated_at=now)
        .execution_options(synchronize_session=False)
    )


def add_diagnosis(session: Session, row: Diagnosis) -> Diagnosis:
    session.add(row)
    session.flush()
    return row


def latest_for_record(
    session: Session, org_id: uuid.UUID, record_id: uuid.UUID
) -> Diagnosis | None:
    return session.scalars(
        select(Diagnosis)
        .where(Diagnosis.organization_id == org_id, Diagnosis.record_id == record_id)
        .order_by(Diagnosis.created_at.desc(), Diagnosis.id.desc())
        .limit(1)
    ).first()


def _filtered(org_id: uuid.UUID, filters: DiagnosisFilters) -> Select[tuple[Diagnosis]]:
    query = select(Diagnosis).where(Diagnosis.organization_id == org_id)
    if filters.verdict is not None:
        query = query.where(Diagnosis.verdict == filters.verdict)
    if filters.asset_id is not None:
        query = query.where(Diagnosis.asset_id == filters.asset_id)
    if filters.point_id is not None:
        query = query.where(Diagnosis.point_id == filters.point_id)
    if filters.record_id is not None:
        query = query.where(Diagnosis.record_id == filters.record_id)
    if filters.since is not None:
        query = query.where(Diagnosis.measured_at >= filters.since)
    if filters.until is not None:
        query = query.where(Diagnosis.measured_at < filters.until)
    if filters.min_confidence is not None:
        query = query.where(Diagnosis.confidence >= filters.min_confidence)
    if filters.latest_only:
        query = query.where(is_latest_diagnosis())
    return query


def list_diagnoses(
    session: Session,
    org_id: uuid.UUID,
    filters: DiagnosisFilters,
    *,
    after: Position | None,
    limit: int,
    newest_first: bool = True,
) -> list[Diagnosis]:
    """One page ordered by ``(measured_at, id)``, strictly after ``after``."""
    query = keyset_page(
        _filtered(org_id, filters),
        Diagnosis.measured_at,
        Diagnosis.id,
        after,
        newest_first=newest_first,
    )
    return list(session.scalars(query.limit(limit)))


class SignatureLibraryStore:
    """``model.diagnosis.signatures.SignatureStore`` on the ``signature_libraries`` table.

    It works inside the caller's session (the request's transaction): a library built
    during a request that then fails is not kept, which costs a rebuild, never a wrong
    entry. Concurrent builders of the same key do not conflict: the insert does nothing
    when the key is already there.
    """

    def __init__(self, session: Session, *, algorithm_version: str) -> None:
        self._session = session
        self._algorithm_version = algorithm_version

    def get(self, key: str) -> dict[str, Any] | None:
        """The stored library payload for ``key``, or ``None``."""
        payload: dict[str, Any] | None = self._session.scalar(
            select(SignatureLibraryEntry.payload).where(SignatureLibraryEntry.key == key)
        )
        return payload

    def put(self, key: str, value: dict[str, Any]) -> None:
        """Store ``value`` under ``key`` unless another builder stored it first."""
        dialect = self._session.get_bind().dialect.name
        insert = postgresql.insert if dialect == "postgresql" else sqlite.insert
        # id and created_at come from the columns' Python defaults
        statement = insert(SignatureLibraryEntry).values(
            key=key,
            signature_version=str(value.get("version", "")),
            algorithm_version=self._algorithm_version,
            payload=value,
        )
        self._session.execute(statement.on_conflict_do_nothing(index_elements=["key"]))

    def count(self) -> int:
        """How many libraries are stored (for tests and operators)."""
        return self._session.scalar(select(func.count()).select_from(SignatureLibraryEntry)) or 0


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
) -> dict[uuid.UUID, tuple[str, str | None]]:
    """The diagnosis-queue status (pending, done, failed) of each of ``record_ids``, and
    why its last attempt failed (None when none did)."""
    if not record_ids:
        return {}
    rows = session.execute(
        select(DiagnosisJob.record_id, DiagnosisJob.status, DiagnosisJob.last_error).where(
            DiagnosisJob.organization_id == org_id, DiagnosisJob.record_id.in_(record_ids)
        )
    )
    return {row.record_id: (row.status, row.last_error) for row in rows}
