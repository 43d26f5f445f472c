"""Sessions of the web console: a signed-in browser, tied to the API key it signed in with."""

from __future__ import annotations

import uuid
from datetime import datetime

from sqlalchemy import ForeignKey, String, Uuid
from sqlalchemy.orm import Mapped, mapped_column

from service.orm.base import Base
from service.orm.types import UTCDateTime, new_id, utcnow


class UiSession(Base):
    """A console session. The browser holds a random token in an HttpOnly cookie; only its
    SHA-256 is kept, so a copy of the table opens no session. Revoking the API key (or
    deleting it) ends its sessions; ``csrf_token`` must accompany every change."""

    __tablename__ = "ui_sessions"

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    api_key_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("api_keys.id", ondelete="CASCADE"), index=True
    )
    csrf_token: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)
