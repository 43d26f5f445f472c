"""Scoring over HTTP: every record POSTed to a running bearing-cm API, its diagnosis read
back.

* Bounded concurrency: at most ``concurrency`` requests in flight (a thread pool around
  one ``httpx.Client``, whose connection pool is sized to match).
* Retries: connection errors, timeouts, 5xx and 429 are retried with exponential backoff
  (full jitter) up to ``retries`` times; any other 4xx is the record's error at once.
* No double storage: each POST carries an ``Idempotency-Key`` derived from the SHA-256 of
  the file's bytes and the query parameters, so a retry after a lost response, or a whole
  second run, finds the record already stored instead of storing it again.
* The geometries of ``bearings.csv`` that differ from the built-in catalogue are defined
  for the key's organization first (``POST /v1/bearings``), so that the server uses the
  same geometry as an in-process run.
"""

from __future__ import annotations

import hashlib
import json
import math
import random
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import PurePath
from typing import Any

import httpx

from model.bearing import CATALOGUE, BearingGeometry
from service.evaluation.runner import (
    RecordResult,
    RecordTask,
    content_hash,
    content_type_for,
    error_result,
    result_from_diagnosis,
)

RETRY_STATUS = frozenset({429, 500, 502, 503, 504})
RERUN_ATTEMPTS = 3
_MM = 1e-3


class ServerError(RuntimeError):
    """The server refused a request (4xx) or kept failing after every retry."""


class _Api:
    """The few calls evaluate makes, each with retries and backoff."""

    def __init__(
        self,
        client: httpx.Client,
        *,
        retries: int,
        backoff_s: float,
        max_backoff_s: float,
    ) -> None:
        self.client = client
        self.retries = retries
        self.backoff_s = backoff_s
        self.max_backoff_s = max_backoff_s
        self.unreachable = False

    def request(self, method: str, url: str, **kwargs: Any) -> httpx.Response:
        if self.unreachable:
            # Another request already spent every retry on it: fail fast, not 119 times.
            raise ServerError(f"{method} {url} not tried: the server is unreachable")
        last: str = ""
        transport_failed = False
        for attempt in range(self.retries + 1):
            if attempt:
                # Full jitter: spreads the retries of concurrent requests after a restart.
                cap = min(self.max_backoff_s, self.backoff_s * 2 ** (attempt - 1))
                time.sleep(random.uniform(0.5 * cap, cap))
            try:
                response = self.client.request(method, url, **kwargs)
            except httpx.TransportError as exc:  # refused, reset, timed out
                last = f"{type(exc).__name__}: {exc}"
                transport_failed = True
                continue
            transport_failed = False
            if response.status_code in RETRY_STATUS:
                last = f"HTTP {response.status_code}: {_detail(response)}"
                continue
            return response
        if transport_failed:
            self.unreachable = True
        raise ServerError(f"{method} {url} failed after {self.retries + 1} attempts ({last})")


def run_on_server(
    tasks: Sequence[RecordTask],
    *,
    base_url: str,
    api_key: str,
    geometries: Mapping[str, BearingGeometry],
    concurrency: int = 4,
    retries: int = 12,
    backoff_s: float = 0.25,
    max_backoff_s: float = 8.0,
    timeout_s: float = 300.0,
) -> Iterator[RecordResult]:
    """POST each task's record to ``base_url`` and yield the results as they complete."""
    if concurrency < 1:
        raise ValueError(f"concurrency must be >= 1, got {concurrency}")
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    headers = {"Authorization": f"Bearer {api_key}"}
    with httpx.Client(
        base_url=base_url.rstrip("/"), headers=headers, timeout=timeout_s, limits=limits
    ) as client:
        api = _Api(client, retries=retries, backoff_s=backoff_s, max_backoff_s=max_backoff_s)
        names = _server_bearings(api, tasks, geometries)
        with ThreadPoolExecutor(max_workers=concurrency) as pool:
            futures = {
                pool.submit(_score, api, task, names[task.spec.bearing_model]): task
                for task in tasks
            }
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:
                    yield error_result(futures[future], f"{type(exc).__name__}: {exc}")


def idempotency_key(data: bytes, params: Mapping[str, Any]) -> str:
    """Key of one record POST: the file's content hash and the query parameters.

    The same bytes with the same parameters always give the same key, so a retried or
    repeated POST is answered with the stored record; the same bytes under other
    parameters (another rpm or load) are another record.
    """
    digest = hashlib.sha256()
    digest.update(content_hash(data).encode())
    digest.update(json.dumps(dict(params), sort_keys=True).encode())
    return f"bcm-evaluate-{digest.hexdigest()[:48]}"


