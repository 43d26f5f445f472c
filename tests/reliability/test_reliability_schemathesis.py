"""Schemathesis against the OpenAPI schema, in process (ASGI), with a valid write key.

Every operation gets generated cases, valid (positive) and invalid (negative); each
response must not be a server error and must conform to the schema (status code,
content type, headers, body). Path ids are sometimes real ids of this organization's
objects, so the cases reach past the 404. ``make test`` runs about 500 cases;
``make test-long`` at least 5,000.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from hypothesis.errors import Unsatisfiable

schemathesis = pytest.importorskip("schemathesis")
from schemathesis import GenerationMode  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.core.failures import FailureGroup  # noqa: E402
from schemathesis.specs.openapi.checks import (  # noqa: E402
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
]
BEARING = "6205-2RS JEM SKF"


class Api:
    """The app, its schema, a write key and a few real objects of the key's organization."""

    def __init__(self, app: Any, client: Any, key: str, ids: dict[str, str]) -> None:
        self.app = app
        self.client = client
        self.key = key
        self.ids = ids
        self.schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Api]:
    from fastapi.testclient import TestClient

    from service.auth.service import create_key
    from service.config import Settings
    from service.db import migrate, session_scope
    from service.main import create_app

    root = tmp_path_factory.mktemp("schemathesis")
    url = f"sqlite:///{root / 'api.db'}"
    migrate(url)
    settings_ = Settings(
        database_url=url,
        data_dir=root / "data",
        max_simulation_s=0.05,
        max_simulation_steps=20_000,
    )
    app = create_app(settings_)
    with session_scope(app.state.engine) as session:
        key = create_key(session, organization="schemathesis", role="write").token
    with TestClient(app) as client:
        if "/v1/records" not in client.get("/openapi.json").json()["paths"]:
            pytest.skip("the /v1 routes are not in this build yet")
        ids = _seed(client, key)
        yield Api(app, client, key, ids)
    app.state.engine.dispose()


