"""Fixtures of the console tests: a signed-in console client on the real app."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest


@pytest.fixture
def settings(database_url: str, tmp_path: Path):  # type: ignore[no-untyped-def]
    """The test database, a private blob directory, diagnoses in the request thread."""
    from service.config import Settings

    return Settings(database_url=database_url, data_dir=tmp_path / "data", diagnosis_workers=0)


def sign_in(client: Any, key: str) -> str:
    """Sign ``client`` in to the console with ``key``; the session's CSRF token."""
    response = client.post("/ui/login", data={"api_key": key}, follow_redirects=False)
    assert response.status_code == 303, response.text
    assert response.headers["location"] == "/ui/"
    session = client.get("/ui/api/session")
    assert session.status_code == 200, session.text
    token: str = session.json()["csrf_token"]
    return token
