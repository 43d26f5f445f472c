"""Response body of the envelope spectrum of a record."""

from __future__ import annotations

import uuid

from pydantic import BaseModel, Field


class FaultLineMarker(BaseModel):
    """A fault frequency harmonic marked on the spectrum."""

    family: str = Field(description="bpfo, bpfi, bsf or ftf.")
    harmonic: int = Field(description="Harmonic number k (k x the fundamental).")
    frequency_hz: float = Field(description="k x the fault frequency, Hz.")
    amplitude: float = Field(description="Spectrum amplitude at the nearest bin.")


class EnvelopeSpectrumRead(BaseModel):
    """Squared envelope spectrum of a record in its demodulation band."""

    record_id: uuid.UUID = Field(description="The record.")
    diagnosis_id: uuid.UUID | None = Field(
        description="The diagnosis whose band and fault frequencies were used, if any."
    )
    fs_hz: float = Field(description="Sampling rate of the record, Hz.")
    band_hz: tuple[float, float] = Field(description="Demodulation band, Hz.")
    whiten: bool = Field(description="Whether the record was cepstrally pre-whitened.")
    resolution_hz: float = Field(description="Bin spacing before decimation, Hz.")
    max_hz: float = Field(description="Highest frequency returned, Hz.")
    decimation: int = Field(
        description="Bins per returned point (the largest of each block is kept)."
    )
    shaft_speed_hz: float | None = Field(description="Shaft speed of the fault frequencies, Hz.")
    fault_frequencies_hz: dict[str, float] = Field(
        description="ftf_hz, bpfo_hz, bpfi_hz, bsf_hz used for the markers."
    )
    frequency_hz: list[float] = Field(description="Cyclic frequency axis, Hz.")
    amplitude: list[float] = Field(description="Squared envelope amplitude, (record unit)^2.")
    markers: list[FaultLineMarker] = Field(description="Fault frequencies and their harmonics.")