def _seed(client: Any, key: str) -> dict[str, str]:
    auth = {"Authorization": f"Bearer {key}"}
    asset = client.post("/v1/assets", json={"name": "fuzzed pump"}, headers=auth)
    assert asset.status_code == 201, asset.text
    point = client.post(
        f"/v1/assets/{asset.json()['id']}/points",
        json={"name": "DE", "bearing": BEARING, "direction": "radial"},
        headers=auth,
    )
    assert point.status_code == 201, point.text
    bearing = client.post(
        "/v1/bearings",
        json={"name": "fuzzed", "n_balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04},
        headers=auth,
    )
    assert bearing.status_code == 201, bearing.text
    rng = np.random.default_rng(5)
    samples = rng.normal(size=12_000).astype("<f4")
    record = client.post(
        "/v1/records",
        params={"point_id": point.json()["id"], "fs_hz": 12000, "rpm": 1797},
        content=samples.tobytes(),
        headers={**auth, "Content-Type": "application/octet-stream"},
    )
    assert record.status_code == 201, record.text
    return {
        "asset_id": asset.json()["id"],
        "point_id": point.json()["id"],
        "record_id": record.json()["id"],
        "bearing_ref": bearing.json()["id"],
        "bearing_id": bearing.json()["id"],
    }


def _operations(api: Api) -> list[Any]:
    operations = []
    for result in api.schema.get_all_operations():
        operations.append(result.ok())
    return operations


class Outcome:
    """What a Schemathesis run found."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.statuses: Counter[int] = Counter()
        self.failures: Counter[tuple[str, int, str]] = Counter()

    @property
    def cases(self) -> int:
        return sum(self.counts.values())

    def server_errors(self) -> list[str]:
        return [f"{n} x {k}" for k, n in self.failures.items() if k[1] >= 500]

    def schema_violations(self) -> list[str]:
        return [f"{n} x {k}" for k, n in self.failures.items() if k[1] < 500]


_OUTCOMES: dict[int, Outcome] = {}


def _run(api: Api, total_cases: int) -> Outcome:
    if total_cases in _OUTCOMES:
        return _OUTCOMES[total_cases]
    operations = _operations(api)
    assert len(operations) >= 10, [op.label for op in operations]
    per_operation = math.ceil(total_cases / len(operations))
    outcome = Outcome()
    auth = {"Authorization": f"Bearer {api.key}"}

    for operation in operations:
        for mode in (GenerationMode.POSITIVE, GenerationMode.NEGATIVE):
            strategy = operation.as_strategy(generation_mode=mode)
            n = max(per_operation // 2, 1)

            @settings(
                max_examples=n,
                deadline=None,
                database=None,
                derandomize=True,
                phases=[Phase.explicit, Phase.generate],
                suppress_health_check=list(HealthCheck),
            )
            @given(case=strategy, real_ids=st.booleans())
            def check(case: Any, real_ids: bool) -> None:
                if real_ids and case.path_parameters:
                    case.path_parameters = {
                        k: api.ids.get(k, v) for k, v in case.path_parameters.items()
                    }
                # a negative case may have dropped or mangled the key: always send a valid one
                case.headers = {**(case.headers or {}), **auth}
                outcome.counts[case.operation.label] += 1
                try:
                    response = case.call()
                except Exception as exc:  # the app raised: a 500 on a real server
                    outcome.statuses[500] += 1
                    key = (case.operation.label, 500, f"{type(exc).__name__}: {exc}"[:120])
                    outcome.failures[key] += 1
                    return
                outcome.statuses[response.status_code] += 1
                try:
                    case.validate_response(response, checks=CHECKS, headers=auth)
                except FailureGroup as group:
                    for failure in group.exceptions:
                        key = (case.operation.label, response.status_code, failure.title)
                        outcome.failures[key] += 1

            try:
                check()
            except Unsatisfiable:
                # nothing to make invalid (an operation without parameters or body)
                assert mode == GenerationMode.NEGATIVE, operation.label
    print(
        f"\nschemathesis: {outcome.cases} cases over {len(operations)} operations, "
        f"statuses {dict(sorted(outcome.statuses.items()))}, "
        f"{sum(outcome.failures.values())} failed checks"
    )
    for (label, status, title), n in sorted(outcome.failures.items()):
        print(f"  {n:5d} x {label} -> {status}: {title}")
    _OUTCOMES[total_cases] = outcome
    return outcome


FAST_CASES = int(os.environ.get("BCM_SCHEMATHESIS_CASES", "600"))
LONG_CASES = 5500


def test_schemathesis_finds_no_server_error(api: Api) -> None:
    outcome = _run(api, FAST_CASES)
    assert outcome.cases >= FAST_CASES // 2
    assert outcome.server_errors() == []


def test_schemathesis_finds_no_schema_violation(api: Api) -> None:
    assert _run(api, FAST_CASES).schema_violations() == []


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_schemathesis_5000_cases_find_no_server_error(api: Api) -> None:
    outcome = _run(api, LONG_CASES)
    assert outcome.cases >= 5000, outcome.counts
    assert outcome.server_errors() == []


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_schemathesis_5000_cases_find_no_schema_violation(api: Api) -> None:
    assert _run(api, LONG_CASES).schema_violations() == []


@pytest.mark.parametrize("field", ["rpm", "fs_hz"])
def test_a_subnormal_simulation_parameter_is_4xx(api: Api, field: str) -> None:
    body = {
        "bearing": BEARING,
        "defect": "ball",
        "load_n": 1000.0,
        "rpm": 1797.0,
        "size_mm": 0.2,
        "duration_s": 0.01,
        "fs_hz": 12000.0,
        "store": False,
    }
    body[field] = 5e-324
    answer = api.client.post(
        "/v1/simulations", json=body, headers={"Authorization": f"Bearer {api.key}"}
    )
    assert 400 <= answer.status_code < 500
