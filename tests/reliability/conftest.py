"""Fixtures for the reliability tests: a live ``bearing-cm serve`` on loopback, its keys.

Tests marked ``slow`` here run under ``make test-long`` (``pytest -m slow``) and are left
out of a plain ``make test``, which keeps the fast checks of the same properties.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from bcm_live import PG_URL_ENV, LiveServer, running_server

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if "slow" in (config.option.markexpr or ""):
        return
    keep, drop = [], []
    for item in items:
        inside = Path(str(item.path)).resolve().is_relative_to(HERE)
        (drop if inside and item.get_closest_marker("slow") else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep


def _kinds() -> list[str]:
    return ["sqlite", "postgresql"]


@pytest.fixture(scope="session", params=_kinds())
def live_kind(request: pytest.FixtureRequest) -> str:
    """The database dialect a live server runs on (PostgreSQL skips without a URL)."""
    if request.param == "postgresql" and not os.environ.get(PG_URL_ENV):
        if os.environ.get("BCM_TEST_REQUIRE_POSTGRES") == "1":
            raise RuntimeError(f"BCM_TEST_REQUIRE_POSTGRES=1 but {PG_URL_ENV} is not set")
        pytest.skip(f"PostgreSQL live-server tests need {PG_URL_ENV}")
    return str(request.param)


@pytest.fixture(scope="session")
def live_server(live_kind: str) -> Iterator[LiveServer]:
    """One live server per dialect, shared by the modules (a test may kill and restart it)."""
    with running_server(live_kind) as server:
        yield server


@pytest.fixture(scope="module")
def write_key(live_server: LiveServer) -> str:
    return live_server.create_key("reliability-a", "write")


@pytest.fixture(scope="module")
def read_key(live_server: LiveServer) -> str:
    return live_server.create_key("reliability-a", "read")


@pytest.fixture(scope="module")
def other_write_key(live_server: LiveServer) -> str:
    """A write key of a second organization, for the isolation tests."""
    return live_server.create_key("reliability-b", "write")
