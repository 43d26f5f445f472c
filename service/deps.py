"""Dependencies shared by every router (``Annotated`` aliases)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from service.config import Settings
from service.db import session_scope
from service.workers import WorkerPool


def get_session(request: Request) -> Iterator[Session]:
    """The request is the transaction: commit when the route returns, roll back on error."""
    with session_scope(request.app.state.engine) as session:
        yield session


def get_app_settings(request: Request) -> Settings:
    """The settings the application was built with."""
    settings: Settings = request.app.state.settings
    return settings


def get_worker_pool(request: Request) -> WorkerPool | None:
    """The diagnosis worker pool (``None``: diagnoses run in the request's thread)."""
    pool: WorkerPool | None = request.app.state.worker_pool
    return pool


SessionDep = Annotated[Session, Depends(get_session)]
SettingsDep = Annotated[Settings, Depends(get_app_settings)]
WorkerPoolDep = Annotated[WorkerPool | None, Depends(get_worker_pool)]
