"""Webhook endpoints: register (with a new secret), list, delete, and their deliveries."""

from __future__ import annotations

import secrets
import uuid

from sqlalchemy import select
from sqlalchemy.orm import Session

from service.errors import NotFound, Unprocessable
from service.orm.monitoring import WebhookDelivery, WebhookEndpoint
from service.webhooks.schemas import (
    DeliveryRead,
    WebhookCreate,
    WebhookCreated,
    WebhookRead,
)
from service.webhooks.targets import TargetRefused, check_target

_SECRET_PREFIX = "whsec_"


def _get(session: Session, org_id: uuid.UUID, endpoint_id: uuid.UUID) -> WebhookEndpoint:
    endpoint = session.scalars(
        select(WebhookEndpoint).where(
            WebhookEndpoint.organization_id == org_id, WebhookEndpoint.id == endpoint_id
        )
    ).one_or_none()
    if endpoint is None:
        raise NotFound(f"no webhook {endpoint_id}")
    return endpoint


def create_webhook(
    session: Session, org_id: uuid.UUID, payload: WebhookCreate, *, allow_local: bool
) -> WebhookCreated:
    url = str(payload.url)
    try:
        check_target(url, allow_local=allow_local, must_resolve=False)
    except TargetRefused as exc:
        raise Unprocessable(f"url: {exc}") from None
    endpoint = WebhookEndpoint(
        organization_id=org_id,
        url=url,
        secret=_SECRET_PREFIX + secrets.token_urlsafe(32),
        description=payload.description,
    )
    session.add(endpoint)
    session.flush()
    return WebhookCreated.model_validate(endpoint, from_attributes=True)


def list_webhooks(session: Session, org_id: uuid.UUID) -> list[WebhookRead]:
    rows = session.scalars(
        select(WebhookEndpoint)
        .where(WebhookEndpoint.organization_id == org_id)
        .order_by(WebhookEndpoint.created_at, WebhookEndpoint.id)
    )
    return [WebhookRead.model_validate(row, from_attributes=True) for row in rows]


def delete_webhook(session: Session, org_id: uuid.UUID, endpoint_id: uuid.UUID) -> None:
    """Delete an endpoint; its undelivered events go with it."""
    session.delete(_get(session, org_id, endpoint_id))
    session.flush()


def list_deliveries(
    session: Session, org_id: uuid.UUID, endpoint_id: uuid.UUID, *, limit: int
) -> list[DeliveryRead]:
    endpoint = _get(session, org_id, endpoint_id)
    rows = session.scalars(
        select(WebhookDelivery)
        .where(WebhookDelivery.endpoint_id == endpoint.id)
        .order_by(WebhookDelivery.created_at.desc(), WebhookDelivery.id.desc())
        .limit(limit)
    )
    return [DeliveryRead.model_validate(row, from_attributes=True) for row in rows]
