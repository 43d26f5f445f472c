"""The application factory. Nothing runs at import time."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, FastAPI

from service.alarms.router import router as alarms_router
from service.assets.router import router as assets_router
from service.auth.router import router as keys_router
from service.bearings.router import router as bearings_router
from service.config import Settings, get_settings
from service.db import make_engine
from service.diagnoses.queue import DiagnosisQueue
from service.diagnoses.router import router as diagnoses_router
from service.docs_ui import install_docs
from service.errors import install_error_handlers
from service.health.router import router as health_router
from service.problems import as_problem_json, problem_responses
from service.records.router import router as records_router
from service.simulations.router import router as simulations_router
from service.spectra.router import router as spectra_router
from service.ui.router import install_console
from service.webhooks.dispatcher import Dispatcher, RetryPolicy
from service.webhooks.router import router as webhooks_router
from service.workers import WorkerPool

API_VERSION = "0.1.0"

_DESCRIPTION = (
    "Condition monitoring of rolling-element bearings. POST an accelerometer record "
    "taken on a bearing housing; bearing-cm stores it and diagnoses it (healthy, outer "
    "race, inner race, ball, or no call) from its envelope spectrum and the fault "
    "signatures a Hertzian model of the bearing predicts. Every route but /health takes "
    "an API key: `Authorization: Bearer <key>`."
)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the bearing-cm API for ``settings`` (default: from the environment)."""
    settings = settings or get_settings()
    app = FastAPI(
        title="bearing-cm",
        version=API_VERSION,
        description=_DESCRIPTION,
        lifespan=_lifespan,
        docs_url=None,  # served by install_docs, without a CDN
        redoc_url=None,  # ReDoc would load from a CDN: left out
    )
    app.state.settings = settings
    app.state.engine = make_engine(settings.database_url)
    workers = settings.worker_count
    app.state.worker_pool = (
        WorkerPool(workers=workers, database_url=settings.database_url) if workers else None
    )
    app.state.diagnosis_queue = DiagnosisQueue(
        app.state.engine, lambda: app.state.settings, app.state.worker_pool
    )
    app.state.webhook_dispatcher = (
        Dispatcher(
            app.state.engine,
            policy=RetryPolicy(
                base_s=settings.webhook_backoff_s,
                max_s=settings.webhook_backoff_max_s,
                timeout_s=settings.webhook_timeout_s,
                allow_local=settings.webhook_allow_local,
            ),
            poll_s=settings.webhook_poll_s,
        )
        if settings.webhook_dispatch
        else None
    )
    install_error_handlers(app)
    install_docs(app)
    app.include_router(health_router)
    app.include_router(_v1_router())
    install_console(app)
    _document_problems(app)
    return app


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    pool: WorkerPool | None = app.state.worker_pool
    queue: DiagnosisQueue = app.state.diagnosis_queue
    if pool is not None:
        # here, in the event loop's thread, before any request thread exists: the
        # workers are forked (see service.workers); blocking the loop is fine at startup
        pool.start()
    queue.start()  # its threads after the fork
    dispatcher: Dispatcher | None = app.state.webhook_dispatcher
    if dispatcher is not None:
        dispatcher.start()  # a thread: only once the workers are forked
    try:
        yield
    finally:
        if dispatcher is not None:
            dispatcher.stop()
        queue.stop()
        if pool is not None:
            pool.shutdown()


def _document_problems(app: FastAPI) -> None:
    """The OpenAPI document shows the errors as the problem+json they are."""
    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = as_problem_json(build())
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def _v1_router() -> APIRouter:
    """Every ``/v1`` route; each takes ``ReadPrincipal`` or ``WritePrincipal`` (API key)."""
    v1 = APIRouter(
        prefix="/v1", responses=problem_responses(400, 401, 403, 404, 409, 413, 415, 422)
    )
    v1.include_router(bearings_router)
    v1.include_router(assets_router)
    v1.include_router(records_router)
    v1.include_router(diagnoses_router)
    v1.include_router(spectra_router)
    v1.include_router(simulations_router)
    v1.include_router(keys_router)
    v1.include_router(alarms_router)
    v1.include_router(webhooks_router)
    return v1
