"""``/v1/bearings``: the built-in catalogue and the organization's own geometries."""

from __future__ import annotations

from fastapi import APIRouter, status

from service.auth.deps import ReadPrincipal, WritePrincipal
from service.bearings import service
from service.bearings.schemas import BearingCreate, BearingList, BearingRead
from service.deps import SessionDep
from service.routing import TransactionRoute

router = APIRouter(prefix="/bearings", tags=["bearings"], route_class=TransactionRoute)


@router.get("", response_model=BearingList, summary="List bearings")
def list_bearings(principal: ReadPrincipal, session: SessionDep) -> BearingList:
    """The built-in catalogue and the organization's bearings, with their fault orders."""
    return BearingList(items=service.list_bearings(session, principal.org_id))


@router.post(
    "",
    response_model=BearingRead,
    status_code=status.HTTP_201_CREATED,
    summary="Define a bearing",
)
def create_bearing(
    payload: BearingCreate, principal: WritePrincipal, session: SessionDep
) -> BearingRead:
    """Define a bearing geometry for the organization."""
    return service.create_bearing(session, principal.org_id, payload)


# a path parameter: a bearing's name may hold "/" (sent as %2F or as is)
@router.get("/{bearing_ref:path}", response_model=BearingRead, summary="Get a bearing")
def get_bearing(bearing_ref: str, principal: ReadPrincipal, session: SessionDep) -> BearingRead:
    """One bearing by catalogue name, or by the name or id of an organization bearing."""
    return service.get_bearing_read(session, principal.org_id, bearing_ref)
