"""Diagnoses: run the engine on a stored record, keep the result, list and trend them.

``run_diagnosis`` is what ``POST /v1/records`` calls after storing a record and what a
re-run calls; it is CPU-bound and runs in a worker process (``service.workers``), or in
the request's thread when the service has no worker pool.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np
from sqlalchemy.orm import Session

from model.bearing import BearingGeometry
from model.diagnosis import ALGORITHM_VERSION
from model.diagnosis import Diagnosis as ModelDiagnosis
from model.errors import ModelError, ParameterError
from model.signal.source import BlockSource
from service.alarms.service import on_new_diagnosis
from service.assets import repository as assets_repository
from service.assets.service import get_point
from service.bearings.service import geometry_for
from service.config import Settings
from service.diagnoses import repository
from service.diagnoses.repository import DiagnosisFilters, SignatureLibraryStore
from service.diagnoses.schemas import (
    DiagnosisPage,
    DiagnosisParameters,
    DiagnosisRead,
    DiagnosisStatus,
    Indicators,
    RecordPage,
    RecordWithDiagnosis,
    TrendPoint,
    TrendRead,
)
from service.errors import NotFound, Unprocessable
from service.levels import LEVEL_COLUMNS, blob_levels, blob_speed_hint, zone_for
from service.orm.assets import Point
from service.orm.diagnoses import Diagnosis
from service.orm.records import Record
from service.paging import Position, decode_cursor, encode_cursor
from service.records import service as records_service
from service.records.repository import RecordFilters
from service.records.schemas import RecordRead
from service.records.service import get_record
from service.settle import Settled
from service.storage import BlobStore
from service.workers import DiagnosisTask, WorkerPool, run_call


@dataclass(frozen=True)
class _Load:
    load_n: float | None
    source: str


@dataclass(frozen=True)
class RecordContext:
    """What the diagnosis of a record needs beside its row: its bearing and its point."""

    geometry: BearingGeometry
    point: Point | None


def record_context(session: Session, record: Record) -> RecordContext:
    """The bearing geometry and the measurement point of a stored record."""
    geometry = geometry_for(
        session,
        record.organization_id,
        bearing_id=record.bearing_id,
        bearing_name=record.bearing_name,
    )
    point = (
        assets_repository.get_point(session, record.organization_id, record.point_id)
        if record.point_id is not None
        else None
    )
    return RecordContext(geometry=geometry, point=point)


def run_diagnosis(
    session: Session,
    record: Record,
    *,
    settings: Settings,
    pool: WorkerPool | None,
    load_n: float | None = None,
    model_matching: bool = True,
    samples: np.ndarray | BlockSource | None = None,
    context: RecordContext | None = None,
) -> Diagnosis:
    """Diagnose ``record`` from its stored samples and add the result as a new row.

    The load is ``load_n`` when given, else the record's, else its point's default, else
    unknown (the signature library then spans several loads). With a ``pool``, a worker
    process runs the diagnosis on the blob (raises ``WorkerFailed`` when it dies);
    without, this thread does, on ``samples`` when given (the ingest path gives the blob
    it has just stored read a block at a time, so that it is never loaded whole).
    ``context`` is the record's bearing and point when the caller has them (the ingest
    path has just looked them up); otherwise they are looked up.
    """
    context = context or record_context(session, record)
    geometry, point = context.geometry, context.point
    load = _load_of(record, point, load_n)
    task = DiagnosisTask(
        blob_path=str(BlobStore(settings.blob_dir).path(record.blob_key)),
        inputs=Settled(fs_hz=record.fs_hz, rpm=record.rpm, geometry=geometry, load_n=load.load_n),
        model_matching=model_matching,
    )
    try:
        if pool is not None:
            result = pool.diagnose(task)
        else:
            if samples is None:
                samples = read_samples(settings, record)
            store = SignatureLibraryStore(session, algorithm_version=ALGORITHM_VERSION)
            result = task.run(samples, store)
        hint = (
            None
            if result.speed_refined
            else run_call(pool, blob_speed_hint, task.blob_path, fs_hz=record.fs_hz, rpm=record.rpm)
        )
        levels = run_call(
            pool,
            blob_levels,
            task.blob_path,
            fs_hz=record.fs_hz,
            units=record.units,
            band_hz=_pair(result.to_dict()["band_hz"]),  # none for an unscanned record
        )
    except ParameterError as exc:
        raise Unprocessable(f"the record cannot be diagnosed: {exc}") from exc
    except ModelError as exc:
        raise Unprocessable(f"the diagnosis failed: {exc}") from exc
    parameters = DiagnosisParameters(
        load_n=load.load_n,
        load_source=load.source,  # type: ignore[arg-type]
        model_matching=model_matching,
        bearing=geometry.name,
        rpm=record.rpm,
        fs_hz=record.fs_hz,
        n_samples=record.n_samples,
    )
    row = _row(record, result, parameters)
    if hint is not None:
        row.result = {**row.result, "notes": [*row.result["notes"], hint]}
    for name in LEVEL_COLUMNS:
        setattr(row, name, getattr(levels, name))
    if point is not None:
        row.iso20816_zone = zone_for(
            levels, machine_group=point.machine_group, support=point.support, rpm=record.rpm
        )
    repository.add_diagnosis(session, row)
    on_new_diagnosis(session, row, read_diagnosis(row).model_dump(mode="json"))
    return row


def with_diagnosis(
    record: Record,
    diagnosis: Diagnosis | None,
    *,
    status: DiagnosisStatus | None = None,
    error: str | None = None,
) -> RecordWithDiagnosis:
    """A record with its latest diagnosis (``status`` when it has none: pending, failed,
    and ``error``, why its last attempt failed)."""
    return RecordWithDiagnosis(
        **RecordRead.model_validate(record).model_dump(),
        diagnosis_status=status or ("done" if diagnosis is not None else "pending"),
        diagnosis=read_diagnosis(diagnosis) if diagnosis is not None else None,
        diagnosis_error=error if diagnosis is None else None,
    )


def with_diagnoses(
    session: Session, org_id: uuid.UUID, records: list[Record]
) -> list[RecordWithDiagnosis]:
    """``records`` with their latest diagnoses, or the state of their queued diagnosis."""
    ids = [r.id for r in records]
    latest = repository.latest_diagnoses(session, org_id, ids)
    jobs = repository.job_statuses(session, org_id, ids)
    reads = []
    for r in records:
        status, error = (None, None) if r.id in latest else jobs.get(r.id, (None, None))
        reads.append(with_diagnosis(r, latest.get(r.id), status=status, error=error))  # type: ignore[arg-type]
    return reads


def get_record_with_diagnosis(
    session: Session, org_id: uuid.UUID, record_id: uuid.UUID
) -> RecordWithDiagnosis:
    """One record with its latest diagnosis; 404 for an unknown record."""
    (read,) = with_diagnoses(session, org_id, [get_record(session, org_id, record_id)])
    return read


def list_records(
    session: Session,
    org_id: uuid.UUID,
    filters: RecordFilters,
    *,
    cursor: str | None,
    limit: int,
) -> RecordPage:
    """One page of records with their latest diagnoses, and the cursor of the next."""
    page, next_cursor = records_service.list_records(
        session, org_id, filters, cursor=cursor, limit=limit
    )
    return RecordPage(items=with_diagnoses(session, org_id, page), next_cursor=next_cursor)


def read_samples(settings: Settings, record: Record) -> np.ndarray:
    """The stored samples of ``record``, float64 (whatever dtype the blob holds)."""
    return BlobStore(settings.blob_dir).read_samples(record.blob_key)


def _load_of(record: Record, point: Point | None, load_n: float | None) -> _Load:
    if load_n is not None:
        return _Load(float(load_n), "request")
    # a load of 0 (allowed on a record) says nothing the engine can use
    if record.load_n:
        return _Load(float(record.load_n), "record")
    if point is not None and point.load_n:
        return _Load(float(point.load_n), "point")
    return _Load(None, "unknown")


def _row(record: Record, result: ModelDiagnosis, parameters: DiagnosisParameters) -> Diagnosis:
    data = result.to_dict()
    return Diagnosis(
        record_id=record.id,
        organization_id=record.organization_id,
        point_id=record.point_id,
        asset_id=record.asset_id,
        measured_at=record.measured_at,
        verdict=data["verdict"],
        confidence=data["confidence"] if data["confidence"] is not None else 0.0,
        size_mm=data["size_mm"],
        result=data,
        algorithm_version=data["algorithm_version"],
        parameters=parameters.model_dump(mode="json"),
    )


def _pair(value: list[float | None] | None) -> tuple[float, float] | None:
    if value is None or None in value:  # an edge the engine could not tell (NaN)
        return None
    return (value[0], value[1])  # type: ignore[return-value]


# What DiagnosisRead takes from the columns: identity, and the copies SQL filters on.
_READ_COLUMNS = (
    "id",
    "record_id",
    "point_id",
    "asset_id",
    "measured_at",
    "created_at",
    "verdict",
    "confidence",
    "size_mm",
    "algorithm_version",
    "parameters",
)


def read_diagnosis(row: Diagnosis) -> DiagnosisRead:
    """The API form of a stored diagnosis, the one every route returns.

    The engine's ``result`` (a null there, or a key an older row lacks, is the field's
    default), its pairs null when an edge is, then the columns and the levels.
    """
    result = row.result
    return DiagnosisRead.model_validate(
        {
            **{key: value for key, value in result.items() if value is not None},
            "shaft_speed_hz": result.get("shaft_speed_hz"),
            "size_interval_mm": _pair(result.get("size_interval_mm")),
            "band_hz": _pair(result.get("band_hz")),
            **{name: getattr(row, name) for name in _READ_COLUMNS},
            "indicators": _indicators(row),
        }
    )


def _indicators(row: Diagnosis) -> Indicators | None:
    if row.rms_m_s2 is None:  # a row made before levels were computed
        return None
    values = {name: getattr(row, name) for name in LEVEL_COLUMNS}
    return Indicators(**values, iso20816_zone=row.iso20816_zone)  # type: ignore[arg-type]


def latest_diagnosis(session: Session, org_id: uuid.UUID, record_id: uuid.UUID) -> Diagnosis:
    """The most recent diagnosis of a record; 404 when the record has none."""
    get_record(session, org_id, record_id)
    row = repository.latest_for_record(session, org_id, record_id)
    if row is None:
        raise NotFound(f"record {record_id} has no diagnosis yet")
    return row


def rerun_diagnosis(
    session: Session,
    org_id: uuid.UUID,
    record_id: uuid.UUID,
    *,
    settings: Settings,
    pool: WorkerPool | None,
    load_n: float | None,
    model_matching: bool,
) -> DiagnosisRead:
    """Diagnose a stored record again (another load, without matching, a new algorithm)."""
    record = get_record(session, org_id, record_id)
    row = run_diagnosis(
        session,
        record,
        settings=settings,
        pool=pool,
        load_n=load_n,
        model_matching=model_matching,
    )
    # the record is diagnosed: a queued or failed diagnosis of it is settled
    repository.settle_job(session, record.id, now=row.created_at or datetime.now(UTC))
    return read_diagnosis(row)


def list_diagnoses(
    session: Session,
    org_id: uuid.UUID,
    filters: DiagnosisFilters,
    *,
    cursor: str | None,
    limit: int,
) -> DiagnosisPage:
    """One page of the organization's diagnoses, newest measurement first."""
    after = decode_cursor(cursor) if cursor else None
    rows = repository.list_diagnoses(session, org_id, filters, after=after, limit=limit + 1)
    page, more = rows[:limit], len(rows) > limit
    return DiagnosisPage(
        items=[read_diagnosis(row) for row in page],
        next_cursor=_next_cursor(page) if more else None,
    )


