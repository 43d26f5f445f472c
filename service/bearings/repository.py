"""Queries over an organization's bearings."""

from __future__ import annotations

import uuid

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from service.orm.bearings import Bearing


def list_bearings(session: Session, org_id: uuid.UUID) -> list[Bearing]:
    return list(
        session.scalars(
            select(Bearing).where(Bearing.organization_id == org_id).order_by(Bearing.name)
        )
    )


def get_bearing_by_id(session: Session, org_id: uuid.UUID, bearing_id: uuid.UUID) -> Bearing | None:
    return session.scalars(
        select(Bearing).where(Bearing.organization_id == org_id, Bearing.id == bearing_id)
    ).one_or_none()


def get_bearing_by_name(session: Session, org_id: uuid.UUID, name: str) -> Bearing | None:
    return session.scalars(
        select(Bearing).where(
            Bearing.organization_id == org_id,
            func.lower(Bearing.name) == name.strip().lower(),
        )
    ).first()
