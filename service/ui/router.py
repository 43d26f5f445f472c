"""``/ui/``: the analyst's console. HTML pages, their JSON (``/ui/api``), sign-in and out.

The pages are static HTML that the console's scripts fill from ``/ui/api``; the routes
here serve them only to a signed-in browser (else a redirect to the sign-in page). The
console is not part of the ``/v1`` API: its routes are left out of the OpenAPI document.
"""

from __future__ import annotations

import uuid
from collections.abc import AsyncIterator, Callable, Coroutine
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Form, Query, Request, Response, status
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from service.deps import SessionDep, SettingsDep, WorkerPoolDep
from service.diagnoses import service as diagnoses_service
from service.diagnoses.queue import QueueDep
from service.errors import UnsupportedMediaType
from service.ingest import ingest_record
from service.records import service as records_service
from service.records.schemas import RecordMetadata
from service.records.upload import Upload, receive_upload
from service.routing import TransactionRoute
from service.timestamps import Instant
from service.ui import auth, service
from service.ui.auth import ChangeSessionDep, ConsoleSessionDep, OptionalSessionDep
from service.ui.plots import KINDS, MAX_COLUMNS, MIN_COLUMNS, Kind, SpectraCache

UI_DIR = Path(__file__).resolve().parent
PAGES_DIR = UI_DIR / "pages"
STATIC_DIR = UI_DIR / "static"

# Scripts, styles, fonts and images come from this origin only (an offline plant network
# has no CDN, and an injected script has nowhere to load from or send to).
_SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; font-src 'self'; object-src 'none'; base-uri 'none'; "
        "form-action 'self'; frame-ancestors 'none'"
    ),
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "same-origin",
    "X-Frame-Options": "DENY",
    "Cache-Control": "no-store",
}


class ConsoleRoute(TransactionRoute):
    """A console route: its transaction ends in its thread, its answer carries the
    console's security headers (CSP, no framing, no caching of organization data)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def handle(request: Request) -> Response:
            response = await handler(request)
            for name, value in _SECURITY_HEADERS.items():
                response.headers.setdefault(name, value)
            return response

        return handle


router = APIRouter(prefix="/ui", route_class=ConsoleRoute, include_in_schema=False)


def install_console(app: Any) -> None:
    """Add the console to ``app``: its routes, its static files and its spectra cache."""
    app.state.ui_spectra = SpectraCache()
    app.include_router(router)
    app.mount("/ui/static", StaticFiles(directory=STATIC_DIR), name="ui-static")


PAGE_TITLES = {"fleet": "Fleet", "point": "Point", "record": "Record", "upload": "Upload"}


def _page(name: str, console: auth.ConsoleSession | None) -> Response:
    """The page ``name`` in the console's shell, or the way to the sign-in page."""
    if console is None:
        return RedirectResponse("/ui/login", status_code=status.HTTP_303_SEE_OTHER)
    shell = (PAGES_DIR / "_shell.html").read_text(encoding="utf-8")
    main = (PAGES_DIR / f"{name}.html").read_text(encoding="utf-8")
    html = shell.replace("{{title}}", PAGE_TITLES[name]).replace("{{script}}", name)
    return HTMLResponse(html.replace("{{main}}", main))


# ---- sign-in and pages ---------------------------------------------------------------


@router.get("/login")
def login_page() -> HTMLResponse:
    return HTMLResponse((PAGES_DIR / "login.html").read_text(encoding="utf-8"))


@router.post("/login")
def login(
    request: Request, session: SessionDep, api_key: Annotated[str, Form(max_length=200)] = ""
) -> Response:
    """Sign in with an API key (a form field: never in a URL); a session cookie back."""
    auth.check_same_origin(request)
    auth.sign_out(session, request)  # a new sign-in never keeps the session before it
    signed_in = auth.sign_in(session, api_key) if api_key else None
    if signed_in is None:
        return RedirectResponse("/ui/login?error=invalid", status_code=status.HTTP_303_SEE_OTHER)
    token, _ = signed_in
    response = RedirectResponse("/ui/", status_code=status.HTTP_303_SEE_OTHER)
    auth.set_cookie(response, request, token)
    return response


@router.post("/logout")
def logout(
    request: Request,
    session: SessionDep,
    console: ConsoleSessionDep,
    csrf_token: Annotated[str, Form(max_length=200)] = "",
) -> Response:
    """Sign out: the session ends in the database and the cookie is cleared."""
    auth.check_csrf(request, console, csrf_token)
    auth.sign_out(session, request)
    response = RedirectResponse("/ui/login?signed_out=1", status_code=status.HTTP_303_SEE_OTHER)
    auth.clear_cookie(response)
    return response


@router.get("/")
def fleet_page(console: OptionalSessionDep) -> Response:
    return _page("fleet", console)


@router.get("/upload")
def upload_page(console: OptionalSessionDep) -> Response:
    return _page("upload", console)


@router.get("/points/{point_id}")
def point_page(point_id: uuid.UUID, console: OptionalSessionDep) -> Response:
    return _page("point", console)


@router.get("/records/{record_id}")
def record_page(record_id: uuid.UUID, console: OptionalSessionDep) -> Response:
    return _page("record", console)


@router.get("/records/{record_id}/samples")
def download_samples(
    record_id: uuid.UUID, console: ConsoleSessionDep, session: SessionDep, settings: SettingsDep
) -> FileResponse:
    """The record's samples as the ``.npy`` file stored."""
    record, path = records_service.samples_path(
        session, console.principal.org_id, record_id, settings
    )
    return FileResponse(path, media_type="application/x-npy", filename=f"{record.id}.npy")


