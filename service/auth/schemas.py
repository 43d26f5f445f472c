"""Bodies of ``/v1/keys``: an organization's API keys as its admin sees them."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class KeyRead(BaseModel):
    """An API key without its secret (only its SHA-256 is stored)."""

    id: uuid.UUID = Field(description="Key id (what DELETE /v1/keys/{key_id} takes).")
    prefix: str = Field(description="The visible start of the key, bcm_<12 hex digits>.")
    name: str | None = Field(description="The key's label.")
    role: Literal["read", "write", "admin"] = Field(description="What the key may do.")
    created_at: datetime = Field(description="When it was created (UTC).")
    revoked_at: datetime | None = Field(description="When it was revoked (UTC); null: active.")


class KeyList(BaseModel):
    """The organization's keys, oldest first, revoked ones included."""

    items: list[KeyRead]


class KeyCreate(BaseModel):
    """A new key of the caller's organization."""

    model_config = ConfigDict(extra="forbid")

    role: Literal["read", "write", "admin"] = Field(
        default="read", description="read, write (read and write) or admin (write and keys)."
    )
    name: str | None = Field(default=None, min_length=1, max_length=200, description="A label.")


class KeyCreated(KeyRead):
    """A key just created: ``key`` is shown this once and stored nowhere."""

    key: str = Field(description="The API key: send it as 'Authorization: Bearer <key>'.")
