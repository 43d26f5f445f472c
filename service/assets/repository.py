"""Queries over assets and points (always scoped to one organization)."""

from __future__ import annotations

import uuid

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from service.orm.assets import Asset, Point


def list_assets(session: Session, org_id: uuid.UUID) -> list[Asset]:
    return list(
        session.scalars(
            select(Asset)
            .where(Asset.organization_id == org_id)
            .options(selectinload(Asset.points))
            .order_by(Asset.name, Asset.id)
        )
    )


def get_asset(session: Session, org_id: uuid.UUID, asset_id: uuid.UUID) -> Asset | None:
    return session.scalars(
        select(Asset)
        .where(Asset.organization_id == org_id, Asset.id == asset_id)
        .options(selectinload(Asset.points))
    ).one_or_none()


def get_asset_by_name(session: Session, org_id: uuid.UUID, name: str) -> Asset | None:
    return session.scalars(
        select(Asset).where(Asset.organization_id == org_id, Asset.name == name)
    ).one_or_none()


def list_points(session: Session, org_id: uuid.UUID, asset_id: uuid.UUID) -> list[Point]:
    return list(
        session.scalars(
            select(Point)
            .where(Point.organization_id == org_id, Point.asset_id == asset_id)
            .order_by(Point.name, Point.id)
        )
    )


def get_point(session: Session, org_id: uuid.UUID, point_id: uuid.UUID) -> Point | None:
    return session.scalars(
        select(Point).where(Point.organization_id == org_id, Point.id == point_id)
    ).one_or_none()


def get_point_by_name(session: Session, asset_id: uuid.UUID, name: str) -> Point | None:
    return session.scalars(
        select(Point).where(Point.asset_id == asset_id, Point.name == name)
    ).one_or_none()
