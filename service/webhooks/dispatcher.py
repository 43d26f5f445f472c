"""The dispatcher: sends the due outbox rows, retries failures with exponential backoff.

A delivery is claimed by moving its ``next_attempt_at`` a lease ahead with a conditional
``UPDATE`` (the row is taken by whoever changes it first, so several replicas never send
one attempt twice), and committed before the POST; a process killed during the POST
leaves the row to be sent again when the lease runs out. Nothing is ever dropped: after
each failure the wait doubles up to ``webhook_backoff_max_s``, and the row stays until a
2xx answer. Delivery is therefore at least once; the ``BCM-Event-Id`` header (the
``id`` of the body) is the receiver's deduplication key.
"""

from __future__ import annotations

import json
import logging
import random
import threading
import uuid
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import httpx
from sqlalchemy import Engine, select, update

from service.db import session_scope
from service.orm.monitoring import WebhookDelivery, WebhookEndpoint
from service.webhooks.signing import SIGNATURE_HEADER, sign
from service.webhooks.targets import TargetRefused, check_target

logger = logging.getLogger("bearing_cm.webhooks")

_BATCH = 50
_ERROR_CHARS = 500


@dataclass(frozen=True)
class RetryPolicy:
    """How long to wait after the ``n``-th failed attempt: ``base * 2**(n-1)``, capped,
    plus up to 10 % of jitter so that many failed rows do not come back together."""

    base_s: float = 5.0
    max_s: float = 3600.0
    timeout_s: float = 10.0
    lease_s: float = 60.0
    allow_local: bool = False  # send to loopback / link-local receivers too

    def delay_s(self, attempts: int, rng: random.Random) -> float:
        return min(self.base_s * 2.0 ** (attempts - 1), self.max_s) * (1.0 + 0.1 * rng.random())


def _claim(engine: Engine, now: datetime, policy: RetryPolicy) -> list[uuid.UUID]:
    claimed = []
    with session_scope(engine) as session:
        due = session.execute(
            select(WebhookDelivery.id, WebhookDelivery.next_attempt_at)
            .where(WebhookDelivery.delivered_at.is_(None), WebhookDelivery.next_attempt_at <= now)
            .order_by(WebhookDelivery.next_attempt_at, WebhookDelivery.id)
            .limit(_BATCH)
        ).all()
        lease = now + timedelta(seconds=policy.lease_s)
        for delivery_id, when in due:
            taken = session.execute(
                update(WebhookDelivery)
                .where(
                    WebhookDelivery.id == delivery_id,
                    WebhookDelivery.next_attempt_at == when,
                    WebhookDelivery.delivered_at.is_(None),
                )
                .values(next_attempt_at=lease)
            )
            if taken.rowcount == 1:  # type: ignore[attr-defined]
                claimed.append(delivery_id)
    return claimed


def _send(
    client: httpx.Client, url: str, secret: str, row: WebhookDelivery, *, allow_local: bool
) -> tuple[int | None, str | None]:
    try:  # again at each attempt: what the name resolves to may have changed
        check_target(url, allow_local=allow_local, must_resolve=True)
    except TargetRefused as exc:
        return None, f"refused: {exc}"[:_ERROR_CHARS]
    body = json.dumps(row.payload, separators=(",", ":"), sort_keys=True).encode()
    headers = {
        "Content-Type": "application/json",
        "User-Agent": "bearing-cm-webhooks",
        "BCM-Event-Id": str(row.event_id),
        "BCM-Event-Type": row.event_type,
        SIGNATURE_HEADER: sign(secret, body),
    }
    try:
        response = client.post(url, content=body, headers=headers)
    except httpx.HTTPError as exc:
        return None, f"{type(exc).__name__}: {exc}"[:_ERROR_CHARS]
    if 200 <= response.status_code < 300:
        return response.status_code, None
    return response.status_code, f"HTTP {response.status_code}: {response.text}"[:_ERROR_CHARS]


def deliver_due(
    engine: Engine,
    *,
    policy: RetryPolicy,
    client: httpx.Client,
    rng: random.Random | None = None,
    now: datetime | None = None,
) -> int:
    """Send every delivery due at ``now``; how many were delivered."""
    rng = rng or random.Random()
    delivered = 0
    for delivery_id in _claim(engine, now or datetime.now(UTC), policy):
        with session_scope(engine) as session:
            row = session.get(WebhookDelivery, delivery_id)
            endpoint = session.get(WebhookEndpoint, row.endpoint_id) if row else None
            if row is None or endpoint is None:
                continue
            target = (endpoint.url, endpoint.secret)
        status, error = _send(client, *target, row, allow_local=policy.allow_local)
        with session_scope(engine) as session:
            row = session.get(WebhookDelivery, delivery_id)
            if row is None:  # its endpoint was deleted meanwhile
                continue
            row.attempts += 1
            row.last_status = status
            row.last_error = error
            finished = datetime.now(UTC)
            if error is None:
                row.delivered_at = finished
                delivered += 1
            else:
                wait = policy.delay_s(row.attempts, rng)
                row.next_attempt_at = finished + timedelta(seconds=wait)
                logger.info(
                    "webhook %s to %s failed (attempt %d, next in %.0f s): %s",
                    row.event_id, target[0], row.attempts, wait, error,
                )  # fmt: skip
    return delivered


class Dispatcher:
    """A thread that runs :func:`deliver_due` every ``poll_s`` until stopped."""

    def __init__(self, engine: Engine, *, policy: RetryPolicy, poll_s: float) -> None:
        self._engine = engine
        self._policy = policy
        self._poll_s = poll_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="bcm-webhooks", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=self._policy.timeout_s + 5)
            self._thread = None

    def _run(self) -> None:
        rng = random.Random()
        with httpx.Client(timeout=self._policy.timeout_s, follow_redirects=False) as client:
            while not self._stop.is_set():
                try:
                    deliver_due(self._engine, policy=self._policy, client=client, rng=rng)
                except Exception:  # a database hiccup: log it and try again later
                    logger.exception("webhook dispatch failed")
                self._stop.wait(self._poll_s)
