"""The ingest path of a record and the read side.

Ingest: open the upload (``service.readers``: the layout and size checked, the samples
not read yet), merge its metadata, validate it against the limits and the bearing's
kinematics, stage the samples (``service.storage``: converted, checked and hashed a chunk
at a time into a temporary ``.npy`` file, so that a long record is never held whole in
the server), adopt that file as the blob, commit the row, then diagnose. The row is
committed before the diagnosis so that a 201 never depends on the diagnosis, and SQLite's
write lock is not held while it computes.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import logging
import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from model.bearing import BearingGeometry, fault_frequencies
from service.assets.service import get_point
from service.bearings.service import geometry_for, resolve_bearing
from service.config import Settings
from service.diagnoses import repository as diagnoses_repository
from service.diagnoses.repository import Claim
from service.errors import (
    NotFound,
    PayloadTooLarge,
    ProblemError,
    Unprocessable,
    UnsupportedMediaType,
)
from service.orm.diagnoses import Diagnosis
from service.orm.records import Record
from service.readers import (
    DecodeLimit,
    DecoderLimits,
    ReaderError,
    StreamedRecord,
    TooManyBytes,
    TooManySamples,
    UnsupportedFormat,
    detect_format,
    stream_samples,
)
from service.records import repository
from service.records.schemas import (
    DiagnosisStatus,
    RecordMetadata,
    RecordRead,
    RecordWithDiagnosis,
)
from service.records.upload import Upload
from service.storage import BlobStore
from service.storage.npy_blocks import NpyBlocks
from service.timestamps import utc_instant
from service.workers import WorkerPool

if TYPE_CHECKING:
    from service.diagnoses.queue import DiagnosisQueue

logger = logging.getLogger("bearing_cm.records")


class InsufficientStorage(ProblemError):
    status = 507


# A clock a little ahead of ours is fine; a record from next week is a mistake.
_MAX_CLOCK_AHEAD = timedelta(hours=24)
# fs_hz from the query and from the file may differ by rounding only.
_FS_RTOL = 1e-6


@dataclass(frozen=True)
class Ingested:
    """The outcome of a POST: the record, its diagnosis, and whether it is a replay."""

    record: RecordWithDiagnosis
    replayed: bool


@contextmanager
def _reader_errors() -> Iterator[None]:
    """A reader's error as its answer: opening the upload and reading its samples."""
    try:
        yield
    except TooManySamples as exc:
        raise PayloadTooLarge(f"{exc} (BCM_MAX_SAMPLES)") from exc
    except TooManyBytes as exc:
        raise PayloadTooLarge(f"{exc} (BCM_MAX_BODY_BYTES)") from exc
    except DecodeLimit as exc:
        raise PayloadTooLarge(f"{exc} (BCM_DECODER_MEMORY_BYTES, BCM_DECODER_TIMEOUT_S)") from exc
    except UnsupportedFormat as exc:
        raise UnsupportedMediaType(str(exc)) from exc
    except ReaderError as exc:
        raise Unprocessable(str(exc)) from exc


@contextmanager
def _storage_errors(record_id: uuid.UUID) -> Iterator[None]:
    """A failed write of the samples (a full disk, ...) as a 507: nothing is recorded."""
    try:
        yield
    except OSError as exc:
        logger.exception("cannot store the samples of record %s", record_id)
        raise InsufficientStorage(
            f"the samples could not be stored ({exc.strerror or exc}); nothing was recorded, "
            "retry later"
        ) from exc


def _check_json_size(upload: Upload, meta: RecordMetadata, settings: Settings) -> None:
    """A JSON record, however it came (body, multipart, chunked), under the JSON limit."""

    def head() -> bytes:
        upload.file.seek(0)
        return upload.file.read(1024)

    fmt = detect_format(upload.content_type, upload.filename, dtype=meta.dtype, head=head)
    size = upload.file.seek(0, os.SEEK_END)
    upload.file.seek(0)
    if fmt == "json" and size > settings.max_json_bytes:
        raise PayloadTooLarge(
            f"the JSON record has {size} bytes, more than the limit of "
            f"{settings.max_json_bytes} bytes (the JSON limit, BCM_MAX_JSON_BYTES)"
        )


