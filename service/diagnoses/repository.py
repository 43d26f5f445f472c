"""Queries over diagnoses and the signature-library store (every ``select()`` lives here)."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Select, func, select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from service.orm.diagnoses import Diagnosis, SignatureLibraryEntry
from service.records.repository import Position, is_latest_diagnosis, keyset_page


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
