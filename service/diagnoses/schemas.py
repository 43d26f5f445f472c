"""Request and response bodies of diagnoses and trends (DESIGN.md's Diagnosis JSON)."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from service.fields import LoadN

Verdict = Literal["healthy", "outer", "inner", "ball", "no_call"]
LoadSource = Literal["request", "record", "point", "unknown"]


class EvidenceLineRead(BaseModel):
    """One spectral line that matched a predicted fault line."""

    family: str = Field(description="Fault family: outer, inner or ball.")
    harmonic: int = Field(description="Harmonic number k of the fault frequency.")
    expected_hz: float | None = Field(description="k x the fault frequency at the refined speed.")
    found_hz: float | None = Field(description="Where the line was found, Hz.")
    snr_db: float | None = Field(description="Line over the local noise floor, dB.")


class DiagnosisParameters(BaseModel):
    """The inputs a diagnosis was run with."""

    load_n: float | None = Field(description="Radial load used, N (None: unknown).")
    load_source: LoadSource = Field(
        description="Where load_n came from: the request, the record, the point's default."
    )
    model_matching: bool = Field(description="Whether simulated signatures took part.")
    bearing: str = Field(description="Bearing name the geometry came from.")
    rpm: float = Field(description="Nominal shaft speed of the record, rev/min.")
    fs_hz: float = Field(description="Sampling rate of the record, Hz.")
    n_samples: int = Field(description="Samples analysed.")


class DiagnosisRead(BaseModel):
    """A stored diagnosis of a record."""

    id: uuid.UUID = Field(description="Diagnosis id.")
    record_id: uuid.UUID = Field(description="The record diagnosed.")
    point_id: uuid.UUID | None = Field(description="The record's measurement point.")
    asset_id: uuid.UUID | None = Field(description="The record's asset.")
    measured_at: datetime = Field(description="When the record was measured (UTC).")
    created_at: datetime = Field(description="When this diagnosis was made (UTC).")
    verdict: Verdict = Field(description="healthy, outer, inner, ball or no_call.")
    confidence: float = Field(description="Probability, 0-1, that the verdict is right.")
    size_mm: float | None = Field(description="Estimated defect length along the race, mm.")
    size_interval_mm: tuple[float, float] | None = Field(
        description="80 % interval of size_mm, mm."
    )
    shaft_speed_hz: float | None = Field(description="Refined shaft speed, Hz.")
    shaft_speed_uncertainty_hz: float | None = Field(
        default=None, description="One standard uncertainty of shaft_speed_hz, Hz."
    )
    speed_refined: bool = Field(
        default=False, description="False when the nominal speed had to be used."
    )
    band_hz: tuple[float, float] | None = Field(description="Demodulation band, Hz.")
    fault_frequencies_hz: dict[str, float | None] = Field(
        description="ftf_hz, bpfo_hz, bpfi_hz, bsf_hz at shaft_speed_hz."
    )
    evidence: list[EvidenceLineRead] = Field(description="Matched lines of significant families.")
    signature_match: dict[str, float | None] = Field(
        description="Score 0-1 per hypothesis from the simulated signatures (empty without)."
    )
    significance: dict[str, float | None] = Field(
        default_factory=dict, description="-log10 false-alarm probability per fault family."
    )
    size_basis: str = Field(default="", description="What the size estimate rests on.")
    notes: list[str] = Field(default_factory=list, description="Remarks (fallbacks, why no call).")
    algorithm_version: str = Field(description="Version of the diagnosis algorithm.")
    parameters: DiagnosisParameters = Field(description="The inputs of this run.")


class DiagnosisRequest(BaseModel):
    """Options of a re-run; the defaults are those of the first diagnosis."""

    model_config = ConfigDict(extra="forbid")

    load_n: LoadN | None = Field(
        default=None,
        description="Radial load, N; default the record's, else the point's, else unknown.",
    )
    model_matching: bool = Field(
        default=True, description="Match against simulated signatures (scores and size)."
    )


class DiagnosisPage(BaseModel):
    """One page of diagnoses, newest measurement first."""

    items: list[DiagnosisRead] = Field(description="The diagnoses of this page.")
    next_cursor: str | None = Field(
        description="Pass as cursor for the next page; None on the last page."
    )


class TrendPoint(BaseModel):
    """The latest diagnosis of one record of a point, reduced to its indicators."""

    measured_at: datetime = Field(description="When the record was measured (UTC).")
    record_id: uuid.UUID = Field(description="The record.")
    diagnosis_id: uuid.UUID = Field(description="Its latest diagnosis.")
    verdict: Verdict = Field(description="healthy, outer, inner, ball or no_call.")
    confidence: float = Field(description="Probability, 0-1, that the verdict is right.")
    size_mm: float | None = Field(description="Estimated defect length, mm.")
    size_interval_mm: tuple[float, float] | None = Field(description="80 % interval, mm.")
    shaft_speed_hz: float | None = Field(description="Refined shaft speed, Hz.")
    significance: dict[str, float | None] = Field(
        description="-log10 false-alarm probability per fault family (a continuous indicator)."
    )
    peak_snr_db: dict[str, float | None] = Field(
        description="Strongest matched line per fault family, dB (None: not significant)."
    )


class TrendRead(BaseModel):
    """Fault indicators, verdicts and size of a measurement point over time."""

    point_id: uuid.UUID = Field(description="The measurement point.")
    items: list[TrendPoint] = Field(description="Oldest measurement first.")
    next_cursor: str | None = Field(
        description="Pass as cursor for the next (later) part; None at the end."
    )
