"""Alembic environment: the tables are service.orm's metadata; the URL comes from the
configuration set by service.db.alembic_config, else from BCM_DATABASE_URL."""

from __future__ import annotations

from alembic import context

import service.orm.tables  # noqa: F401  (registers every table on the metadata)
from service.config import get_settings
from service.db import make_engine
from service.orm import Base

config = context.config
target_metadata = Base.metadata


def _url() -> str:
    return config.get_main_option("sqlalchemy.url") or get_settings().database_url


def run_migrations_offline() -> None:
    context.configure(url=_url(), target_metadata=target_metadata, literal_binds=True)
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    engine = make_engine(_url())
    with engine.connect() as connection:
        sqlite = connection.dialect.name == "sqlite"
        if sqlite:
            # A batch operation rebuilds a table (create, copy, drop, rename). With
            # foreign keys on, the drop would cascade to the rows that refer to the
            # table (an alarm's diagnosis set null, a record's diagnoses deleted), so
            # they are off while the schema changes and checked before the commit, as
            # SQLite's documentation of ALTER TABLE prescribes. The pragma is a no-op
            # inside a transaction: it is set before the migration's begins.
            connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
            connection.commit()
        context.configure(
            connection=connection,
            target_metadata=target_metadata,
            render_as_batch=sqlite,
            compare_type=True,
        )
        with context.begin_transaction():
            context.run_migrations()
            if sqlite:
                broken = connection.exec_driver_sql("PRAGMA foreign_key_check").all()
                if broken:
                    raise RuntimeError(f"the migration broke foreign keys: {broken[:5]}")
        if sqlite:
            connection.exec_driver_sql("PRAGMA foreign_keys=ON")
            connection.commit()
    engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
