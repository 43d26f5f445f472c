"""The body of ``POST /v1/records``, streamed under the size limit.

A raw body (octet-stream, .npy, .wav, JSON, ...) is written chunk by chunk to a temporary
file next to the blob store, never held in memory whole; a multipart body is parsed as it
arrives (its file part spools to disk past 1 MiB). Both count bytes as they come: past
``max_body_bytes`` the upload stops with 413, whatever Content-Length said (or did not
say, for a chunked body); a body that ends before or runs past its Content-Length is a
400, one that sends nothing for ``body_timeout_s`` a 408.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, BinaryIO

import anyio
from fastapi import Depends, Request
from starlette.datastructures import UploadFile
from starlette.formparsers import MultiPartException, MultiPartParser
from starlette.requests import ClientDisconnect

from service.auth.deps import Principal, require_write
from service.deps import SettingsDep
from service.errors import BadRequest, PayloadTooLarge, RequestTimeout, Unprocessable
from service.storage import BlobStore

_MULTIPART = "multipart/form-data"
_JSON_TYPES = ("application/json",)


@dataclass
class Upload:
    """The uploaded record: a file to decode plus what the request said about it."""

    file: BinaryIO
    content_type: str | None
    filename: str | None
    n_bytes: int
    fields: dict[str, str] = field(default_factory=dict)
    multipart: bool = False

    @property
    def base_type(self) -> str:
        return (self.content_type or "").split(";", 1)[0].strip().lower()

    @property
    def is_json(self) -> bool:
        return self.base_type in _JSON_TYPES or self.base_type.endswith("+json")


def _declared_length(request: Request) -> int | None:
    value = request.headers.get("content-length")
    if value is None:
        return None
    try:
        length = int(value)
    except ValueError:
        raise BadRequest(f"Content-Length {value!r} is not a number") from None
    if length < 0:
        raise BadRequest(f"Content-Length {value!r} is negative")
    return length


class _Counter:
    """The request body as an async stream that enforces the limit and Content-Length."""

    def __init__(
        self,
        request: Request,
        *,
        limit: int,
        limit_name: str,
        declared: int | None,
        timeout_s: float,
    ) -> None:
        self.request = request
        self.timeout_s = timeout_s
        self.limit = limit
        self.limit_name = limit_name
        self.declared = declared
        self.n_bytes = 0

    async def _chunks(self) -> AsyncIterator[bytes]:
        """The body's chunks; one that takes longer than the body timeout is a 408."""
        chunks = self.request.stream().__aiter__()
        while True:
            try:
                with anyio.fail_after(self.timeout_s):
                    chunk = await chunks.__anext__()
            except StopAsyncIteration:
                return
            except TimeoutError:
                raise RequestTimeout(
                    f"the body sent nothing for {self.timeout_s:g} s after {self.n_bytes} bytes "
                    "(BCM_BODY_TIMEOUT_S)"
                ) from None
            yield chunk

    async def stream(self) -> AsyncIterator[bytes]:
        try:
            async for chunk in self._chunks():
                if not chunk:
                    continue
                self.n_bytes += len(chunk)
                if self.n_bytes > self.limit:
                    raise PayloadTooLarge(
                        f"the body exceeds the limit of {self.limit} bytes ({self.limit_name})"
                    )
                if self.declared is not None and self.n_bytes > self.declared:
                    raise BadRequest(
                        f"the body is longer than its Content-Length of {self.declared} bytes"
                    )
                yield chunk
        except ClientDisconnect:
            raise BadRequest(
                f"the client disconnected after {self.n_bytes} bytes of the body"
                + (f" (Content-Length said {self.declared})" if self.declared is not None else "")
            ) from None
        if self.declared is not None and self.n_bytes != self.declared:
            raise BadRequest(
                f"the body has {self.n_bytes} bytes but its Content-Length said {self.declared}"
            )


async def _spool_raw(counter: _Counter, tmp_dir: Path) -> tuple[BinaryIO, Path]:
    fd, name = tempfile.mkstemp(prefix="upload-", suffix=".part", dir=tmp_dir)
    path = Path(name)
    f = os.fdopen(fd, "w+b")
    try:
        async for chunk in counter.stream():
            f.write(chunk)
        f.flush()
        f.seek(0)
    except BaseException:
        f.close()
        path.unlink(missing_ok=True)
        raise
    return f, path


async def _parse_multipart(request: Request, counter: _Counter) -> Upload:
    parser = MultiPartParser(request.headers, counter.stream(), max_files=1, max_fields=20)
    try:
        form = await parser.parse()
    except MultiPartException as exc:
        raise BadRequest(f"invalid multipart body: {exc.message}") from exc
    files = [(k, v) for k, v in form.multi_items() if isinstance(v, UploadFile)]
    fields = {k: v for k, v in form.multi_items() if isinstance(v, str)}
    if not files:
        await form.close()
        raise BadRequest(
            "the multipart body has no file part: send the record as a file field "
            "(e.g. curl -F file=@record.npy)"
        )
    _, upload = files[0]
    return Upload(
        file=upload.file,  # type: ignore[arg-type]
        content_type=upload.content_type,
        filename=upload.filename,
        n_bytes=counter.n_bytes,
        fields=fields,
        multipart=True,
    )


async def receive_upload(
    request: Request,
    settings: SettingsDep,
    # authentication first: nothing is read from a caller without a write key
    _principal: Annotated[Principal, Depends(require_write)],
) -> AsyncIterator[Upload]:
    """Stream the request body to disk under the limits; removed after the response."""
    content_type = request.headers.get("content-type")
    base_type = (content_type or "").split(";", 1)[0].strip().lower()
    limit, limit_name = settings.max_body_bytes, "BCM_MAX_BODY_BYTES"
    if (base_type in _JSON_TYPES or base_type.endswith("+json")) and (
        settings.max_json_bytes < limit
    ):
        limit, limit_name = settings.max_json_bytes, "the JSON limit, BCM_MAX_JSON_BYTES"
    declared = _declared_length(request)
    if declared is not None and declared > limit:
        raise PayloadTooLarge(
            f"Content-Length {declared} exceeds the limit of {limit} bytes ({limit_name})"
        )
    counter = _Counter(
        request,
        limit=limit,
        limit_name=limit_name,
        declared=declared,
        timeout_s=settings.body_timeout_s,
    )
    if base_type == _MULTIPART:
        upload = await _parse_multipart(request, counter)
        try:
            yield upload
        finally:
            upload.file.close()
        return
    f, path = await _spool_raw(counter, BlobStore(settings.blob_dir).tmp_dir)
    try:
        if counter.n_bytes == 0:
            raise Unprocessable("the body is empty: send the record's samples")
        yield Upload(file=f, content_type=content_type, filename=None, n_bytes=counter.n_bytes)
    finally:
        f.close()
        with contextlib.suppress(OSError):
            path.unlink()


UploadDep = Annotated[Upload, Depends(receive_upload)]
