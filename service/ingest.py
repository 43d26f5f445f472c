"""Store a record and diagnose it: ``POST /v1/records``, the console's upload, a stored
simulation.

Open the upload (``service.readers``: the layout and size checked, the samples not read
yet), merge its metadata, settle the diagnosis inputs (``service.settle``) and
check them against the limits, stage the samples (``service.storage``: checked and
hashed a chunk at a time into a temporary ``.npy`` file, in the float type the client
sent, else float64, so that a long record is never held whole in the server), adopt
that file as the blob, commit the row with its queued diagnosis, then diagnose. That
commit is the only one here, before the diagnosis: a 201 never depends on the diagnosis,
and SQLite's write lock is not held while it computes.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from pydantic import ValidationError
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from model.bearing import BearingGeometry, fault_frequencies
from service.assets.service import get_point
from service.bearings.service import geometry_for, resolve_bearing
from service.config import Settings
from service.diagnoses import repository as diagnoses_repository
from service.diagnoses.queue import DiagnosisQueue, run_claimed
from service.diagnoses.schemas import RecordWithDiagnosis
from service.diagnoses.service import RecordContext, with_diagnoses, with_diagnosis
from service.errors import (
    NotFound,
    PayloadTooLarge,
    ProblemError,
    Unprocessable,
    UnsupportedMediaType,
)
from service.orm.assets import Point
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
from service.records.schemas import RecordMetadata
from service.records.upload import Upload
from service.settle import Names, Settled, SettleError, settle
from service.storage import BlobStore
from service.storage.npy_blocks import NpyBlocks
from service.workers import WorkerPool

logger = logging.getLogger("bearing_cm.ingest")

# the API takes fs and speed as query parameters (or form or JSON fields) of these names
_API_NAMES = Names(fs_hz="fs_hz", rpm="rpm")


class InsufficientStorage(ProblemError):
    status = 507


# A clock a little ahead of ours is fine; a record from next week is a mistake.
_MAX_CLOCK_AHEAD = timedelta(hours=24)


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
    them, whatever dtype it stores): the hash of the two, as rows stored earlier hold it,
    so that a retry matches whatever form (raw, ``.npy``, float32 or float64, ...) its
    body comes in, and a retry of a request first stored as float64 still matches.
    """
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=str).encode())


def _replay(session: Session, existing: Record, fingerprint: str, key: str) -> Ingested:
    if existing.request_sha256 != fingerprint:
        raise Unprocessable(
            f"Idempotency-Key {key!r} was already used for a different record "
            f"({existing.id}); use a new key for a new record"
        )
    (read,) = with_diagnoses(session, existing.organization_id, [existing])
    return Ingested(record=read, replayed=True)


@dataclass(frozen=True)
class _Subject:
    """The bearing of an upload, and its point when it names one."""

    bearing_name: str
    bearing_id: uuid.UUID | None
    geometry: BearingGeometry
    point: Point | None


def _subject(session: Session, org_id: uuid.UUID, meta: RecordMetadata) -> _Subject:
    if (meta.point_id is None) == (meta.bearing is None):
        raise Unprocessable(
            "give exactly one of point_id (a measurement point) or bearing (for a record "
            "without a point)"
        )
    if meta.point_id is not None:
        try:
            point = get_point(session, org_id, meta.point_id)
        except NotFound:
            raise Unprocessable(f"point_id {meta.point_id}: no such measurement point") from None
        geometry = geometry_for(
            session, org_id, bearing_id=point.bearing_id, bearing_name=point.bearing_name
        )
        return _Subject(point.bearing_name, point.bearing_id, geometry, point)
    assert meta.bearing is not None
    resolved = resolve_bearing(session, org_id, meta.bearing)
    return _Subject(resolved.name, resolved.bearing_id, resolved.geometry, None)


def _settled(
    meta: RecordMetadata, decoded: StreamedRecord, subject: _Subject, settings: Settings
) -> Settled:
    try:
        settled = settle(
            fs_hz=meta.fs_hz,
            rpm=meta.rpm,
            file_fs_hz=decoded.fs_hz,
            file_rpm=decoded.rpm,
            geometry=subject.geometry,
            load_n=meta.load_n,
            default_load_n=subject.point.load_n if subject.point else None,
            source=f"{decoded.source_format} file",
            names=_API_NAMES,
        )
    except SettleError as exc:
        raise Unprocessable(str(exc)) from None
    for note in settled.notes:
        logger.info("upload: %s", note)
    check_record(
        n_samples=decoded.n_samples,
        fs_hz=settled.fs_hz,
        rpm=settled.rpm,
        geometry=settled.geometry,
        settings=settings,
    )
    return settled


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
    subject = _subject(session, org_id, meta)
    settled = _settled(meta, decoded, subject, settings)
    point = subject.point
    now = datetime.now(UTC)
    measured_at = _measured_at(meta, now)
    resolved = {
        "point_id": point.id if point else None,
        "bearing": subject.bearing_name,
        "bearing_id": subject.bearing_id,
        "fs_hz": settled.fs_hz,
        "rpm": settled.rpm,
        "load_n": settled.load_n,
        "units": meta.units or "g",
        "measured_at": meta.measured_at,
    }
    record_id = uuid.uuid4()
    store = BlobStore(settings.blob_dir)
    request_hash = _fingerprint(resolved)
    with _reader_errors(), _storage_errors(record_id):
        staged = store.stage(
            decoded.chunks(),
            decoded.n_samples,
            dtype=decoded.dtype,
            data_digests=[request_hash],
        )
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
        bearing_name=subject.bearing_name,
        bearing_id=subject.bearing_id,
        fs_hz=settled.fs_hz,
        rpm=settled.rpm,
        load_n=settled.load_n,
        units=meta.units or "g",
        n_samples=staged.n_samples,
        dtype=staged.dtype,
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
    if claim is None:
        return Ingested(record=with_diagnosis(record, None), replayed=False)
    samples = NpyBlocks(store.path(blob.key)) if pool is None else None
    if queue is not None:
        queue.hold(claim)
    try:
        status, row, error = run_claimed(
            session,
            claim,
            settings=settings,
            pool=pool,
            record=record,
            samples=samples,
            context=RecordContext(geometry=settled.geometry, point=point),
        )
    finally:
        if queue is not None:
            queue.drop(claim)
    read = with_diagnosis(record, row, status=status, error=error)  # type: ignore[arg-type]
    return Ingested(record=read, replayed=False)
