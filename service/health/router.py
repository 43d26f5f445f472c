"""``GET /health``: the one route that needs no API key."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import SQLAlchemyError

from service.db import ping
from service.routing import TransactionRoute

router = APIRouter(tags=["health"], route_class=TransactionRoute)


@router.get("/health", summary="Service and database health")
def health(request: Request) -> JSONResponse:
    """Answer 200 after a real database round trip, 503 when the database is unreachable."""
    try:
        ping(request.app.state.engine)
    except SQLAlchemyError:
        return JSONResponse({"status": "degraded", "database": "unreachable"}, status_code=503)
    return JSONResponse({"status": "ok", "database": "ok"})
