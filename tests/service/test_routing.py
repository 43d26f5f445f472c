"""A request holds no pooled connection while it waits for a thread: the API-key lookup
and the route end their transactions in their own threads (service.routing,
service.auth.deps), before the route runs and before its response is validated."""

from __future__ import annotations

import pytest
from fastapi import APIRouter
from pydantic import BaseModel, field_validator
from sqlalchemy import select

from service.auth.deps import ReadPrincipal, WritePrincipal
from service.db import session_scope
from service.deps import SessionDep
from service.errors import Conflict
from service.orm.tables import Organization
from service.routing import TransactionRoute
from tests.service.conftest import bearer, make_key


@pytest.fixture
def probe(app):  # type: ignore[no-untyped-def]
    """A route on the app that reports the connections checked out as it runs."""
    pool = app.state.engine.pool
    seen: dict[str, int] = {}

    class Answer(BaseModel):
        organizations: int

        @field_validator("organizations")
        @classmethod
        def _count_at_validation(cls, value: int) -> int:
            seen["response"] = pool.checkedout()
            return value

    router = APIRouter(route_class=TransactionRoute)

    @router.get("/probe", response_model=Answer)
    def run(principal: ReadPrincipal, session: SessionDep) -> dict[str, int]:
        seen["route_start"] = pool.checkedout()
        n = len(session.scalars(select(Organization)).all())
        seen["route_query"] = pool.checkedout()
        return {"organizations": n}

    app.include_router(router)
    return seen


def test_the_key_lookup_and_the_route_give_their_connection_back(app, client, probe) -> None:
    response = client.get("/probe", headers=bearer(make_key(app)))
    assert response.status_code == 200
    assert response.json() == {"organizations": 1}
    # Holding one across the wait for the route's thread, or for the response's, is
    # what deadlocked a bounded pool under a burst of requests.
    assert probe == {"route_start": 0, "route_query": 1, "response": 0}
    assert app.state.engine.pool.checkedout() == 0


def test_a_route_that_raises_is_rolled_back_by_the_teardown(app, client) -> None:
    router = APIRouter(route_class=TransactionRoute)

    @router.post("/probe-fails")
    def run(principal: WritePrincipal, session: SessionDep) -> None:
        session.add(Organization(name="written then refused"))
        session.flush()
        raise Conflict("refused after a write")

    app.include_router(router)
    response = client.post("/probe-fails", headers=bearer(make_key(app)))
    assert response.status_code == 409
    assert app.state.engine.pool.checkedout() == 0
    with session_scope(app.state.engine) as session:
        names = session.scalars(select(Organization.name)).all()
    assert "written then refused" not in names


def _api_routes(routes: list) -> list:  # type: ignore[type-arg]
    """The ``APIRoute`` objects under ``routes``, included routers walked into."""
    from fastapi.routing import APIRoute

    found = []
    for route in routes:
        if isinstance(route, APIRoute):
            found.append(route)
        # FastAPI keeps an included router whole (its routes are not copied).
        inner = getattr(route, "original_router", None) or getattr(route, "router", None)
        if inner is not None and hasattr(inner, "routes"):
            found.extend(_api_routes(inner.routes))
    return found


def test_every_api_route_ends_its_transaction_in_its_thread(app) -> None:
    routes = _api_routes(app.routes)
    assert len(routes) > 10
    assert [r.path for r in routes if not isinstance(r, TransactionRoute)] == []
