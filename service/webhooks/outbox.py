"""The outbox: an event becomes one delivery row per endpoint of its organization, in
the transaction of whatever caused it, so an event is stored exactly when its cause is."""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from service.orm.monitoring import WebhookDelivery, WebhookEndpoint


def enqueue_event(
    session: Session, org_id: uuid.UUID, event_type: str, data: dict[str, Any]
) -> uuid.UUID | None:
    """Queue ``data`` as event ``event_type`` for every endpoint of the organization;
    its id (None when the organization has no endpoint)."""
    endpoints = list(
        session.scalars(select(WebhookEndpoint.id).where(WebhookEndpoint.organization_id == org_id))
    )
    if not endpoints:
        return None
    event_id = uuid.uuid4()
    now = datetime.now(UTC)
    body = {"id": str(event_id), "type": event_type, "created_at": now.isoformat(), "data": data}
    for endpoint_id in endpoints:
        session.add(
            WebhookDelivery(
                organization_id=org_id,
                endpoint_id=endpoint_id,
                event_id=event_id,
                event_type=event_type,
                payload=body,
                created_at=now,
                attempts=0,
                next_attempt_at=now,
            )
        )
    session.flush()
    return event_id
