"""Request and response bodies of ``/v1/bearings``."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any

from pydantic import AliasChoices, BaseModel, ConfigDict, Field, field_validator

from service.fields import FreeText, Name


def _order(name: str, description: str) -> Any:
    # read from model.bearing.fault_orders() too, whose fields end in _hz
    return Field(validation_alias=AliasChoices(name, f"{name}_hz"), description=description)


class FaultOrders(BaseModel):
    """Fault frequencies in shaft orders (multiples of the shaft rotation rate)."""

    model_config = ConfigDict(from_attributes=True)

    ftf: float = _order("ftf", "Fundamental train (cage) frequency / shaft rate.")
    bpfo: float = _order("bpfo", "Ball-pass frequency, outer race / shaft rate.")
    bpfi: float = _order("bpfi", "Ball-pass frequency, inner race / shaft rate.")
    bsf: float = _order("bsf", "Ball-spin frequency / shaft rate.")


class BearingCreate(BaseModel):
    """An organization's own bearing geometry (kinematics only)."""

    model_config = ConfigDict(extra="forbid")

    name: Name = Field(description="Name, unique in the organization.")
    n_balls: int = Field(ge=3, le=200, description="Number of rolling elements Z.")
    ball_diameter_mm: float = Field(ge=0.01, le=1000, description="Ball diameter d in mm.")
    pitch_diameter_mm: float = Field(ge=0.1, le=10_000, description="Pitch diameter D in mm.")
    contact_angle_deg: float = Field(
        default=0.0, ge=0, lt=90, description="Nominal contact angle in degrees."
    )
    source: FreeText | None = Field(default=None, description="Where the numbers come from.")


class BearingRead(BaseModel):
    """A bearing: built-in (``id`` null) or the organization's own."""

    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID | None = Field(description="Id of an organization bearing; null if built-in.")
    name: str = Field(description="Name (the catalogue key for built-in bearings).")
    builtin: bool = Field(description="True for the read-only built-in catalogue.")
    n_balls: int = Field(description="Number of rolling elements Z.")
    ball_diameter_mm: float = Field(description="Ball diameter d in mm.")
    pitch_diameter_mm: float = Field(description="Pitch diameter D in mm.")
    contact_angle_deg: float = Field(description="Nominal contact angle in degrees.")
    source: str | None = Field(description="Where the numbers come from.")
    fault_orders: FaultOrders = Field(description="Fault frequencies in shaft orders.")
    created_at: datetime | None = Field(description="When it was defined; null if built-in.")

    @field_validator("source")
    @classmethod
    def _blank_is_none(cls, source: str | None) -> str | None:
        return source or None


class BearingList(BaseModel):
    """Built-in bearings first, then the organization's, by name."""

    items: list[BearingRead] = Field(description="The bearings.")
