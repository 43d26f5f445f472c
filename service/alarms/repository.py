"""Queries over alarm rules and alarms (every ``select()`` of the package)."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session

from service.orm.diagnoses import Diagnosis
from service.orm.monitoring import Alarm, AlarmRule
from service.paging import Position, keyset_page
from service.records.repository import is_latest_diagnosis


@dataclass(frozen=True)
class AlarmFilters:
    """What ``GET /v1/alarms`` narrows to; ``None`` means no condition."""

    point_id: uuid.UUID | None = None
    rule_id: uuid.UUID | None = None
    state: str | None = None
    acknowledged: bool | None = None
    since: datetime | None = None
    until: datetime | None = None


def rules_of_point(
    session: Session, org_id: uuid.UUID, point_id: uuid.UUID, *, for_update: bool = False
) -> list[AlarmRule]:
    query = (
        select(AlarmRule)
        .where(AlarmRule.organization_id == org_id, AlarmRule.point_id == point_id)
        .order_by(AlarmRule.created_at, AlarmRule.id)
    )
    # two diagnoses of one point at once: the second waits, and sees the first's state
    return list(session.scalars(query.with_for_update() if for_update else query))


def get_rule(session: Session, org_id: uuid.UUID, rule_id: uuid.UUID) -> AlarmRule | None:
    return session.scalars(
        select(AlarmRule).where(AlarmRule.organization_id == org_id, AlarmRule.id == rule_id)
    ).one_or_none()


def get_alarm(session: Session, org_id: uuid.UUID, alarm_id: uuid.UUID) -> Alarm | None:
    return session.scalars(
        select(Alarm).where(Alarm.organization_id == org_id, Alarm.id == alarm_id)
    ).one_or_none()


def first_size_mm(session: Session, org_id: uuid.UUID, point_id: uuid.UUID) -> float | None:
    """The earliest measured size at a point (latest diagnosis of each record)."""
    size: float | None = session.scalar(
        select(Diagnosis.size_mm)
        .where(
            Diagnosis.organization_id == org_id,
            Diagnosis.point_id == point_id,
            Diagnosis.size_mm.is_not(None),
            is_latest_diagnosis(),
        )
        .order_by(Diagnosis.measured_at, Diagnosis.id)
        .limit(1)
    )
    return size


def list_alarms(
    session: Session,
    org_id: uuid.UUID,
    filters: AlarmFilters,
    *,
    after: Position | None,
    limit: int,
) -> list[Alarm]:
    """One page, newest change first, strictly after ``after``."""
    query = select(Alarm).where(Alarm.organization_id == org_id)
    if filters.point_id is not None:
        query = query.where(Alarm.point_id == filters.point_id)
    if filters.rule_id is not None:
        query = query.where(Alarm.rule_id == filters.rule_id)
    if filters.state is not None:
        query = query.where(Alarm.state == filters.state)
    if filters.acknowledged is not None:
        query = query.where(
            Alarm.acknowledged_at.is_not(None)
            if filters.acknowledged
            else Alarm.acknowledged_at.is_(None)
        )
    if filters.since is not None:
        query = query.where(Alarm.raised_at >= filters.since)
    if filters.until is not None:
        query = query.where(Alarm.raised_at < filters.until)
    query = keyset_page(query, Alarm.raised_at, Alarm.id, after).limit(limit)
    return list(session.scalars(query))
