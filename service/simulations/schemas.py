"""Request and response bodies of ``POST /v1/simulations``."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from service.diagnoses.schemas import DiagnosisRead
from service.timestamps import Instant


class SimulationRequest(BaseModel):
    """One run of the Hertzian bearing simulator (Patil et al. 2010)."""

    model_config = ConfigDict(extra="forbid")

    bearing: str = Field(
        min_length=1,
        max_length=200,
        description="Catalogue bearing name, or the name or id of one of your bearings.",
    )
    rpm: float = Field(ge=1, le=1e5, description="Shaft speed, rev/min (1 to 100,000).")
    load_n: float = Field(
        ge=0.1, le=1e7, description="Radial load along the sensor axis, N (0.1 N to 10 MN)."
    )
    defect: Literal["outer", "inner", "ball", "none"] = Field(
        description="Where the localized defect is, or none for a healthy bearing."
    )
    size_mm: float | None = Field(
        default=None, ge=0.001, le=20, description="Defect length along the rolling direction, mm."
    )
    depth_mm: float = Field(default=0.3, ge=0.0001, le=5, description="Defect depth, mm.")
    position_deg: float = Field(
        default=0.0, ge=-360, le=360, description="Defect angle at t = 0, deg (0: under the load)."
    )
    duration_s: float = Field(
        default=1.0, ge=0.01, description="Record length, s (at most the server's limit)."
    )
    fs_hz: float = Field(
        default=20_000.0, ge=100, description="Output sampling rate, Hz (at most the limit)."
    )
    store: bool = Field(
        default=False, description="Also store the simulated acceleration as a record."
    )
    point_id: uuid.UUID | None = Field(
        default=None, description="Point the stored record belongs to (with store)."
    )
    measured_at: Instant | None = Field(
        default=None, description="Timestamp of the stored record (default: now)."
    )

    @model_validator(mode="after")
    def _size_with_defect(self) -> SimulationRequest:
        if self.defect != "none" and self.size_mm is None:
            raise ValueError("size_mm is required when defect is not 'none'")
        return self


class SimulationRead(BaseModel):
    """What the simulator produced, and the record it was stored as."""

    summary: dict[str, Any] = Field(
        description=(
            "fs_hz, n_samples, duration_s, fault_frequencies_hz, the strongest spectral and "
            "envelope lines, rms_acceleration_m_s2 and the case simulated."
        )
    )
    record_id: uuid.UUID | None = Field(description="The stored record (with store).")
    measured_at: datetime | None = Field(description="Its timestamp (with store).")
    diagnosis: DiagnosisRead | None = Field(description="Its diagnosis (with store).")
