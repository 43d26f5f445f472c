"""Diagnoses of records, and the persisted simulator signature libraries."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, CheckConstraint, Float, ForeignKey, Index, Integer, String, Text, Uuid
from sqlalchemy.orm import Mapped, mapped_column

from service.orm.base import Base
from service.orm.types import UTCDateTime, new_id, utcnow


class Diagnosis(Base):
    """One run of ``model.diagnosis.diagnose`` on a record; a record may have several
    (re-runs with another load, without model matching, after an algorithm update).

    ``result`` is the engine's report whole, as ``Diagnosis.to_dict()`` gives it. The
    columns beside it are what SQL filters, sorts or trends on: ``verdict``,
    ``confidence`` and ``size_mm`` are copies of the result's (listings, the fleet's
    order, the size-growth baseline), the levels are the record's. ``point_id``,
    ``asset_id`` and ``measured_at`` are copied from the record (which never changes
    them) so that listings and trends filter and page on this table alone.
    """

    __tablename__ = "diagnoses"
    __table_args__ = (
        CheckConstraint("confidence >= 0 AND confidence <= 1", name="confidence"),
        # listing newest measurement first, the latest diagnosis of a record, trends
        Index("ix_diagnoses_org_measured_at_id", "organization_id", "measured_at", "id"),
        Index("ix_diagnoses_record_created_at", "record_id", "created_at"),
        Index("ix_diagnoses_point_measured_at", "point_id", "measured_at"),
    )

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    record_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("records.id", ondelete="CASCADE"))
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE")
    )
    point_id: Mapped[uuid.UUID | None] = mapped_column(ForeignKey("points.id", ondelete="CASCADE"))
    asset_id: Mapped[uuid.UUID | None] = mapped_column(
        ForeignKey("assets.id", ondelete="CASCADE"), index=True
    )
    measured_at: Mapped[datetime] = mapped_column(UTCDateTime)
    verdict: Mapped[str] = mapped_column(String(16))
    confidence: Mapped[float] = mapped_column(Float)
    size_mm: Mapped[float | None] = mapped_column(Float)
    # the engine's report: speed, band, fault frequencies, evidence, interval, notes, ...
    result: Mapped[dict[str, Any]] = mapped_column(JSON)
    algorithm_version: Mapped[str] = mapped_column(String(64))
    # the inputs: load_n and where it came from, model_matching, bearing, rpm, fs_hz
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    # overall levels of the record (model.signal.levels), null on rows made before them
    rms_m_s2: Mapped[float | None] = mapped_column(Float)
    peak_m_s2: Mapped[float | None] = mapped_column(Float)
    crest_factor: Mapped[float | None] = mapped_column(Float)
    kurtosis: Mapped[float | None] = mapped_column(Float)
    rms_velocity_mm_s: Mapped[float | None] = mapped_column(Float)
    envelope_rms_m_s2: Mapped[float | None] = mapped_column(Float)
    iso20816_zone: Mapped[str | None] = mapped_column(String(1))


class SignatureLibraryEntry(Base):
    """A simulated signature library (``model.diagnosis.signatures``), kept so that a
    restart or another replica does not simulate it again. ``key`` is the library key,
    which already names the signature version, bearing, speed and load bins."""

    __tablename__ = "signature_libraries"

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    key: Mapped[str] = mapped_column(String(512), unique=True)
    signature_version: Mapped[str] = mapped_column(String(32))
    algorithm_version: Mapped[str] = mapped_column(String(64))
    payload: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class DiagnosisJob(Base):
    """The diagnosis a record awaits: the durable queue every API process takes work from.

    One row per record, added with it in one transaction. ``pending`` rows are claimed
    (``attempts`` + 1, ``claimed_by``, a lease until ``lease_expires_at`` that the holder
    renews while it works); a holder that dies stops renewing, and once its lease has
    expired any process claims the row again. ``attempts`` fences a holder whose lease
    was taken over: only the current claim may end the job. ``done`` and ``failed`` rows
    are settled; ``last_error`` says what went wrong last.
    """

    __tablename__ = "diagnosis_jobs"
    __table_args__ = (
        CheckConstraint("status IN ('pending', 'done', 'failed')", name="status"),
        Index("ix_diagnosis_jobs_status_lease", "status", "lease_expires_at"),
    )

    record_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("records.id", ondelete="CASCADE"), primary_key=True
    )
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE")
    )
    status: Mapped[str] = mapped_column(String(16), default="pending")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    claimed_by: Mapped[str | None] = mapped_column(String(200))
    last_error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
