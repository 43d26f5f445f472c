from __future__ import annotations

from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect

import service.orm.tables  # noqa: F401
from service.db import alembic_config, downgrade, make_engine, migrate
from service.orm import Base


def test_migrations_up_down_up(database_url: str) -> None:
    engine = make_engine(database_url)
    try:
        downgrade(database_url, "base")
        remaining = set(inspect(engine).get_table_names()) - {"alembic_version"}
        assert remaining == set()
        migrate(database_url)
        tables = set(inspect(engine).get_table_names())
        assert {t.name for t in Base.metadata.sorted_tables} <= tables
    finally:
        migrate(database_url)
        engine.dispose()


def test_schema_matches_tables_alembic_check(database_url: str) -> None:
    # `alembic check`: no difference between the migrated schema and the ORM tables
    command.check(alembic_config(database_url))
    engine = make_engine(database_url)
    with engine.connect() as connection:
        diff = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    engine.dispose()
    assert diff == []
