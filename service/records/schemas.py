"""Request metadata and response bodies of ``/v1/records``."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Annotated, Literal

from pydantic import AfterValidator, AliasChoices, BaseModel, ConfigDict, Field

from service.fields import LoadN, Name, no_control_characters
from service.timestamps import Instant

Units = Literal["g", "m/s^2"]
RawDtype = Literal["float32", "float64"]
SampleDtype = Literal["float16", "float32", "float64"]


class RecordMetadata(BaseModel):
    """What a record is: query parameters, multipart form fields or JSON fields."""

    model_config = ConfigDict(extra="forbid")

    point_id: uuid.UUID | None = Field(
        default=None, description="Measurement point the record was taken at."
    )
    bearing: Name | None = Field(
        default=None,
        description="Bearing (catalogue name, or name or id of an organization bearing), "
        "for a record without a point.",
    )
    fs_hz: float | None = Field(
        default=None, gt=0, allow_inf_nan=False, description="Sampling rate, Hz (or from the file)."
    )
    rpm: float | None = Field(
        default=None,
        gt=0,
        allow_inf_nan=False,
        description="Nominal shaft speed, rpm (or from the file).",
    )
    load_n: LoadN | None = Field(
        default=None, description="Radial load on the bearing, N (default: the point's)."
    )
    measured_at: Instant | None = Field(
        default=None,
        description="When the record was measured, ISO 8601 with a time zone (default: now).",
    )
    units: Units | None = Field(
        default=None, description="Units of the samples: g (default) or m/s^2."
    )
    dtype: RawDtype | None = Field(
        default=None,
        description="Raw octet-stream bodies only: little-endian float32 (default) or float64.",
    )
    channel: Annotated[str, AfterValidator(no_control_characters)] | None = Field(
        default=None,
        max_length=100,
        description="Which series of a multi-channel file: npz array, CSV column, "
        "MAT variable (or DE/FE/BA), WAV channel index.",
    )


class RecordRead(BaseModel):
    """A stored record (its samples: ``GET /v1/records/{id}/samples``)."""

    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID = Field(description="Record id.")
    point_id: uuid.UUID | None = Field(description="Measurement point, if any.")
    asset_id: uuid.UUID | None = Field(description="Asset of the point, if any.")
    bearing: str = Field(
        validation_alias=AliasChoices("bearing", "bearing_name"), description="Name of the bearing."
    )
    bearing_id: uuid.UUID | None = Field(
        description="Id of the organization bearing; null for a catalogue bearing."
    )
    fs_hz: float = Field(description="Sampling rate, Hz.")
    rpm: float = Field(description="Nominal shaft speed, rpm.")
    load_n: float | None = Field(description="Radial load, N (null: unknown).")
    units: Units = Field(description="Units of the samples.")
    n_samples: int = Field(description="Number of samples.")
    dtype: SampleDtype = Field(
        description="Type of the stored samples, the one GET .../samples returns: the "
        "uploaded float type, float64 for integer, scaled (PCM WAV) or text uploads."
    )
    duration_s: float = Field(description="Length of the record, s.")
    source_format: str = Field(description="Format it was uploaded in (raw, npy, wav, ...).")
    measured_at: datetime = Field(description="When it was measured (UTC).")
    created_at: datetime = Field(description="When it was stored (UTC).")
    samples_sha256: str = Field(
        validation_alias=AliasChoices("samples_sha256", "blob_sha256"),
        description="SHA-256 of the stored .npy samples file (the body of GET .../samples).",
    )
