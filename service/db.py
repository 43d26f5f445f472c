"""Database engine, sessions and migrations.

The request is the transaction: :func:`session_scope` commits when the block succeeds and
rolls back when it raises; repositories and services only ``flush()``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from service.config import Settings, get_settings


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    # WAL lets readers run beside the writer; foreign keys are off by default in SQLite;
    # synchronous=FULL makes a commit durable before it returns (a 201 promise).
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA synchronous=FULL")
    cursor.execute("PRAGMA busy_timeout=30000")
    cursor.close()


# Sync routes and their dependencies run on AnyIO's 40-thread pool, one call each. A
# session holds its pooled connection until its transaction ends, so a transaction
# left open across the waits for a thread between those calls made the connections
# held bounded by the requests in flight: a bounded pool deadlocked once more requests
# were in flight than it had connections (300 concurrent GETs: QueuePool timeouts).
# The key lookup and every route now end their transactions in their own thread
# (``service.routing``), so at most one connection per request thread is held and the
# PostgreSQL pool (its server caps connections) is bounded: 48 kept, 16 more in a burst.
POOL_SIZE = 48
POOL_OVERFLOW = 16
# SQLite connections are cheap to open and unbounded in number, so its pool has no
# limit (300 concurrent GETs: 0 errors). Pooled connections hold their page and
# statement caches, so the pool keeps only this many; a burst opens more and closes
# them as they come back (measured: the server 7 MiB smaller after 2,000 GETs at 100
# concurrent than when it kept 48).
SQLITE_POOL_KEPT = 8


def make_engine(url: str) -> Engine:
    """Create an engine for ``url``; SQLite files get their directory and pragmas."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database or ""
        if database and database != ":memory:":
            Path(database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(
            url,
            connect_args={"check_same_thread": False, "timeout": 30},
            pool_size=SQLITE_POOL_KEPT,
            max_overflow=-1,
        )
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    # UTC sessions: timestamptz comes back in the session's zone, and a year-1 or
    # year-9999 instant (service.timestamps) shifted out of years 1-9999 cannot be read.
    return create_engine(
        url,
        pool_pre_ping=True,
        pool_size=POOL_SIZE,
        max_overflow=POOL_OVERFLOW,
        connect_args={"options": "-c timezone=UTC"},
    )


@lru_cache(maxsize=8)
def _sessionmaker(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(bind=engine, expire_on_commit=False)


@contextmanager
def session_scope(engine: Engine) -> Iterator[Session]:
    """A session whose transaction commits on success and rolls back on error."""
    session = _sessionmaker(engine)()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def ping(engine: Engine) -> None:
    """A real round trip to the database; raises when it is unreachable."""
    with engine.connect() as connection:
        connection.execute(text("SELECT 1")).scalar_one()


def alembic_config(url: str, settings: Settings | None = None) -> Config:
    """An Alembic configuration for ``url`` without needing an ini file."""
    settings = settings or get_settings()
    config = Config()
    config.set_main_option("script_location", str(settings.migrations_dir))
    config.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return config


def migrate(url: str | None = None, revision: str = "head") -> None:
    """Upgrade the database at ``url`` to ``revision``."""
    url = url or get_settings().database_url
    if make_url(url).get_backend_name() == "sqlite":
        make_engine(url).dispose()  # creates the SQLite file's directory
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str = "base") -> None:
    """Downgrade the database at ``url`` to ``revision``."""
    command.downgrade(alembic_config(url), revision)
