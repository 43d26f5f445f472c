"""Shared fixtures: every database test runs on SQLite and, when BCM_TEST_DATABASE_URL
names a PostgreSQL database, on PostgreSQL too. The schema is built with Alembic, as in
production; each test starts from empty tables."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine, text

REPO_ROOT = Path(__file__).resolve().parent.parent
CWRU_DIR = REPO_ROOT.parent / "shared" / "data" / "cwru"
HIT_SM_DIR = REPO_ROOT.parent / "shared" / "data" / "hit_sm_spectraquest"

PG_URL_ENV = "BCM_TEST_DATABASE_URL"
# CI sets this so that a missing PostgreSQL fails the run instead of skipping its tests.
REQUIRE_PG_ENV = "BCM_TEST_REQUIRE_POSTGRES"


def _postgres_url() -> str | None:
    url = os.environ.get(PG_URL_ENV)
    if not url:
        if os.environ.get(REQUIRE_PG_ENV) == "1":
            raise RuntimeError(f"{REQUIRE_PG_ENV}=1 but {PG_URL_ENV} is not set")
        return None
    return url


@pytest.fixture(scope="session", params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> str:
    """A freshly migrated database of each dialect (the PostgreSQL one skips without a URL)."""
    from service.db import make_engine, migrate

    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path_factory.mktemp('sqlite') / 'test.db'}"
    else:
        pg = _postgres_url()
        if pg is None:
            pytest.skip(f"PostgreSQL tests need {PG_URL_ENV}")
        url = pg
        engine = make_engine(url)
        with engine.begin() as connection:
            connection.execute(text("DROP SCHEMA IF EXISTS public CASCADE"))
            connection.execute(text("CREATE SCHEMA public"))
        engine.dispose()
    migrate(url)
    return url


def _empty_tables(engine: Engine) -> None:
    from service.orm import Base

    with engine.begin() as connection:
        for table in reversed(Base.metadata.sorted_tables):
            connection.execute(table.delete())


@pytest.fixture
def settings(database_url: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    """Settings pointing at the test database and a private blob directory."""
    from service.config import Settings

    return Settings(database_url=database_url, data_dir=tmp_path / "data")


@pytest.fixture
def app(settings):  # type: ignore[no-untyped-def]
    """The real application on the test database; its tables are emptied afterwards."""
    import service.orm.tables  # noqa: F401
    from service.main import create_app

    application = create_app(settings)
    yield application
    _empty_tables(application.state.engine)
    application.state.engine.dispose()


@pytest.fixture
def client(app) -> Iterator:  # type: ignore[no-untyped-def]
    """An HTTP client on the real app (TestClient runs the lifespan)."""
    from fastapi.testclient import TestClient

    with TestClient(app) as test_client:
        yield test_client


@pytest.fixture
def cwru_dir() -> Path:
    """The CWRU recordings of ../shared; tests that need them skip when absent."""
    if not (CWRU_DIR / "manifest.csv").is_file():
        pytest.skip(f"CWRU data not found at {CWRU_DIR}")
    return CWRU_DIR


@pytest.fixture(scope="session")
def hit_sm_dir() -> Path:
    """The HIT-SM SpectraQuest recordings of ../shared; tests that need them skip when
    absent."""
    if not (HIT_SM_DIR / "manifest.csv").is_file():
        pytest.skip(f"HIT-SM SpectraQuest data not found at {HIT_SM_DIR}")
    return HIT_SM_DIR
