"""Fixtures of the service tests: API keys of two organizations and their headers."""

from __future__ import annotations

import pytest


def make_key(app, *, org: str = "acme", role: str = "write") -> str:  # type: ignore[no-untyped-def]
    """A fresh API key of ``org`` (created when missing) on the app's database."""
    from service.auth.service import create_key
    from service.db import session_scope

    with session_scope(app.state.engine) as session:
        return create_key(session, organization=org, role=role).token  # type: ignore[arg-type]


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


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