def _score(api: _Api, task: RecordTask, bearing: str) -> RecordResult:
    spec = task.spec
    data = task.read_bytes()
    params: dict[str, Any] = {"bearing": bearing}
    if spec.fs_hz is not None:
        params["fs_hz"] = spec.fs_hz
    if spec.rpm is not None:
        params["rpm"] = spec.rpm
    if spec.load_n is not None:
        params["load_n"] = spec.load_n
    if spec.channel is not None:
        params["channel"] = spec.channel
    headers = {
        "Idempotency-Key": idempotency_key(data, params),
        "Content-Type": content_type_for(PurePath(spec.file).name),
    }
    posted = api.request("POST", "/v1/records", params=params, content=data, headers=headers)
    if posted.status_code not in (200, 201):
        return error_result(task, f"POST /v1/records: HTTP {posted.status_code}: {_detail(posted)}")
    record = posted.json()
    record_id = str(record["id"])
    diagnosis = _latest_diagnosis(api, record_id)
    reruns = 0
    while diagnosis is None or _model_matching(diagnosis) != task.model_matching:
        if reruns == RERUN_ATTEMPTS:
            return error_result(task, f"record {record_id}: no diagnosis as asked after re-runs")
        reruns += 1
        # Not diagnosed on ingest, or not as asked, or the run was lost with a crashed
        # server (a 201 can precede the commit): run it as asked, then read it back.
        body = {"model_matching": task.model_matching, "load_n": spec.load_n}
        rerun = api.request("POST", f"/v1/records/{record_id}/diagnoses", json=body)
        if rerun.status_code != 201:
            return error_result(
                task,
                f"POST /v1/records/{record_id}/diagnoses: HTTP {rerun.status_code}: "
                f"{_detail(rerun)}",
            )
        diagnosis = _latest_diagnosis(api, record_id)
    return result_from_diagnosis(
        task,
        diagnosis,
        fs_hz=_float(record.get("fs_hz"), spec.fs_hz),
        rpm=_float(record.get("rpm"), spec.rpm),
        record_id=record_id,
    )


def _latest_diagnosis(api: _Api, record_id: str) -> dict[str, Any] | None:
    """The stored diagnosis as a later client reads it (None: there is none yet)."""
    got = api.request("GET", f"/v1/records/{record_id}/diagnosis")
    if got.status_code == 404:
        return None
    if got.status_code != 200:
        raise ServerError(f"GET /v1/records/{record_id}/diagnosis: HTTP {got.status_code}")
    return dict(got.json())


def _model_matching(diagnosis: Mapping[str, Any]) -> bool | None:
    parameters = diagnosis.get("parameters") or {}
    return parameters.get("model_matching", diagnosis.get("model_matching"))


def _server_bearings(
    api: _Api, tasks: Sequence[RecordTask], geometries: Mapping[str, BearingGeometry]
) -> dict[str, str]:
    """Manifest bearing name -> the name the server knows the same geometry by."""
    names: dict[str, str] = {}
    for task in tasks:
        name = task.spec.bearing_model
        if name in names:
            continue
        geometry = task.spec.geometry
        if name not in geometries or CATALOGUE.get(name) == geometry:
            names[name] = name  # the server's catalogue has the very same entry
        else:
            names[name] = _define_bearing(api, geometry)
    return names


def _define_bearing(api: _Api, geometry: BearingGeometry) -> str:
    body = {
        "n_balls": geometry.n_balls,
        # 12 digits give back the text of bearings.csv, so the server's mm * 1e-3 is
        # bit for bit the in-process geometry.
        "ball_diameter_mm": float(f"{geometry.ball_diameter_m / _MM:.12g}"),
        "pitch_diameter_mm": float(f"{geometry.pitch_diameter_m / _MM:.12g}"),
        "contact_angle_deg": float(f"{math.degrees(geometry.contact_angle_rad):.12g}"),
        "source": geometry.source or "bearings.csv of an evaluated dataset",
    }
    # The manifest's name when it is free; a name tagged with the geometry otherwise
    # (a catalogue name redefined by bearings.csv, or an older different definition).
    tag = hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:8]
    for name in (geometry.name, f"{geometry.name} [{tag}]"):
        existing = api.request("GET", f"/v1/bearings/{name}")
        if existing.status_code == 200:
            if not existing.json().get("builtin") and _same_ball_set(existing.json(), body):
                return name
            continue
        created = api.request("POST", "/v1/bearings", json={"name": name, **body})
        if created.status_code == 201:
            return name
        if created.status_code != 409:
            raise ServerError(
                f"POST /v1/bearings {name!r}: HTTP {created.status_code}: {_detail(created)}"
            )
    raise ServerError(f"cannot define bearing {geometry.name!r} on the server")


def _same_ball_set(read: Mapping[str, Any], body: Mapping[str, Any]) -> bool:
    keys = ("n_balls", "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg")
    return all(math.isclose(float(read[k]), float(body[k]), rel_tol=1e-12) for k in keys)


def _detail(response: httpx.Response) -> str:
    try:
        body = response.json()
    except ValueError:
        return response.text[:200]
    if isinstance(body, dict):
        return str(body.get("detail") or body.get("title") or body)[:500]
    return str(body)[:500]


def _float(value: Any, default: float | None) -> float | None:
    return default if value is None else float(value)
