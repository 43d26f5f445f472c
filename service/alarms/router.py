"""Alarm routes: rules of a point, the alarm listing and acknowledgement."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Body, Query, Response, status

from service.alarms import service
from service.alarms.repository import AlarmFilters
from service.alarms.schemas import (
    AcknowledgeRequest,
    AlarmPage,
    AlarmRead,
    AlarmRuleCreate,
    AlarmRuleList,
    AlarmRuleRead,
    State,
)
from service.auth.deps import ReadPrincipal, WritePrincipal
from service.deps import SessionDep, SettingsDep
from service.routing import TransactionRoute
from service.timestamps import Instant

router = APIRouter(tags=["alarms"], route_class=TransactionRoute)


@router.post(
    "/points/{point_id}/alarm-rules",
    response_model=AlarmRuleRead,
    status_code=status.HTTP_201_CREATED,
    summary="Add an alarm rule to a point",
)
def create_rule(
    point_id: uuid.UUID, payload: AlarmRuleCreate, principal: WritePrincipal, session: SessionDep
) -> AlarmRuleRead:
    """A rule evaluated on every new diagnosis of the point."""
    return service.create_rule(session, principal.org_id, point_id, payload)


@router.get(
    "/points/{point_id}/alarm-rules", response_model=AlarmRuleList, summary="Rules of a point"
)
def list_rules(point_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep) -> AlarmRuleList:
    """The point's alarm rules and their states, oldest first."""
    return AlarmRuleList(items=service.list_rules(session, principal.org_id, point_id))


@router.get("/alarm-rules/{rule_id}", response_model=AlarmRuleRead, summary="An alarm rule")
def get_rule(rule_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep) -> AlarmRuleRead:
    """One alarm rule and its state."""
    return service.rule_read(service.get_rule(session, principal.org_id, rule_id))


@router.delete(
    "/alarm-rules/{rule_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Delete an alarm rule",
)
def delete_rule(rule_id: uuid.UUID, principal: WritePrincipal, session: SessionDep) -> Response:
    """Delete a rule and its alarms."""
    service.delete_rule(session, principal.org_id, rule_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/alarms", response_model=AlarmPage, summary="List alarms")
def list_alarms(
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    point_id: Annotated[uuid.UUID | None, Query(description="Only this point.")] = None,
    rule_id: Annotated[uuid.UUID | None, Query(description="Only this rule.")] = None,
    state: Annotated[State | None, Query(description="Only changes to this state.")] = None,
    acknowledged: Annotated[
        bool | None, Query(description="true: only acknowledged; false: only open.")
    ] = None,
    since: Annotated[
        Instant | None, Query(description="Only changes at or after this time.")
    ] = None,
    until: Annotated[Instant | None, Query(description="Only changes before this time.")] = None,
    cursor: Annotated[str | None, Query(description="next_cursor of the previous page.")] = None,
    limit: Annotated[int, Query(ge=1, description="Items per page.")] = 50,
) -> AlarmPage:
    """Alarm state changes of the organization, newest first."""
    filters = AlarmFilters(
        point_id=point_id,
        rule_id=rule_id,
        state=state,
        acknowledged=acknowledged,
        since=since,
        until=until,
    )
    return service.list_alarms(
        session, principal.org_id, filters, cursor=cursor, limit=min(limit, settings.max_page_size)
    )


@router.post(
    "/alarms/{alarm_id}/acknowledge", response_model=AlarmRead, summary="Acknowledge an alarm"
)
def acknowledge(
    alarm_id: uuid.UUID,
    principal: WritePrincipal,
    session: SessionDep,
    payload: Annotated[AcknowledgeRequest | None, Body()] = None,
) -> AlarmRead:
    """Mark an alarm as seen, with an optional note."""
    note = payload.note if payload is not None else None
    return service.acknowledge(session, principal.org_id, alarm_id, note)
