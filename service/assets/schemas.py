"""Request and response bodies of ``/v1/assets`` and ``/v1/points``."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Literal

from pydantic import AliasChoices, BaseModel, ConfigDict, Field, field_validator

from service.fields import FreeText, LoadN, Name

Direction = Literal["horizontal", "vertical", "axial", "radial"]
MachineGroup = Literal[1, 2]
Support = Literal["rigid", "flexible"]


class AssetCreate(BaseModel):
    """A new asset."""

    model_config = ConfigDict(extra="forbid")

    name: Name = Field(description="Name, unique in the org.")
    description: FreeText | None = Field(default=None, description="Free text.")


class PointCreate(BaseModel):
    """A new measurement point of an asset."""

    model_config = ConfigDict(extra="forbid")

    name: Name = Field(description="Name, unique in the asset.")
    bearing: Name = Field(
        description="The bearing under the sensor: a catalogue name, or the name or id "
        "of one of the organization's bearings.",
    )
    direction: Direction = Field(description="Sensor axis: horizontal, vertical, axial, radial.")
    load_n: LoadN | None = Field(default=None, description="Default radial load on the bearing, N.")
    machine_group: MachineGroup | None = Field(
        default=None,
        description="ISO 20816-3 machine group: 1 (rated power above 300 kW) or 2 (15-300 kW).",
    )
    support: Support | None = Field(
        default=None, description="ISO 20816-3 support class: rigid or flexible."
    )


class PointRead(BaseModel):
    """A measurement point."""

    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID = Field(description="Point id.")
    asset_id: uuid.UUID = Field(description="The asset the point is on.")
    name: str = Field(description="Name, unique in the asset.")
    bearing: str = Field(
        validation_alias=AliasChoices("bearing", "bearing_name"),
        description="Name of the bearing under the sensor.",
    )
    bearing_id: uuid.UUID | None = Field(
        description="Id of the organization bearing; null for a catalogue bearing."
    )
    direction: Direction = Field(description="Sensor axis.")
    load_n: float | None = Field(description="Default radial load, N (null: unknown).")
    machine_group: MachineGroup | None = Field(
        default=None, description="ISO 20816-3 machine group (null: unknown)."
    )
    support: Support | None = Field(
        default=None, description="ISO 20816-3 support class (null: unknown)."
    )
    created_at: datetime = Field(description="When the point was created (UTC).")


class PointList(BaseModel):
    """Points of an asset, by name."""

    items: list[PointRead] = Field(description="The points.")


class AssetRead(BaseModel):
    """An asset with its measurement points."""

    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID = Field(description="Asset id.")
    name: str = Field(description="Name, unique in the organization.")
    description: str | None = Field(description="Free text.")
    created_at: datetime = Field(description="When the asset was created (UTC).")
    points: list[PointRead] = Field(description="Its measurement points, by name.")

    @field_validator("points")
    @classmethod
    def _by_name(cls, points: list[PointRead]) -> list[PointRead]:
        return sorted(points, key=lambda p: (p.name, p.id))


class AssetList(BaseModel):
    """The organization's assets, by name."""

    items: list[AssetRead] = Field(description="The assets.")