def point_trend(
    session: Session,
    org_id: uuid.UUID,
    point_id: uuid.UUID,
    *,
    since: datetime | None,
    until: datetime | None,
    cursor: str | None,
    limit: int,
) -> TrendRead:
    """Indicators, verdict and size of the latest diagnosis of each record of a point."""
    get_point(session, org_id, point_id)
    filters = DiagnosisFilters(point_id=point_id, since=since, until=until)
    after = decode_cursor(cursor) if cursor else None
    rows = repository.list_diagnoses(
        session, org_id, filters, after=after, limit=limit + 1, newest_first=False
    )
    page, more = rows[:limit], len(rows) > limit
    return TrendRead(
        point_id=point_id,
        items=[_trend_point(row) for row in page],
        next_cursor=_next_cursor(page) if more else None,
    )


def _next_cursor(page: list[Diagnosis]) -> str:
    last = page[-1]
    return encode_cursor(Position(last.measured_at, last.id))


def _trend_point(row: Diagnosis) -> TrendPoint:
    read = read_diagnosis(row)
    peak: dict[str, float | None] = {family: None for family in read.significance}
    for line in read.evidence:
        best = peak.get(line.family)
        if line.snr_db is not None and (best is None or line.snr_db > best):
            peak[line.family] = line.snr_db
    return TrendPoint(
        measured_at=read.measured_at,
        record_id=read.record_id,
        diagnosis_id=read.id,
        verdict=read.verdict,
        confidence=read.confidence,
        size_mm=read.size_mm,
        size_interval_mm=read.size_interval_mm,
        size_below_resolution=read.size_below_resolution,
        size_basis=read.size_basis,
        shaft_speed_hz=read.shaft_speed_hz,
        significance=read.significance,
        peak_snr_db=peak,
        indicators=read.indicators,
    )
