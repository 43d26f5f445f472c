"""Queries over organizations and API keys."""

from __future__ import annotations

import uuid

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from service.orm.organizations import ApiKey, Organization


def get_organization_by_name(session: Session, name: str) -> Organization | None:
    return session.scalars(select(Organization).where(Organization.name == name)).one_or_none()


def organization_names(session: Session) -> dict[uuid.UUID, str]:
    return {row.id: row.name for row in session.execute(select(Organization.id, Organization.name))}


def count_organizations(session: Session) -> int:
    return session.scalar(select(func.count()).select_from(Organization)) or 0


def get_active_key_by_prefix(session: Session, prefix: str) -> ApiKey | None:
    return session.scalars(
        select(ApiKey).where(ApiKey.prefix == prefix, ApiKey.revoked_at.is_(None))
    ).one_or_none()


def list_keys(session: Session, org_id: uuid.UUID | None) -> list[ApiKey]:
    """The keys of an organization (all of them when ``org_id`` is None), oldest first."""
    query = select(ApiKey)
    if org_id is not None:
        query = query.where(ApiKey.organization_id == org_id)
    return list(session.scalars(query.order_by(ApiKey.created_at, ApiKey.id)))


def find_key(session: Session, ref: str, org_id: uuid.UUID | None) -> ApiKey | None:
    """The key whose id or prefix is ``ref`` (within ``org_id`` when given)."""
    try:
        condition = ApiKey.id == uuid.UUID(ref)
    except ValueError:
        condition = ApiKey.prefix == ref
    query = select(ApiKey).where(condition)
    if org_id is not None:
        query = query.where(ApiKey.organization_id == org_id)
    return session.scalars(query).one_or_none()
