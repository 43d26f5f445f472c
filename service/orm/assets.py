"""Assets (machines) and their measurement points (a sensor on a bearing housing)."""

from __future__ import annotations

import uuid
from datetime import datetime

from sqlalchemy import Float, ForeignKey, Integer, String, Text, UniqueConstraint, Uuid
from sqlalchemy.orm import Mapped, mapped_column, relationship

from service.orm.base import Base
from service.orm.types import UTCDateTime, new_id, utcnow


class Asset(Base):
    """A machine of an organization."""

    __tablename__ = "assets"
    __table_args__ = (
        UniqueConstraint("organization_id", "name", name="uq_assets_organization_id_name"),
    )

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE"), index=True
    )
    name: Mapped[str] = mapped_column(String(200))
    description: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    points: Mapped[list[Point]] = relationship(back_populates="asset", passive_deletes=True)


class Point(Base):
    """A measurement point: one sensor on one bearing of an asset.

    ``bearing_name`` is a catalogue name, or the name of the organization's bearing
    ``bearing_id`` when that is set.
    """

    __tablename__ = "points"
    __table_args__ = (UniqueConstraint("asset_id", "name", name="uq_points_asset_id_name"),)

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE"), index=True
    )
    asset_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("assets.id", ondelete="CASCADE"), index=True
    )
    name: Mapped[str] = mapped_column(String(200))
    bearing_name: Mapped[str] = mapped_column(String(200))
    bearing_id: Mapped[uuid.UUID | None] = mapped_column(
        ForeignKey("bearings.id", ondelete="RESTRICT"), index=True
    )
    direction: Mapped[str] = mapped_column(String(16))
    load_n: Mapped[float | None] = mapped_column(Float)
    # the ISO 20816-3 class of the machine: group 1 (> 300 kW) or 2 (15-300 kW), support
    machine_group: Mapped[int | None] = mapped_column(Integer)
    support: Mapped[str | None] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    asset: Mapped[Asset] = relationship(back_populates="points")