def _open(upload: Upload, meta: RecordMetadata, settings: Settings) -> StreamedRecord:
    channel: str | int | None = meta.channel
    if isinstance(channel, str) and channel.isdigit():
        channel = int(channel)
    with _reader_errors():
        _check_json_size(upload, meta, settings)
        return stream_samples(
            upload.file,
            content_type=upload.content_type,
            filename=upload.filename,
            dtype=meta.dtype,
            channel=channel,
            max_samples=settings.max_samples,
            max_bytes=settings.max_body_bytes,
            limits=DecoderLimits(
                memory_bytes=settings.decoder_memory_bytes,
                cpu_s=max(1, round(settings.decoder_timeout_s)),
                wall_s=settings.decoder_timeout_s,
            ),
            spool_dir=BlobStore(settings.blob_dir).tmp_dir,
        )


def _validated(fields: dict[str, Any], where: str) -> RecordMetadata:
    try:
        return RecordMetadata.model_validate(fields)
    except ValidationError as exc:
        errors = [
            {"loc": [where, *e["loc"]], "msg": e["msg"], "type": e["type"]} for e in exc.errors()
        ]
        detail = "; ".join(
            f"{where}.{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors()
        )
        raise Unprocessable(detail, errors=errors) from exc


def _json_metadata(upload: Upload) -> RecordMetadata | None:
    """The metadata fields of a JSON record (everything but ``samples``)."""
    upload.file.seek(0)
    body = json.load(upload.file)  # already decoded once: it is valid JSON
    if not isinstance(body, dict):
        return None
    fields = {k: v for k, v in body.items() if k != "samples"}
    return _validated(fields, "body") if fields else None


def _merge(query: RecordMetadata, body: RecordMetadata | None, where: str) -> RecordMetadata:
    if body is None:
        return query
    merged = query.model_dump(exclude_unset=True)
    for name, value in body.model_dump(exclude_unset=True).items():
        if name in merged and merged[name] != value:
            raise Unprocessable(
                f"{name} is given twice, differently: {merged[name]!r} (query) and "
                f"{value!r} ({where})"
            )
        merged[name] = value
    return RecordMetadata.model_validate(merged)


def _fs_hz(meta: RecordMetadata, decoded: StreamedRecord) -> float:
    if meta.fs_hz is not None and decoded.fs_hz is not None:
        if abs(meta.fs_hz - decoded.fs_hz) > _FS_RTOL * decoded.fs_hz:
            raise Unprocessable(
                f"fs_hz={meta.fs_hz:g} contradicts the sampling rate in the "
                f"{decoded.source_format} file ({decoded.fs_hz:g} Hz)"
            )
    fs_hz = meta.fs_hz if meta.fs_hz is not None else decoded.fs_hz
    if fs_hz is None:
        raise Unprocessable(
            f"fs_hz is required: the {decoded.source_format} body does not give the "
            "sampling rate (pass fs_hz as a query parameter)"
        )
    return fs_hz


def _rpm(meta: RecordMetadata, decoded: StreamedRecord) -> float:
    # the caller's speed wins over a file's: files often carry a nominal one
    rpm = meta.rpm if meta.rpm is not None else decoded.rpm
    if rpm is None:
        raise Unprocessable(
            f"rpm is required: the {decoded.source_format} body does not give the shaft "
            "speed (pass rpm as a query parameter)"
        )
    return rpm