# ---- JSON of the pages ---------------------------------------------------------------


@router.get("/api/session")
def get_session(console: ConsoleSessionDep) -> dict[str, Any]:
    """Who is signed in (role) and the CSRF token the page's changes carry."""
    return {
        "role": console.principal.role,
        "can_write": console.principal.can_write,
        "csrf_token": console.csrf_token,
    }


@router.get("/api/fleet")
def get_fleet(
    console: ConsoleSessionDep,
    session: SessionDep,
    settings: SettingsDep,
    verdict: Annotated[str | None, Query(pattern=f"^({'|'.join(service.VERDICTS)})$")] = None,
    asset_id: uuid.UUID | None = None,
    page: Annotated[int, Query(ge=1, le=1_000_000)] = 1,
    page_size: Annotated[int, Query(ge=1)] = 50,
) -> dict[str, Any]:
    return service.fleet(
        session,
        console.principal.org_id,
        verdict=verdict,
        asset_id=asset_id,
        page=page,
        page_size=min(page_size, settings.max_page_size),
    )


@router.get("/api/points/{point_id}")
def get_point(
    point_id: uuid.UUID, console: ConsoleSessionDep, session: SessionDep
) -> dict[str, Any]:
    return service.point_overview(session, console.principal.org_id, point_id)


@router.get("/api/points/{point_id}/trend")
def get_trend(
    point_id: uuid.UUID,
    console: ConsoleSessionDep,
    session: SessionDep,
    since: Instant | None = None,
    until: Instant | None = None,
) -> dict[str, Any]:
    return service.point_trend(
        session, console.principal.org_id, point_id, since=since, until=until
    )


@router.get("/api/points/{point_id}/records")
def get_point_records(
    point_id: uuid.UUID,
    console: ConsoleSessionDep,
    session: SessionDep,
    cursor: Annotated[str | None, Query(max_length=500)] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 25,
) -> dict[str, Any]:
    return service.point_records(
        session, console.principal.org_id, point_id, cursor=cursor, limit=limit
    )


@router.get("/api/records/{record_id}")
def get_record(
    record_id: uuid.UUID, console: ConsoleSessionDep, session: SessionDep
) -> dict[str, Any]:
    return service.record_detail(session, console.principal.org_id, record_id)


@router.get("/api/records/{record_id}/traces")
def get_traces(
    request: Request,
    record_id: uuid.UUID,
    console: ConsoleSessionDep,
    session: SessionDep,
    settings: SettingsDep,
    kind: Annotated[Kind | None, Query(description="One chart (a zoom); default all.")] = None,
    lo: Annotated[float | None, Query(ge=0, allow_inf_nan=False)] = None,
    hi: Annotated[float | None, Query(gt=0, allow_inf_nan=False)] = None,
    columns: Annotated[int, Query(ge=MIN_COLUMNS, le=MAX_COLUMNS)] = 1200,
) -> JSONResponse:
    """The record's charts reduced to ``columns`` pixel columns (min and max of each)."""
    # plain lists of floats: json.dumps directly, not FastAPI's per-item encoder
    traces = service.record_traces(
        session,
        console.principal.org_id,
        record_id,
        settings=settings,
        cache=request.app.state.ui_spectra,
        kinds=(kind,) if kind is not None else KINDS,
        lo=lo,
        hi=hi,
        columns=columns,
    )
    return JSONResponse(traces)


@router.post("/api/records/{record_id}/diagnoses", status_code=status.HTTP_201_CREATED)
def rerun(
    record_id: uuid.UUID,
    console: ChangeSessionDep,
    session: SessionDep,
    settings: SettingsDep,
    pool: WorkerPoolDep,
) -> dict[str, Any]:
    """Diagnose the record again (write key)."""
    read = diagnoses_service.rerun_diagnosis(
        session,
        console.principal.org_id,
        record_id,
        settings=settings,
        pool=pool,
        load_n=None,
        model_matching=True,
    )
    return read.model_dump(mode="json")


@router.get("/api/bearings")
def get_bearings(
    console: ConsoleSessionDep,
    session: SessionDep,
    q: Annotated[str, Query(max_length=200)] = "",
    limit: Annotated[int, Query(ge=1, le=200)] = 20,
) -> dict[str, Any]:
    return {"items": service.bearing_choices(session, console.principal.org_id, q, limit)}


@router.get("/api/points")
def get_points(console: ConsoleSessionDep, session: SessionDep) -> dict[str, Any]:
    return {"items": service.point_choices(session, console.principal.org_id)}


async def _console_upload(
    request: Request, settings: SettingsDep, console: ChangeSessionDep
) -> AsyncIterator[Upload]:
    # the checks first (session, CSRF, write key): nothing is read from anyone else
    async with asynccontextmanager(receive_upload)(request, settings, console.principal) as up:
        yield up


@router.post("/api/records", status_code=status.HTTP_201_CREATED)
def upload_record(
    console: ChangeSessionDep,
    session: SessionDep,
    settings: SettingsDep,
    pool: WorkerPoolDep,
    queue: QueueDep,
    upload: Annotated[Upload, Depends(_console_upload)],
) -> dict[str, Any]:
    """Store and diagnose a record dropped on the upload page (a multipart form)."""
    if not upload.multipart:
        raise UnsupportedMediaType(
            "the console takes records as a multipart form with a file field"
        )
    ingested = ingest_record(
        session,
        org_id=console.principal.org_id,
        upload=upload,
        query=RecordMetadata(),
        idempotency_key=None,
        settings=settings,
        pool=pool,
        queue=queue,
    )
    return ingested.record.model_dump(mode="json")
