"""Request and response bodies of ``/v1/webhooks``."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Annotated

from pydantic import AnyHttpUrl, BaseModel, ConfigDict, Field, UrlConstraints


class WebhookCreate(BaseModel):
    """A URL to POST the organization's events to."""

    model_config = ConfigDict(extra="forbid")

    url: Annotated[AnyHttpUrl, UrlConstraints(max_length=2000)] = Field(
        description="http(s) URL that receives the events (at most 2000 characters)."
    )
    description: str | None = Field(default=None, max_length=2000, description="Free text.")


class WebhookRead(BaseModel):
    """A registered webhook endpoint."""

    id: uuid.UUID = Field(description="Endpoint id.")
    url: str = Field(description="Where the events go.")
    description: str | None = Field(description="Free text.")
    created_at: datetime = Field(description="When it was registered (UTC).")


class WebhookCreated(WebhookRead):
    """A new endpoint, with its signing secret: shown once, keep it."""

    secret: str = Field(
        description="HMAC-SHA256 key of the BCM-Signature header (t=<unix time>,v1=<hex of "
        "HMAC(secret, '<t>.<body>')>)."
    )


class WebhookList(BaseModel):
    """The organization's endpoints."""

    items: list[WebhookRead] = Field(description="Oldest first.")


class DeliveryRead(BaseModel):
    """One event for one endpoint and how its delivery goes."""

    id: uuid.UUID = Field(description="Delivery id.")
    event_id: uuid.UUID = Field(description="Event id (BCM-Event-Id): the deduplication key.")
    event_type: str = Field(description="alarm.changed or diagnosis.fault.")
    created_at: datetime = Field(description="When the event happened (UTC).")
    attempts: int = Field(description="POSTs made so far.")
    next_attempt_at: datetime = Field(description="When the next attempt is due (UTC).")
    delivered_at: datetime | None = Field(description="When a 2xx answer came (UTC).")
    last_status: int | None = Field(description="HTTP status of the last attempt.")
    last_error: str | None = Field(description="Why the last attempt failed.")


class DeliveryList(BaseModel):
    """Deliveries of an endpoint, newest first."""

    items: list[DeliveryRead] = Field(description="The most recent deliveries.")