def check_record(
    *,
    n_samples: int,
    fs_hz: float,
    rpm: float,
    geometry: BearingGeometry,
    settings: Settings,
) -> None:
    """Refuse a record that cannot be diagnosed, saying why (422)."""
    if not fs_hz <= settings.max_fs_hz:
        raise Unprocessable(f"fs_hz must be <= {settings.max_fs_hz:g} Hz, got {fs_hz:g}")
    if not settings.min_rpm <= rpm <= settings.max_rpm:
        hint = ""
        if settings.min_rpm <= rpm * 60.0 <= settings.max_rpm:
            hint = f" (a speed in rev/s? {rpm:g} rev/s is {rpm * 60.0:g} rev/min)"
        raise Unprocessable(
            f"rpm must be in [{settings.min_rpm:g}, {settings.max_rpm:g}] "
            f"(BCM_MIN_RPM, BCM_MAX_RPM), got {rpm:g}{hint}"
        )
    duration_s = n_samples / fs_hz
    if duration_s < settings.min_record_s:
        raise Unprocessable(
            f"the record is too short: {n_samples} samples at {fs_hz:g} Hz last "
            f"{duration_s:.4g} s, at least {settings.min_record_s:g} s are needed "
            "(BCM_MIN_RECORD_S)"
        )
    frequencies = fault_frequencies(geometry, shaft_speed_hz=rpm / 60.0)
    nyquist_hz = fs_hz / 2.0
    for label, value_hz in (
        ("BPFI", frequencies.bpfi_hz),
        ("BPFO", frequencies.bpfo_hz),
        ("BSF", frequencies.bsf_hz),
    ):
        if value_hz >= nyquist_hz:
            raise Unprocessable(
                f"{label} of {geometry.name} at {rpm:g} rpm is {value_hz:.4g} Hz, not below "
                f"the Nyquist frequency {nyquist_hz:.4g} Hz of fs_hz={fs_hz:g}: "
                "sample faster, or check rpm and fs_hz"
            )


def _measured_at(meta: RecordMetadata, now: datetime) -> datetime:
    measured_at = (meta.measured_at or now).astimezone(UTC)
    if measured_at > now + _MAX_CLOCK_AHEAD:
        raise Unprocessable(
            f"measured_at {measured_at.isoformat()} is in the future (now {now.isoformat()})"
        )
    return measured_at


def _fingerprint(resolved: dict[str, Any]) -> hashlib._Hash:
    """The Idempotency-Key fingerprint of a request, seeded with its resolved metadata.

    The float64 bytes of its samples follow (``BlobStore.stage`` feeds them as it writes
    them): the hash of the two, as rows stored earlier hold it, so that a retry matches
    whatever form (raw, ``.npy``, ...) its body comes in.
    """
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=str).encode())


def record_read(record: Record) -> RecordRead:
    return RecordRead(
        id=record.id,
        point_id=record.point_id,
        asset_id=record.asset_id,
        bearing=record.bearing_name,
        bearing_id=record.bearing_id,
        fs_hz=record.fs_hz,
        rpm=record.rpm,
        load_n=record.load_n,
        units=record.units,  # type: ignore[arg-type]
        n_samples=record.n_samples,
        duration_s=record.duration_s,
        source_format=record.source_format,
        measured_at=record.measured_at,
        created_at=record.created_at,
        samples_sha256=record.blob_sha256,
    )


def diagnosis_payload(row: Diagnosis) -> dict[str, Any]:
    """The JSON of a stored diagnosis, as GET /v1/records/{id}/diagnosis gives it."""
    # imported here: the diagnoses package builds on this one
    from service.diagnoses.service import read_diagnosis

    return read_diagnosis(row).model_dump(mode="json")


def with_diagnosis(
    record: Record, diagnosis: Diagnosis | None, *, status: DiagnosisStatus | None = None
) -> RecordWithDiagnosis:
    return RecordWithDiagnosis(
        **record_read(record).model_dump(),
        diagnosis_status=status or ("done" if diagnosis is not None else "pending"),
        diagnosis=diagnosis_payload(diagnosis) if diagnosis is not None else None,
    )


def _diagnose(
    session: Session,
    record: Record,
    claim: Claim | None,
    samples: NpyBlocks | None,
    settings: Settings,
    pool: WorkerPool | None,
) -> RecordWithDiagnosis:
    """Run the claimed diagnosis of a committed record; a failure leaves the record stored
    (and, unless the record cannot be diagnosed, its job to the queue)."""
    from service.diagnoses.queue import run_claimed

    if claim is None:
        return with_diagnosis(record, None)
    status, row = run_claimed(
        session, claim, settings=settings, pool=pool, record=record, samples=samples
    )
    return with_diagnosis(record, row, status=status)  # type: ignore[arg-type]


def with_diagnoses(
    session: Session, org_id: uuid.UUID, records: list[Record]
) -> list[RecordWithDiagnosis]:
    """``records`` with their latest diagnoses, or the state of their queued diagnosis."""
    ids = [r.id for r in records]
    latest = repository.latest_diagnoses(session, org_id, ids)
    statuses = repository.job_statuses(session, org_id, ids)
    reads = []
    for r in records:
        status = None if r.id in latest else statuses.get(r.id)
        reads.append(with_diagnosis(r, latest.get(r.id), status=status))  # type: ignore[arg-type]
    return reads


