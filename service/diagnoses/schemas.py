"""Request and response bodies of diagnoses and trends (docs/contracts.md, Diagnosis JSON),
and of records with their latest diagnosis."""

from __future__ import annotations

import uuid
from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from service.fields import LoadN
from service.records.schemas import RecordRead

Verdict = Literal["healthy", "outer", "inner", "ball", "no_call"]
LoadSource = Literal["request", "record", "point", "unknown"]
DiagnosisStatus = Literal["done", "pending", "failed"]


class EvidenceLineRead(BaseModel):
    """One spectral line that matched a predicted fault line."""

    family: str = Field(description="Fault family: outer, inner or ball.")
    harmonic: int = Field(description="Harmonic number k of the fault frequency.")
    expected_hz: float | None = Field(description="k x the fault frequency at the refined speed.")
    found_hz: float | None = Field(description="Where the line was found, Hz.")
    snr_db: float | None = Field(description="Line over the local noise floor, dB.")


class QualityRead(BaseModel):
    """Record quality checks run before the diagnosis."""

    ok: bool = Field(description="False when a failing flag made the verdict no_call.")
    flags: list[str] = Field(
        description=(
            "Raised flags: flat_line, dc_only, extreme_values, clipped, stuck_values, "
            "low_band_energy, fs_too_low, speed_varying (failing); spikes, "
            "speed_unconfirmed, order_tracked (warnings)."
        )
    )
    message: str = Field(description="One sentence on what the flags mean.")
    details: dict[str, float] = Field(
        default_factory=dict, description="Measured values behind the flags."
    )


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


class Indicators(BaseModel):
    """Overall levels of the record (acceleration about its mean, m/s^2)."""

    rms_m_s2: float = Field(description="RMS acceleration, m/s^2.")
    peak_m_s2: float = Field(description="Largest absolute acceleration, m/s^2.")
    crest_factor: float = Field(description="peak_m_s2 / rms_m_s2.")
    kurtosis: float = Field(description="Fourth standardised moment (3: Gaussian noise).")
    rms_velocity_mm_s: float = Field(
        description="RMS velocity 10-1000 Hz, integrated in the frequency domain, mm/s."
    )
    envelope_rms_m_s2: float | None = Field(
        description="RMS of the envelope in the diagnosis band (band_hz), m/s^2."
    )
    iso20816_zone: Literal["A", "B", "C", "D"] | None = Field(
        description="ISO 20816-3 zone for the point's machine_group and support (null: "
        "unknown class, no point, or below 600 rpm)."
    )


class DiagnosisRead(BaseModel):
    """A stored diagnosis of a record."""

    id: uuid.UUID = Field(description="Diagnosis id.")
    record_id: uuid.UUID = Field(description="The record diagnosed.")
    point_id: uuid.UUID | None = Field(description="The record's measurement point.")
    asset_id: uuid.UUID | None = Field(description="The record's asset.")
    measured_at: datetime = Field(description="When the record was measured (UTC).")
    created_at: datetime = Field(description="When this diagnosis was made (UTC).")
    verdict: Verdict = Field(description="healthy, outer, inner, ball or no_call.")
    confidence: float = Field(
        description="Probability, 0-1, that the verdict is right (calibrated); 0 for no_call."
    )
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
        description=(
            "Share per hypothesis (healthy, outer, inner, ball; they sum to 1) of the simulated "
            "signatures' match (empty without model matching)."
        )
    )
    significance: dict[str, float | None] = Field(
        default_factory=dict, description="-log10 false-alarm probability per fault family."
    )
    size_basis: str = Field(default="", description="What the size estimate rests on.")
    size_resolution_mm: float | None = Field(
        default=None, description="The longest defect this record could not size, mm."
    )
    size_below_resolution: bool = Field(
        default=False,
        description='True when the size is "smaller than" the interval\'s upper end: size_mm '
        "null, size_interval_mm [0, top], top the most of X = size_resolution_mm and "
        "2 v dt_max (the longest delay searched: a long defect's entry may not show).",
    )
    notes: list[str] = Field(default_factory=list, description="Remarks (fallbacks, why no call).")
    quality: QualityRead = Field(
        default_factory=lambda: QualityRead(ok=True, flags=[], message=""),
        description="Record quality flags (a failing flag makes the verdict no_call).",
    )
    weak: dict[str, str] = Field(
        default_factory=dict,
        description="Families significant by their lines that do not count, and why.",
    )
    decoy_p: dict[str, float | None] = Field(
        default_factory=dict,
        description="Share of decoy combs of the spectrum standing out as much, per family.",
    )
    algorithm_version: str = Field(description="Version of the diagnosis algorithm.")
    parameters: DiagnosisParameters = Field(description="The inputs of this run.")
    indicators: Indicators | None = Field(
        default=None, description="Overall levels of the record (null on older diagnoses)."
    )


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
    size_below_resolution: bool = Field(
        default=False, description='The size is "smaller than" the interval\'s upper end.'
    )
    size_basis: str = Field(default="", description="What the size rests on, or why none.")
    shaft_speed_hz: float | None = Field(description="Refined shaft speed, Hz.")
    significance: dict[str, float | None] = Field(
        description="-log10 false-alarm probability per fault family (a continuous indicator)."
    )
    peak_snr_db: dict[str, float | None] = Field(
        description="Strongest matched line per fault family, dB (None: not significant)."
    )
    indicators: Indicators | None = Field(
        default=None, description="Overall levels of the record (null on older diagnoses)."
    )


class TrendRead(BaseModel):
    """Fault indicators, verdicts and size of a measurement point over time."""

    point_id: uuid.UUID = Field(description="The measurement point.")
    items: list[TrendPoint] = Field(description="Oldest measurement first.")
    next_cursor: str | None = Field(
        description="Pass as cursor for the next (later) part; None at the end."
    )


class RecordWithDiagnosis(RecordRead):
    """A record and its latest diagnosis."""

    diagnosis_status: DiagnosisStatus = Field(
        description="done: ``diagnosis`` holds the latest diagnosis; pending: queued or "
        "running (a diagnosis that died is run again); failed: the diagnosis could not be "
        "computed (the record is stored; a re-run may still diagnose it)."
    )
    diagnosis: DiagnosisRead | None = Field(
        description="The latest diagnosis (as GET /v1/records/{id}/diagnosis gives it), or null."
    )
    diagnosis_error: str | None = Field(
        default=None,
        description="Without a diagnosis: why its last attempt failed (failed, or pending a "
        "retry after a worker died); null otherwise.",
    )


class RecordPage(BaseModel):
    """One page of records, newest measurement first."""

    items: list[RecordWithDiagnosis] = Field(description="The records of this page.")
    next_cursor: str | None = Field(
        description="Pass as ``cursor`` for the next page; null on the last page."
    )
