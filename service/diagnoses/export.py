"""CSV forms of the diagnosis listing and of a point's trend (``Accept: text/csv``).

One row per item, the same filters and page as the JSON; the next page's cursor is in
the ``Link`` header (``rel="next"``) and in ``BCM-Next-Cursor``. The rows are written to
the response as they are formatted, not built into one string first.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from fastapi import Request
from fastapi.responses import StreamingResponse

from service.diagnoses.schemas import DiagnosisRead, Indicators, TrendPoint

CSV_MEDIA_TYPE = "text/csv"
NEXT_CURSOR_HEADER = "BCM-Next-Cursor"
FAMILIES = ("outer", "inner", "ball")
FREQUENCIES = ("ftf_hz", "bpfo_hz", "bpfi_hz", "bsf_hz")
INDICATORS = tuple(Indicators.model_fields)
# the OpenAPI entry of a route that also answers CSV
CSV_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {"content": {CSV_MEDIA_TYPE: {"schema": {"type": "string"}}}}
}


def wants_csv(accept: str | None) -> bool:
    """Whether the ``Accept`` header asks for CSV before JSON."""
    if not accept:
        return False
    for part in accept.split(","):
        media = part.split(";")[0].strip().lower()
        if media == CSV_MEDIA_TYPE:
            return True
        if media in ("application/json", "application/*", "*/*"):
            return False
    return False


def _pair(value: tuple[float, float] | None) -> list[Any]:
    return [None, None] if value is None else list(value)


def _indicators(value: Indicators | None) -> list[Any]:
    dumped = value.model_dump() if value is not None else {}
    return [dumped.get(name) for name in INDICATORS]


DIAGNOSIS_COLUMNS = (
    "id", "record_id", "point_id", "asset_id", "measured_at", "created_at", "verdict",
    "confidence", "size_mm", "size_interval_low_mm", "size_interval_high_mm",
    "shaft_speed_hz", "band_low_hz", "band_high_hz", *FREQUENCIES, *INDICATORS,
    *(f"significance_{f}" for f in FAMILIES), "notes", "algorithm_version", "bearing",
    "load_n", "rpm", "fs_hz",
)  # fmt: skip


def diagnosis_row(item: DiagnosisRead) -> list[Any]:
    """The CSV row of a diagnosis, in ``DIAGNOSIS_COLUMNS`` order."""
    return [
        item.id, item.record_id, item.point_id, item.asset_id, item.measured_at.isoformat(),
        item.created_at.isoformat(), item.verdict, item.confidence, item.size_mm,
        *_pair(item.size_interval_mm), item.shaft_speed_hz, *_pair(item.band_hz),
        *(item.fault_frequencies_hz.get(name) for name in FREQUENCIES),
        *_indicators(item.indicators), *(item.significance.get(f) for f in FAMILIES),
        " | ".join(item.notes), item.algorithm_version, item.parameters.bearing,
        item.parameters.load_n, item.parameters.rpm, item.parameters.fs_hz,
    ]  # fmt: skip


TREND_COLUMNS = (
    "measured_at", "record_id", "diagnosis_id", "verdict", "confidence", "size_mm",
    "size_interval_low_mm", "size_interval_high_mm", "shaft_speed_hz",
    *(f"significance_{f}" for f in FAMILIES), *(f"peak_snr_db_{f}" for f in FAMILIES),
    *INDICATORS,
)  # fmt: skip


def trend_row(item: TrendPoint) -> list[Any]:
    """The CSV row of a trend point, in ``TREND_COLUMNS`` order."""
    return [
        item.measured_at.isoformat(), item.record_id, item.diagnosis_id, item.verdict,
        item.confidence, item.size_mm, *_pair(item.size_interval_mm), item.shaft_speed_hz,
        *(item.significance.get(f) for f in FAMILIES),
        *(item.peak_snr_db.get(f) for f in FAMILIES), *_indicators(item.indicators),
    ]  # fmt: skip


def _lines(columns: Sequence[str], rows: Iterable[list[Any]]) -> Iterator[str]:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")  # RFC 4180 line ends
    writer.writerow(columns)
    for row in rows:
        writer.writerow(["" if value is None else value for value in row])
        yield buffer.getvalue()
        buffer.seek(0)
        buffer.truncate()
    yield buffer.getvalue()


def csv_response(
    request: Request,
    items: Sequence[Any],
    *,
    columns: Sequence[str],
    row: Callable[[Any], list[Any]],
    next_cursor: str | None,
    filename: str,
) -> StreamingResponse:
    """``items`` as a streamed CSV answer, with the next page's link."""
    headers = {"Content-Disposition": f'attachment; filename="{filename}"'}
    if next_cursor is not None:
        url = request.url.include_query_params(cursor=next_cursor)
        headers["Link"] = f'<{url}>; rel="next"'
        headers[NEXT_CURSOR_HEADER] = next_cursor
    return StreamingResponse(
        _lines(columns, (row(item) for item in items)),
        media_type=f"{CSV_MEDIA_TYPE}; charset=utf-8",
        headers=headers,
    )