def _replay(session: Session, existing: Record, fingerprint: str, key: str) -> Ingested:
    if existing.request_sha256 != fingerprint:
        raise Unprocessable(
            f"Idempotency-Key {key!r} was already used for a different record "
            f"({existing.id}); use a new key for a new record"
        )
    (read,) = with_diagnoses(session, existing.organization_id, [existing])
    return Ingested(record=read, replayed=True)


def ingest_record(
    session: Session,
    *,
    org_id: uuid.UUID,
    upload: Upload,
    query: RecordMetadata,
    idempotency_key: str | None,
    settings: Settings,
    pool: WorkerPool | None,
    queue: DiagnosisQueue | None,
) -> Ingested:
    """Decode, validate, store and diagnose one uploaded record (in a worker of ``pool``).

    The record is committed with its queued diagnosis, claimed by this request when it
    diagnoses on ingest (``queue`` renews the claim meanwhile); otherwise, or if this
    process dies first, the diagnosis queue of whichever process gets to it runs it.
    """
    form = _validated(upload.fields, "form") if upload.fields else None
    meta = _merge(query, form, "form")
    decoded = _open(upload, meta, settings)
    if upload.is_json and not upload.multipart:
        meta = _merge(meta, _json_metadata(upload), "body")
    if (meta.point_id is None) == (meta.bearing is None):
        raise Unprocessable(
            "give exactly one of point_id (a measurement point) or bearing (for a record "
            "without a point)"
        )
    point = None
    if meta.point_id is not None:
        try:
            point = get_point(session, org_id, meta.point_id)
        except NotFound:
            raise Unprocessable(f"point_id {meta.point_id}: no such measurement point") from None
        bearing_name, bearing_id = point.bearing_name, point.bearing_id
        geometry = geometry_for(session, org_id, bearing_id=bearing_id, bearing_name=bearing_name)
    else:
        assert meta.bearing is not None
        resolved_bearing = resolve_bearing(session, org_id, meta.bearing)
        bearing_name, bearing_id = resolved_bearing.name, resolved_bearing.bearing_id
        geometry = resolved_bearing.geometry
    fs_hz = _fs_hz(meta, decoded)
    rpm = _rpm(meta, decoded)
    check_record(
        n_samples=decoded.n_samples, fs_hz=fs_hz, rpm=rpm, geometry=geometry, settings=settings
    )
    now = datetime.now(UTC)
    measured_at = _measured_at(meta, now)
    load_n = meta.load_n if meta.load_n is not None else (point.load_n if point else None)
    resolved = {
        "point_id": point.id if point else None,
        "bearing": bearing_name,
        "bearing_id": bearing_id,
        "fs_hz": fs_hz,
        "rpm": rpm,
        "load_n": load_n,
        "units": meta.units or "g",
        "measured_at": meta.measured_at,
    }
    record_id = uuid.uuid4()
    store = BlobStore(settings.blob_dir)
    request_hash = _fingerprint(resolved)
    with _reader_errors(), _storage_errors(record_id):
        staged = store.stage(decoded.chunks(), decoded.n_samples, data_digests=[request_hash])
    fingerprint = request_hash.hexdigest()
    with staged:  # the staged file goes on every way out, unless it became the blob
        if idempotency_key is not None:
            existing = repository.get_by_idempotency_key(session, org_id, idempotency_key)
            if existing is not None:
                return _replay(session, existing, fingerprint, idempotency_key)
        with _storage_errors(record_id):
            blob = store.adopt(f"{org_id}/{record_id.hex[:2]}/{record_id}.npy", staged)
    record = Record(
        id=record_id,
        organization_id=org_id,
        point_id=point.id if point else None,
        asset_id=point.asset_id if point else None,
        bearing_name=bearing_name,
        bearing_id=bearing_id,
        fs_hz=fs_hz,
        rpm=rpm,
        load_n=load_n,
        units=meta.units or "g",
        n_samples=staged.n_samples,
        source_format=decoded.source_format,
        measured_at=measured_at,
        created_at=now,
        blob_key=blob.key,
        blob_sha256=blob.sha256,
        blob_bytes=blob.n_bytes,
        idempotency_key=idempotency_key,
        request_sha256=fingerprint,
    )
    worker = queue.worker if queue is not None else f"ingest:{os.getpid()}"
    try:
        repository.add_record(session, record)
        claim = diagnoses_repository.add_job(
            session,
            record.id,
            org_id,
            now=now,
            claim_for=worker if settings.diagnose_on_ingest else None,
            lease_until=datetime.now(UTC) + timedelta(seconds=settings.diagnosis_lease_s),
        )
        # committed here, not at the end of the request: the 201 promise is about the
        # record, and the diagnosis below must not hold SQLite's write lock
        session.commit()
    except IntegrityError:
        session.rollback()
        store.delete(blob.key)
        existing = (
            repository.get_by_idempotency_key(session, org_id, idempotency_key)
            if idempotency_key is not None
            else None
        )
        if existing is None:
            raise
        # a concurrent request with the same key won the race
        return _replay(session, existing, fingerprint, idempotency_key)  # type: ignore[arg-type]
    # a worker reads the blob itself, and so does this thread, a block at a time: either
    # way the samples are never held whole in the server (a record decoded whole goes here)
    del decoded
    samples = NpyBlocks(store.path(blob.key)) if pool is None else None
    if claim is not None and queue is not None:
        queue.hold(claim)
    try:
        read = _diagnose(session, record, claim, samples, settings, pool)
    finally:
        if claim is not None and queue is not None:
            queue.drop(claim)
    return Ingested(record=read, replayed=False)


