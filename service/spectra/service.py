"""The envelope spectrum of a stored record, in the band of its latest diagnosis."""

from __future__ import annotations

import uuid
from dataclasses import dataclass

from sqlalchemy.orm import Session

from model.bearing import fault_frequencies
from service.bearings.service import geometry_for
from service.config import Settings
from service.diagnoses import repository as diagnoses_repository
from service.diagnoses.schemas import DiagnosisRead
from service.diagnoses.service import read_diagnosis, read_samples
from service.errors import Conflict, Unprocessable
from service.orm.records import Record
from service.records.service import get_record
from service.spectra.compute import SpectrumView, envelope_view
from service.spectra.plot import render_png
from service.spectra.schemas import EnvelopeSpectrumRead, FaultLineMarker


@dataclass(frozen=True)
class RecordSpectrum:
    """A record's spectrum and what it was computed from."""

    record: Record
    diagnosis: DiagnosisRead | None
    shaft_speed_hz: float | None
    whiten: bool
    view: SpectrumView


def record_spectrum(
    session: Session,
    org_id: uuid.UUID,
    record_id: uuid.UUID,
    *,
    settings: Settings,
    band_low_hz: float | None,
    band_high_hz: float | None,
    max_hz: float | None,
    harmonics: int,
    whiten: bool,
) -> RecordSpectrum:
    """The squared envelope spectrum of a record.

    The band is the one given, else the latest diagnosis's; the fault frequencies are the
    latest diagnosis's (at the refined speed), else the kinematic ones at the nominal rpm.
    """
    record = get_record(session, org_id, record_id)
    row = diagnoses_repository.latest_for_record(session, org_id, record_id)
    diagnosis = read_diagnosis(row) if row is not None else None
    band = _band(diagnosis, band_low_hz, band_high_hz)
    faults, speed = fault_basis(session, org_id, record, diagnosis)
    view = envelope_view(
        read_samples(settings, record),
        fs_hz=record.fs_hz,
        band_hz=band,
        fault_frequencies_hz=faults,
        max_hz=max_hz,
        harmonics=harmonics,
        max_points=settings.max_spectrum_points,
        whiten=whiten,
    )
    return RecordSpectrum(record, diagnosis, speed, whiten, view)


def fault_basis(
    session: Session, org_id: uuid.UUID, record: Record, diagnosis: DiagnosisRead | None
) -> tuple[dict[str, float | None], float | None]:
    """The fault frequencies to mark and the shaft speed they are at: the diagnosis's (at
    its refined speed), else the bearing's kinematic ones at the nominal rpm."""
    if diagnosis is not None:
        return dict(diagnosis.fault_frequencies_hz), diagnosis.shaft_speed_hz
    geometry = geometry_for(
        session, org_id, bearing_id=record.bearing_id, bearing_name=record.bearing_name
    )
    speed = record.rpm / 60.0
    ff = fault_frequencies(geometry, shaft_speed_hz=speed)
    faults = {
        "ftf_hz": ff.ftf_hz,
        "bpfo_hz": ff.bpfo_hz,
        "bpfi_hz": ff.bpfi_hz,
        "bsf_hz": ff.bsf_hz,
    }
    return dict(faults), speed


def _band(
    diagnosis: DiagnosisRead | None, low_hz: float | None, high_hz: float | None
) -> tuple[float, float]:
    if (low_hz is None) != (high_hz is None):
        raise Unprocessable("give both band_low_hz and band_high_hz, or neither")
    if low_hz is not None and high_hz is not None:
        if not low_hz < high_hz:
            raise Unprocessable(f"band_low_hz ({low_hz}) must be below band_high_hz ({high_hz})")
        return (low_hz, high_hz)
    if diagnosis is None or diagnosis.band_hz is None:
        raise Conflict(
            "the record has no diagnosis to take the band from: give band_low_hz and band_high_hz"
        )
    return diagnosis.band_hz


def spectrum_read(spectrum: RecordSpectrum) -> EnvelopeSpectrumRead:
    """The JSON form: arrays, band, and the marked fault lines."""
    view = spectrum.view
    return EnvelopeSpectrumRead(
        record_id=spectrum.record.id,
        diagnosis_id=spectrum.diagnosis.id if spectrum.diagnosis is not None else None,
        fs_hz=view.fs_hz,
        band_hz=view.band_hz,
        whiten=spectrum.whiten,
        resolution_hz=view.resolution_hz,
        max_hz=view.max_hz,
        decimation=view.decimation,
        shaft_speed_hz=spectrum.shaft_speed_hz,
        fault_frequencies_hz=view.fault_frequencies_hz,
        frequency_hz=view.frequency_hz.tolist(),
        amplitude=view.amplitude.tolist(),
        markers=[
            FaultLineMarker(
                family=m.family,
                harmonic=m.harmonic,
                frequency_hz=m.frequency_hz,
                amplitude=m.amplitude,
            )
            for m in view.markers
        ],
    )


def spectrum_png(spectrum: RecordSpectrum) -> bytes:
    """The PNG plot with BPFO/BPFI/BSF/FTF cursors."""
    title = f"record {spectrum.record.id}"
    if spectrum.diagnosis is not None:
        title += f"  verdict {spectrum.diagnosis.verdict}"
    return render_png(spectrum.view, title=title)
