"""Records: one accelerometer recording, its metadata and where its samples are stored."""

from __future__ import annotations

import uuid
from datetime import datetime

from sqlalchemy import (
    BigInteger,
    CheckConstraint,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    UniqueConstraint,
    Uuid,
)
from sqlalchemy.orm import Mapped, mapped_column

from service.orm.base import Base
from service.orm.types import UTCDateTime, new_id, utcnow


class Record(Base):
    """One record. Its samples are a blob (``blob_key``, checked by ``blob_sha256``),
    written and fsynced before this row is committed.

    ``idempotency_key`` is the client's ``Idempotency-Key`` header: unique per
    organization, so that concurrent retries resolve to one record; ``request_sha256``
    fingerprints the request so that a key reused for another payload is refused.
    """

    __tablename__ = "records"
    __table_args__ = (
        UniqueConstraint(
            "organization_id", "idempotency_key", name="uq_records_organization_id_idempotency_key"
        ),
        CheckConstraint("fs_hz > 0", name="fs_hz"),
        CheckConstraint("rpm > 0", name="rpm"),
        CheckConstraint("n_samples > 0", name="n_samples"),
        Index("ix_records_org_measured_at_id", "organization_id", "measured_at", "id"),
    )

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE")
    )
    point_id: Mapped[uuid.UUID | None] = mapped_column(
        ForeignKey("points.id", ondelete="RESTRICT"), index=True
    )
    # copied from the point so that the asset filter needs no join
    asset_id: Mapped[uuid.UUID | None] = mapped_column(
        ForeignKey("assets.id", ondelete="RESTRICT"), index=True
    )
    bearing_name: Mapped[str] = mapped_column(String(200))
    bearing_id: Mapped[uuid.UUID | None] = mapped_column(
        ForeignKey("bearings.id", ondelete="RESTRICT"), index=True
    )
    fs_hz: Mapped[float] = mapped_column(Float)
    rpm: Mapped[float] = mapped_column(Float)
    load_n: Mapped[float | None] = mapped_column(Float)
    units: Mapped[str] = mapped_column(String(8))
    n_samples: Mapped[int] = mapped_column(Integer)
    # the blob's sample type: float16, float32 or float64 (what the client sent, else float64)
    dtype: Mapped[str] = mapped_column(
        String(8),
        CheckConstraint("dtype IN ('float16', 'float32', 'float64')", name="dtype"),
        server_default="float64",
    )
    source_format: Mapped[str] = mapped_column(String(16))
    measured_at: Mapped[datetime] = mapped_column(UTCDateTime)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    blob_key: Mapped[str] = mapped_column(String(300))
    blob_sha256: Mapped[str] = mapped_column(String(64))
    blob_bytes: Mapped[int] = mapped_column(BigInteger)
    idempotency_key: Mapped[str | None] = mapped_column(String(255))
    request_sha256: Mapped[str | None] = mapped_column(String(64))

    @property
    def duration_s(self) -> float:
        """Length of the record in seconds."""
        return self.n_samples / self.fs_hz
