"""``/v1/assets`` and ``/v1/points``: machines and the sensors on their bearings."""

from __future__ import annotations

import uuid

from fastapi import APIRouter, status

from service.assets import service
from service.assets.schemas import (
    AssetCreate,
    AssetList,
    AssetRead,
    PointCreate,
    PointList,
    PointRead,
)
from service.auth.deps import ReadPrincipal, WritePrincipal
from service.deps import SessionDep
from service.routing import TransactionRoute

router = APIRouter(tags=["assets"], route_class=TransactionRoute)


@router.post(
    "/assets",
    response_model=AssetRead,
    status_code=status.HTTP_201_CREATED,
    summary="Create an asset",
)
def create_asset(payload: AssetCreate, principal: WritePrincipal, session: SessionDep) -> AssetRead:
    """Create an asset (a machine)."""
    return service.create_asset(session, principal.org_id, payload)


@router.get("/assets", response_model=AssetList, summary="List assets")
def list_assets(principal: ReadPrincipal, session: SessionDep) -> AssetList:
    """The organization's assets with their points."""
    return AssetList(items=service.list_assets(session, principal.org_id))


@router.get("/assets/{asset_id}", response_model=AssetRead, summary="Get an asset")
def get_asset(asset_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep) -> AssetRead:
    """One asset with its points."""
    return service.asset_read(service.get_asset(session, principal.org_id, asset_id))


@router.post(
    "/assets/{asset_id}/points",
    response_model=PointRead,
    status_code=status.HTTP_201_CREATED,
    summary="Create a measurement point",
)
def create_point(
    asset_id: uuid.UUID, payload: PointCreate, principal: WritePrincipal, session: SessionDep
) -> PointRead:
    """Add a measurement point (a sensor on a bearing) to an asset."""
    return service.create_point(session, principal.org_id, asset_id, payload)


@router.get("/assets/{asset_id}/points", response_model=PointList, summary="List points")
def list_points(asset_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep) -> PointList:
    """The measurement points of an asset."""
    return PointList(items=service.list_points(session, principal.org_id, asset_id))


@router.get("/points/{point_id}", response_model=PointRead, summary="Get a measurement point")
def get_point(point_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep) -> PointRead:
    """One measurement point."""
    return service.point_read(service.get_point(session, principal.org_id, point_id))