def get_record(session: Session, org_id: uuid.UUID, record_id: uuid.UUID) -> Record:
    """The record, or 404 (also for another organization's record)."""
    record = repository.get_record(session, org_id, record_id)
    if record is None:
        raise NotFound(f"no record {record_id}")
    return record


def get_record_with_diagnosis(
    session: Session, org_id: uuid.UUID, record_id: uuid.UUID
) -> RecordWithDiagnosis:
    (read,) = with_diagnoses(session, org_id, [get_record(session, org_id, record_id)])
    return read


def list_records(
    session: Session,
    org_id: uuid.UUID,
    filters: repository.RecordFilters,
    *,
    cursor: str | None,
    limit: int,
) -> tuple[list[RecordWithDiagnosis], str | None]:
    """One page of records with their latest diagnoses, and the cursor of the next."""
    after = decode_cursor(cursor) if cursor else None
    rows = repository.list_records(session, org_id, filters, after=after, limit=limit + 1)
    page, more = rows[:limit], len(rows) > limit
    items = with_diagnoses(session, org_id, page)
    next_cursor = (
        encode_cursor(repository.Position(page[-1].measured_at, page[-1].id)) if more else None
    )
    return items, next_cursor


def samples_path(
    session: Session, org_id: uuid.UUID, record_id: uuid.UUID, settings: Settings
) -> tuple[Record, Path]:
    """The record and its stored ``.npy`` file."""
    record = get_record(session, org_id, record_id)
    path = BlobStore(settings.blob_dir).path(record.blob_key)
    if not path.is_file():
        # a row always has its blob; this is a lost disk, not bad input
        raise RuntimeError(f"the samples of record {record.id} are missing at {path}")
    return record, path


def encode_cursor(position: repository.Position) -> str:
    """The opaque text a client sends back as ``cursor``."""
    raw = json.dumps([position.measured_at.isoformat(), str(position.id)]).encode()
    return base64.urlsafe_b64encode(raw).decode().rstrip("=")


def decode_cursor(cursor: str) -> repository.Position:
    """The position ``cursor`` stands for; 422 for anything ``encode_cursor`` did not make."""
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4))
        measured_at, record_id = json.loads(raw)
        position = repository.Position(datetime.fromisoformat(measured_at), uuid.UUID(record_id))
    except (binascii.Error, ValueError, TypeError, UnicodeDecodeError) as exc:
        raise Unprocessable(f"cursor {cursor!r} is not a cursor this API returned") from exc
    if position.measured_at.tzinfo is None:
        raise Unprocessable(f"cursor {cursor!r} is not a cursor this API returned")
    try:
        measured_at_utc = utc_instant(position.measured_at)
    except ValueError as exc:
        raise Unprocessable(f"cursor {cursor!r}: {exc}") from None
    return repository.Position(measured_at_utc, position.id)
