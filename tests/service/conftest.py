"""Fixtures of the service tests: API keys of two organizations and their headers."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def settings(database_url: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    """The test database and a private blob directory; diagnoses in the request thread
    (test_workers.py runs the worker pool), and only the uploads' own: no background
    diagnosis of queued records (test_queue.py runs the queue)."""
    from service.config import Settings

    return Settings(
        database_url=database_url,
        data_dir=tmp_path / "data",
        diagnosis_workers=0,
        diagnosis_queue=False,
    )


def make_key(app, *, org: str = "acme", role: str = "write") -> str:  # type: ignore[no-untyped-def]
    """A fresh API key of ``org`` (created when missing) on the app's database."""
    from service.auth.service import create_key
    from service.db import session_scope

    with session_scope(app.state.engine) as session:
        return create_key(session, organization=org, role=role).token  # type: ignore[arg-type]


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def add_diagnosis_row(app, record_id: str, verdict: str, created_at=None) -> None:  # type: ignore[no-untyped-def]
    """Store a diagnosis of a record directly (no engine run), as a re-run would."""
    import uuid
    from datetime import UTC, datetime

    from service.db import session_scope
    from service.orm.diagnoses import Diagnosis
    from service.orm.records import Record

    with session_scope(app.state.engine) as session:
        record = session.get(Record, uuid.UUID(record_id))
        assert record is not None
        session.add(
            Diagnosis(
                record_id=record.id,
                organization_id=record.organization_id,
                point_id=record.point_id,
                asset_id=record.asset_id,
                measured_at=record.measured_at,
                verdict=verdict,
                confidence=0.9,
                result={"fault_frequencies_hz": {}, "evidence": [], "signature_match": {}},
                algorithm_version="test",
                parameters={
                    "load_n": record.load_n,
                    "load_source": "unknown",
                    "model_matching": False,
                    "bearing": record.bearing_name,
                    "rpm": record.rpm,
                    "fs_hz": record.fs_hz,
                    "n_samples": record.n_samples,
                },
                created_at=created_at or datetime.now(UTC),
            )
        )


@pytest.fixture
def write_key(app) -> str:  # type: ignore[no-untyped-def]
    """A write key of organization "acme"."""
    return make_key(app, org="acme", role="write")


@pytest.fixture
def read_key(app) -> str:  # type: ignore[no-untyped-def]
    """A read key of organization "acme"."""
    return make_key(app, org="acme", role="read")


@pytest.fixture
def other_key(app) -> str:  # type: ignore[no-untyped-def]
    """A write key of another organization, "globex"."""
    return make_key(app, org="globex", role="write")


@pytest.fixture
def auth(write_key: str) -> dict[str, str]:
    """Headers with acme's write key."""
    return bearer(write_key)


@pytest.fixture
def read_auth(read_key: str) -> dict[str, str]:
    """Headers with acme's read key."""
    return bearer(read_key)


@pytest.fixture
def other_auth(other_key: str) -> dict[str, str]:
    """Headers with globex's write key."""
    return bearer(other_key)
