"""``/v1/records``: upload a record (and get its diagnosis), read, list, fetch samples."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Header, Query, Response, status
from fastapi.responses import FileResponse

from service.auth.deps import ReadPrincipal, WritePrincipal
from service.deps import SessionDep, SettingsDep, WorkerPoolDep
from service.diagnoses import service as diagnoses_service
from service.diagnoses.queue import QueueDep
from service.diagnoses.schemas import RecordPage, RecordWithDiagnosis
from service.ingest import ingest_record
from service.problems import problem_responses
from service.records import service
from service.records.repository import RecordFilters
from service.records.schemas import RecordMetadata
from service.records.upload import UploadDep
from service.routing import TransactionRoute
from service.timestamps import Instant

router = APIRouter(prefix="/records", tags=["records"], route_class=TransactionRoute)

_UPLOAD_DOC = """The body is the record, in one of these forms:

* raw little-endian samples, `Content-Type: application/octet-stream`, with `dtype`
  float32 (default) or float64;
* a `.npy`, `.npz`, `.wav`, `.csv` or `.mat` file, as the body with its content type
  or as a multipart upload (`curl -F file=@record.npz`; form fields may carry the
  metadata);
* small JSON: `{"samples": [...], "fs_hz": ..., "rpm": ..., "bearing": ...}`.

Metadata go in query parameters (or form/JSON fields): `point_id` or `bearing`, `fs_hz`
and `rpm` (unless the file gives them), `load_n`, `measured_at`, `units`.
"""


@router.post(
    "",
    response_model=RecordWithDiagnosis,
    status_code=status.HTTP_201_CREATED,
    summary="Upload a record and diagnose it",
    description=_UPLOAD_DOC,
    responses=problem_responses(507),
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "properties": {"file": {"type": "string", "format": "binary"}},
                        "required": ["file"],
                    }
                },
                "application/json": {
                    "schema": {
                        "type": "object",
                        "properties": {"samples": {"type": "array", "items": {"type": "number"}}},
                        "required": ["samples"],
                    }
                },
            },
        }
    },
)
def create_record(
    principal: WritePrincipal,
    session: SessionDep,
    settings: SettingsDep,
    pool: WorkerPoolDep,
    queue: QueueDep,
    upload: UploadDep,
    metadata: Annotated[RecordMetadata, Query()],
    response: Response,
    idempotency_key: Annotated[
        str | None,
        Header(
            min_length=1,
            max_length=255,
            description="A retried POST with the same key returns the first result.",
        ),
    ] = None,
) -> RecordWithDiagnosis:
    """Store a record durably and return it with its diagnosis."""
    ingested = ingest_record(
        session,
        org_id=principal.org_id,
        upload=upload,
        query=metadata,
        idempotency_key=idempotency_key,
        settings=settings,
        pool=pool,
        queue=queue,
    )
    response.headers["Location"] = f"/v1/records/{ingested.record.id}"
    if ingested.replayed:
        response.headers["Idempotent-Replayed"] = "true"
    return ingested.record


@router.get("", response_model=RecordPage, summary="List records")
def list_records(
    principal: ReadPrincipal,
    session: SessionDep,
    settings: SettingsDep,
    point_id: Annotated[uuid.UUID | None, Query(description="Only this point's.")] = None,
    asset_id: Annotated[uuid.UUID | None, Query(description="Only this asset's.")] = None,
    since: Annotated[Instant | None, Query(description="measured_at >= since (ISO 8601).")] = None,
    until: Annotated[Instant | None, Query(description="measured_at < until (ISO 8601).")] = None,
    verdict: Annotated[
        str | None,
        Query(
            pattern="^(healthy|outer|inner|ball|no_call)$",
            description="Only records whose latest diagnosis has this verdict.",
        ),
    ] = None,
    cursor: Annotated[
        str | None, Query(max_length=500, description="next_cursor of the previous page.")
    ] = None,
    limit: Annotated[int, Query(ge=1, description="Page size (at most max_page_size).")] = 50,
) -> RecordPage:
    """Records newest measurement first, filtered, one page at a time (keyset cursor)."""
    filters = RecordFilters(
        point_id=point_id, asset_id=asset_id, since=since, until=until, verdict=verdict
    )
    return diagnoses_service.list_records(
        session,
        principal.org_id,
        filters,
        cursor=cursor,
        limit=min(limit, settings.max_page_size),
    )


@router.get("/{record_id}", response_model=RecordWithDiagnosis, summary="Get a record")
def get_record(
    record_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep
) -> RecordWithDiagnosis:
    """One record with its latest diagnosis."""
    return diagnoses_service.get_record_with_diagnosis(session, principal.org_id, record_id)


@router.get(
    "/{record_id}/samples",
    response_class=FileResponse,
    summary="Download a record's samples",
    responses={
        200: {
            "content": {"application/x-npy": {}},
            "description": "A .npy file of the record's dtype (float16, float32 or float64).",
        }
    },
)
def get_samples(
    record_id: uuid.UUID, principal: ReadPrincipal, session: SessionDep, settings: SettingsDep
) -> FileResponse:
    """The samples as the stored ``.npy`` file, in the record's ``dtype``."""
    record, path = service.samples_path(session, principal.org_id, record_id, settings)
    return FileResponse(
        path,
        media_type="application/x-npy",
        filename=f"{record.id}.npy",
        headers={"Digest": f"sha-256={record.blob_sha256}", "ETag": f'"{record.blob_sha256}"'},
    )
