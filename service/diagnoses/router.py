"""Diagnosis routes: the latest of a record, re-runs, the listing, and point trends.

Re-runs are CPU-bound: plain ``def`` routes, whose thread waits for a worker process.
"""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Body, Header, Query, Request, status
from fastapi.responses import Response

from service.auth.deps import ReadPrincipal, WritePrincipal
from service.deps import SessionDep, SettingsDep, WorkerPoolDep
from service.diagnoses import service
from service.diagnoses.export import (
    CSV_RESPONSE,
    DIAGNOSIS_COLUMNS,
    TREND_COLUMNS,
    csv_response,
    diagnosis_row,
    trend_row,
    wants_csv,
)
from service.diagnoses.repository import DiagnosisFilters
from service.diagnoses.schemas import (
    DiagnosisPage,
    DiagnosisRead,
    DiagnosisRequest,
    TrendRead,
    Verdict,
)
from service.problems import problem_responses
from service.routing import TransactionRoute
from service.timestamps import Instant

router = APIRouter(tags=["diagnoses"], route_class=TransactionRoute)

Limit = Annotated[
    int, Query(ge=1, description="Items per page (capped by the server's max_page_size).")
]
Cursor = Annotated[
    str | None, Query(description="next_cursor of the previous page; omit for the first.")
]
Since = Annotated[
    Instant | None,
    Query(description="Only records measured at or after this time (with a time zone)."),
]
Accept = Annotated[
    str | None, Header(description="text/csv for a CSV answer (same filters and page).")
]
Until = Annotated[
    Instant | None,
    Query(description="Only records measured before this time (with a time zone)."),
]


@router.get(
    "/records/{record_id}/diagnosis",
    response_model=DiagnosisRead,
    summary="Latest diagnosis of a record",
)
def get_latest_diagnosis(
    record_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep
) -> DiagnosisRead:
    """The most recent diagnosis of a record."""
    row = service.latest_diagnosis(session, principal.org_id, record_id)
    return service.read_diagnosis(row)


@router.post(
    "/records/{record_id}/diagnoses",
    response_model=DiagnosisRead,
    status_code=status.HTTP_201_CREATED,
    summary="Diagnose a record again",
    responses=problem_responses(503),
)
def rerun_diagnosis(
    record_id: uuid.UUID,
    principal: WritePrincipal,
    session: SessionDep,
    settings: SettingsDep,
    pool: WorkerPoolDep,
    options: Annotated[DiagnosisRequest | None, Body()] = None,
) -> DiagnosisRead:
    """Run the diagnosis again on a stored record, e.g. with another load_n or without matching."""
    options = options or DiagnosisRequest()
    return service.rerun_diagnosis(
        session,
        principal.org_id,
        record_id,
        settings=settings,
        pool=pool,
        load_n=options.load_n,
        model_matching=options.model_matching,
    )


@router.get(
    "/diagnoses", response_model=DiagnosisPage, summary="List diagnoses", responses=CSV_RESPONSE
)
def list_diagnoses(
    request: Request,
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    verdict: Annotated[Verdict | None, Query(description="Only this verdict.")] = None,
    asset_id: Annotated[uuid.UUID | None, Query(description="Only this asset.")] = None,
    point_id: Annotated[uuid.UUID | None, Query(description="Only this point.")] = None,
    record_id: Annotated[uuid.UUID | None, Query(description="Only this record.")] = None,
    since: Since = None,
    until: Until = None,
    min_confidence: Annotated[
        float | None, Query(ge=0, le=1, description="Only diagnoses at least this confident.")
    ] = None,
    latest_only: Annotated[
        bool, Query(description="Only the latest diagnosis of each record (false: all runs).")
    ] = True,
    cursor: Cursor = None,
    limit: Limit = 50,
    accept: Accept = None,
) -> DiagnosisPage | Response:
    """The organization's diagnoses, newest measurement first, with filters and cursor pages."""
    filters = DiagnosisFilters(
        verdict=verdict,
        asset_id=asset_id,
        point_id=point_id,
        record_id=record_id,
        since=since,
        until=until,
        min_confidence=min_confidence,
        latest_only=latest_only,
    )
    page = service.list_diagnoses(
        session,
        principal.org_id,
        filters,
        cursor=cursor,
        limit=min(limit, settings.max_page_size),
    )
    if wants_csv(accept):
        return csv_response(
            request,
            page.items,
            columns=DIAGNOSIS_COLUMNS,
            row=diagnosis_row,
            next_cursor=page.next_cursor,
            filename="diagnoses.csv",
        )
    return page


@router.get(
    "/points/{point_id}/trend",
    response_model=TrendRead,
    summary="Trend of a point",
    responses=CSV_RESPONSE,
)
def get_point_trend(
    request: Request,
    point_id: uuid.UUID,
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    since: Since = None,
    until: Until = None,
    cursor: Cursor = None,
    limit: Limit = 500,
    accept: Accept = None,
) -> TrendRead | Response:
    """Fault indicators, levels, verdicts and size of a point over time, oldest first."""
    trend = service.point_trend(
        session,
        principal.org_id,
        point_id,
        since=since,
        until=until,
        cursor=cursor,
        limit=min(limit, settings.max_page_size),
    )
    if wants_csv(accept):
        return csv_response(
            request,
            trend.items,
            columns=TREND_COLUMNS,
            row=trend_row,
            next_cursor=trend.next_cursor,
            filename=f"trend-{point_id}.csv",
        )
    return trend
