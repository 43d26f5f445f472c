"""Queries of the console: its sessions and the fleet overview (the latest diagnosis of
every measurement point, worst first)."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import Select, case, delete, func, select
from sqlalchemy.orm import Session

from service.orm.assets import Asset, Point
from service.orm.diagnoses import Diagnosis
from service.orm.organizations import ApiKey
from service.orm.ui_sessions import UiSession

FAULTS = ("outer", "inner", "ball")
# verdict filter value of the points that have no diagnosis yet
NO_DIAGNOSIS = "none"


def add_session(session: Session, row: UiSession) -> None:
    session.add(row)
    session.flush()


def find_session(
    session: Session, token_sha256: str, now: datetime
) -> tuple[UiSession, ApiKey] | None:
    """The live session of a cookie: not expired, its API key not revoked."""
    row = session.execute(
        select(UiSession, ApiKey)
        .join(ApiKey, ApiKey.id == UiSession.api_key_id)
        .where(
            UiSession.token_sha256 == token_sha256,
            UiSession.expires_at > now,
            ApiKey.revoked_at.is_(None),
        )
    ).one_or_none()
    return (row[0], row[1]) if row is not None else None


def delete_session(session: Session, token_sha256: str) -> None:
    session.execute(delete(UiSession).where(UiSession.token_sha256 == token_sha256))


def delete_expired_sessions(session: Session, now: datetime) -> None:
    session.execute(delete(UiSession).where(UiSession.expires_at <= now))


@dataclass(frozen=True)
class FleetRow:
    """A measurement point, its asset and the latest diagnosis of its latest record."""

    point: Point
    asset_name: str
    diagnosis: Diagnosis | None


def _latest_per_point(org_id: uuid.UUID) -> Select[tuple[uuid.UUID, uuid.UUID]]:
    ranked = (
        select(
            Diagnosis.point_id,
            Diagnosis.id.label("diagnosis_id"),
            func.row_number()
            .over(
                partition_by=Diagnosis.point_id,
                order_by=(
                    Diagnosis.measured_at.desc(),
                    Diagnosis.created_at.desc(),
                    Diagnosis.id.desc(),
                ),
            )
            .label("rank"),
        )
        .where(Diagnosis.organization_id == org_id, Diagnosis.point_id.is_not(None))
        .subquery()
    )
    return select(ranked.c.point_id, ranked.c.diagnosis_id).where(ranked.c.rank == 1)


def fleet_page(
    session: Session,
    org_id: uuid.UUID,
    *,
    verdict: str | None,
    asset_id: uuid.UUID | None,
    offset: int,
    limit: int,
) -> tuple[list[FleetRow], int]:
    """One page of the organization's points, worst first, and how many match in all.

    Worst first: faults (most confident first), then no calls, then healthy (least
    confident first), then points without a diagnosis.
    """
    latest = _latest_per_point(org_id).subquery()
    query = (
        select(Point, Asset.name, Diagnosis)
        .join(Asset, Asset.id == Point.asset_id)
        .outerjoin(latest, latest.c.point_id == Point.id)
        .outerjoin(Diagnosis, Diagnosis.id == latest.c.diagnosis_id)
        .where(Point.organization_id == org_id)
    )
    if asset_id is not None:
        query = query.where(Point.asset_id == asset_id)
    if verdict == NO_DIAGNOSIS:
        query = query.where(Diagnosis.id.is_(None))
    elif verdict is not None:
        query = query.where(Diagnosis.verdict == verdict)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    severity = case(
        (Diagnosis.verdict.in_(FAULTS), 0),
        (Diagnosis.verdict == "no_call", 1),
        (Diagnosis.verdict == "healthy", 2),
        else_=3,
    )
    concern = case(
        (Diagnosis.verdict.in_(FAULTS), Diagnosis.confidence),
        (Diagnosis.verdict == "healthy", 1.0 - Diagnosis.confidence),
        else_=0.0,
    )
    query = (
        query.order_by(severity, concern.desc(), Asset.name, Point.name, Point.id)
        .offset(offset)
        .limit(limit)
    )
    rows = [FleetRow(point, name, diagnosis) for point, name, diagnosis in session.execute(query)]
    return rows, total
