"""Bearing geometries defined by an organization (the built-in catalogue is in model)."""

from __future__ import annotations

import math
import uuid
from datetime import datetime
from typing import ClassVar

from sqlalchemy import (
    CheckConstraint,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
    Uuid,
)
from sqlalchemy.orm import Mapped, mapped_column

from model.bearing import BearingGeometry, FaultFrequencies, fault_orders
from service.orm.base import Base
from service.orm.types import UTCDateTime, new_id, utcnow


class Bearing(Base):
    """An organization's own bearing geometry (kinematics only: the API's units, mm/deg)."""

    __tablename__ = "bearings"
    __table_args__ = (
        UniqueConstraint("organization_id", "name", name="uq_bearings_organization_id_name"),
        CheckConstraint("n_balls >= 3", name="n_balls"),
        CheckConstraint("ball_diameter_mm > 0", name="ball_diameter_mm"),
        CheckConstraint("pitch_diameter_mm > ball_diameter_mm", name="pitch_diameter_mm"),
    )

    id: Mapped[uuid.UUID] = mapped_column(Uuid, primary_key=True, default=new_id)
    organization_id: Mapped[uuid.UUID] = mapped_column(
        ForeignKey("organizations.id", ondelete="CASCADE"), index=True
    )
    name: Mapped[str] = mapped_column(String(200))
    n_balls: Mapped[int] = mapped_column(Integer)
    ball_diameter_mm: Mapped[float] = mapped_column(Float)
    pitch_diameter_mm: Mapped[float] = mapped_column(Float)
    contact_angle_deg: Mapped[float] = mapped_column(Float, default=0.0)
    source: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    # the built-in catalogue is model.bearing's geometries, never rows
    builtin: ClassVar[bool] = False

    @property
    def geometry(self) -> BearingGeometry:
        """The model geometry (SI units); raises ``ParameterError`` when it is not one."""
        return BearingGeometry(
            name=self.name,
            n_balls=self.n_balls,
            ball_diameter_m=self.ball_diameter_mm * 1e-3,
            pitch_diameter_m=self.pitch_diameter_mm * 1e-3,
            contact_angle_rad=math.radians(self.contact_angle_deg),
            source=self.source or "",
        )

    @property
    def fault_orders(self) -> FaultFrequencies:
        """The fault frequencies in shaft orders."""
        return fault_orders(self.geometry)
