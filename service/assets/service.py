"""Assets and points: create, read; a point's bearing is resolved when it is created."""

from __future__ import annotations

import uuid

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.assets import repository
from service.assets.schemas import AssetCreate, AssetRead, PointCreate, PointRead
from service.bearings.service import resolve_bearing
from service.errors import Conflict, NotFound
from service.orm.assets import Asset, Point


def point_read(point: Point) -> PointRead:
    return PointRead.model_validate(point)


def asset_read(asset: Asset) -> AssetRead:
    return AssetRead.model_validate(asset)


def _flush_unique(session: Session, message: str) -> None:
    # the unique constraint settles a race between two creations of the same name (the
    # request's transaction is then rolled back by the session dependency)
    try:
        session.flush()
    except IntegrityError as exc:
        raise Conflict(message) from exc


def create_asset(session: Session, org_id: uuid.UUID, payload: AssetCreate) -> AssetRead:
    name = payload.name.strip()
    message = f"your organization already has an asset named {name!r}"
    if repository.get_asset_by_name(session, org_id, name) is not None:
        raise Conflict(message)
    asset = Asset(organization_id=org_id, name=name, description=payload.description, points=[])
    session.add(asset)
    _flush_unique(session, message)
    return asset_read(asset)


def list_assets(session: Session, org_id: uuid.UUID) -> list[AssetRead]:
    return [asset_read(a) for a in repository.list_assets(session, org_id)]


def get_asset(session: Session, org_id: uuid.UUID, asset_id: uuid.UUID) -> Asset:
    """The asset, or 404 (also for another organization's asset)."""
    asset = repository.get_asset(session, org_id, asset_id)
    if asset is None:
        raise NotFound(f"no asset {asset_id}")
    return asset


def get_point(session: Session, org_id: uuid.UUID, point_id: uuid.UUID) -> Point:
    """The point, or 404 (also for another organization's point)."""
    point = repository.get_point(session, org_id, point_id)
    if point is None:
        raise NotFound(f"no measurement point {point_id}")
    return point


def create_point(
    session: Session, org_id: uuid.UUID, asset_id: uuid.UUID, payload: PointCreate
) -> PointRead:
    asset = get_asset(session, org_id, asset_id)
    bearing = resolve_bearing(session, org_id, payload.bearing)
    name = payload.name.strip()
    message = f"asset {asset.name!r} already has a point named {name!r}"
    if repository.get_point_by_name(session, asset.id, name) is not None:
        raise Conflict(message)
    point = Point(
        organization_id=org_id,
        asset_id=asset.id,
        name=name,
        bearing_name=bearing.name,
        bearing_id=bearing.bearing_id,
        direction=payload.direction,
        load_n=payload.load_n,
        machine_group=payload.machine_group,
        support=payload.support,
    )
    session.add(point)
    _flush_unique(session, message)
    return point_read(point)


def list_points(session: Session, org_id: uuid.UUID, asset_id: uuid.UUID) -> list[PointRead]:
    asset = get_asset(session, org_id, asset_id)
    return [point_read(p) for p in repository.list_points(session, org_id, asset.id)]
