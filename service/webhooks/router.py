"""``/v1/webhooks``: register the URLs that receive alarm changes and fault diagnoses."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from service.auth.deps import ReadPrincipal, WritePrincipal
from service.deps import SessionDep, SettingsDep
from service.routing import TransactionRoute
from service.webhooks import service
from service.webhooks.schemas import DeliveryList, WebhookCreate, WebhookCreated, WebhookList

router = APIRouter(prefix="/webhooks", tags=["webhooks"], route_class=TransactionRoute)


@router.post(
    "",
    response_model=WebhookCreated,
    status_code=status.HTTP_201_CREATED,
    summary="Register a webhook",
)
def create_webhook(
    payload: WebhookCreate, principal: WritePrincipal, session: SessionDep, settings: SettingsDep
) -> WebhookCreated:
    """Register a URL; the answer holds its signing secret, shown only this once.

    A URL that names this host or a link-local address (a cloud metadata service), as a
    literal or through DNS, is refused with a 422.
    """
    return service.create_webhook(
        session, principal.org_id, payload, allow_local=settings.webhook_allow_local
    )


@router.get("", response_model=WebhookList, summary="List webhooks")
def list_webhooks(principal: ReadPrincipal, session: SessionDep) -> WebhookList:
    """The organization's webhook endpoints (without their secrets)."""
    return WebhookList(items=service.list_webhooks(session, principal.org_id))


@router.get(
    "/{webhook_id}/deliveries", response_model=DeliveryList, summary="Deliveries of a webhook"
)
def list_deliveries(
    webhook_id: uuid.UUID,
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    limit: Annotated[int, Query(ge=1, description="Most deliveries returned.")] = 50,
) -> DeliveryList:
    """The endpoint's latest deliveries: attempts, status, next try."""
    items = service.list_deliveries(
        session, principal.org_id, webhook_id, limit=min(limit, settings.max_page_size)
    )
    return DeliveryList(items=items)


@router.delete(
    "/{webhook_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Delete a webhook",
)
def delete_webhook(
    webhook_id: uuid.UUID, principal: WritePrincipal, session: SessionDep
) -> Response:
    """Stop sending events to this endpoint (its pending deliveries are dropped)."""
    service.delete_webhook(session, principal.org_id, webhook_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)
