"""The console's data: the fleet, a point's trend and records, a record with its charts.

Built on the same services as ``/v1`` (records, diagnoses, assets, bearings), scoped to
the session's organization the same way: another organization's record is a 404 here too.
"""

from __future__ import annotations

import math
import uuid
from datetime import datetime
from typing import Any

from sqlalchemy.orm import Session

from service.assets import repository as assets_repository
from service.assets.service import get_point, point_read
from service.bearings.service import list_bearings
from service.config import Settings
from service.diagnoses import repository as diagnoses_repository
from service.diagnoses.repository import DiagnosisFilters
from service.diagnoses.service import list_records, read_diagnosis, with_diagnosis
from service.errors import Unprocessable
from service.records import repository as records_repository
from service.records.service import get_record
from service.spectra.service import fault_basis
from service.storage import BlobStore
from service.ui import plots, repository
from service.ui.plots import Kind, SpectraCache

VERDICTS = ("healthy", "outer", "inner", "ball", "no_call", repository.NO_DIAGNOSIS)
# the most recent diagnoses drawn on a point's trend (a time range shows older ones)
MAX_TREND_POINTS = 2000
# SES shown first: up to this many harmonics of the highest fault frequency, and a half
ENVELOPE_HARMONICS = 5.5


def _quality_flags(diagnosis: dict[str, Any]) -> list[str]:
    """What is known about the record's quality: the diagnosis's ``quality`` flags when it
    reports them, and a speed the diagnosis could not confirm (``speed_unconfirmed``, the
    diagnosis's own flag, for diagnoses stored before it carried it), each once."""
    flags: list[str] = []
    quality = diagnosis.get("quality")
    if isinstance(quality, dict):
        flags += [str(f) for f in quality.get("flags") or []]
    elif isinstance(quality, list):
        flags += [str(f) for f in quality]
    if not diagnosis.get("speed_refined", True):
        flags.append("speed_unconfirmed")
    return list(dict.fromkeys(flags))


def _summary(diagnosis: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": diagnosis["id"],
        "record_id": diagnosis["record_id"],
        "measured_at": diagnosis["measured_at"],
        "verdict": diagnosis["verdict"],
        "confidence": diagnosis["confidence"],
        "size_mm": diagnosis["size_mm"],
        "size_interval_mm": diagnosis["size_interval_mm"],
        "size_below_resolution": diagnosis.get("size_below_resolution"),
        "quality_flags": _quality_flags(diagnosis),
        "indicators": diagnosis.get("indicators"),
    }


def fleet(
    session: Session,
    org_id: uuid.UUID,
    *,
    verdict: str | None,
    asset_id: uuid.UUID | None,
    page: int,
    page_size: int,
) -> dict[str, Any]:
    """One page of the fleet, worst first, with the assets for the filter."""
    rows, total = repository.fleet_page(
        session,
        org_id,
        verdict=verdict,
        asset_id=asset_id,
        offset=(page - 1) * page_size,
        limit=page_size,
    )
    items = []
    for row in rows:
        diagnosis = (
            _summary(read_diagnosis(row.diagnosis).model_dump(mode="json"))
            if row.diagnosis is not None
            else None
        )
        items.append(
            {
                "asset_id": str(row.point.asset_id),
                "asset": row.asset_name,
                "point_id": str(row.point.id),
                "point": row.point.name,
                "bearing": row.point.bearing_name,
                "diagnosis": diagnosis,
            }
        )
    assets = assets_repository.list_assets(session, org_id)
    return {
        "items": items,
        "total": total,
        "page": page,
        "pages": max(1, math.ceil(total / page_size)),
        "assets": [{"id": str(a.id), "name": a.name} for a in assets],
    }


def point_overview(session: Session, org_id: uuid.UUID, point_id: uuid.UUID) -> dict[str, Any]:
    point = get_point(session, org_id, point_id)
    return {
        "point": point_read(point).model_dump(mode="json"),
        "asset": point.asset.name,
    }


def point_trend(
    session: Session,
    org_id: uuid.UUID,
    point_id: uuid.UUID,
    *,
    since: datetime | None,
    until: datetime | None,
) -> dict[str, Any]:
    """The latest diagnosis of each record of the point in the range, oldest first."""
    get_point(session, org_id, point_id)
    filters = DiagnosisFilters(point_id=point_id, since=since, until=until)
    rows = diagnoses_repository.list_diagnoses(
        session, org_id, filters, after=None, limit=MAX_TREND_POINTS + 1, newest_first=True
    )
    truncated = len(rows) > MAX_TREND_POINTS
    items = []
    for row in reversed(rows[:MAX_TREND_POINTS]):
        read = read_diagnosis(row).model_dump(mode="json")
        items.append({**_summary(read), "significance": read.get("significance") or {}})
    return {"items": items, "truncated": truncated, "max_points": MAX_TREND_POINTS}


def point_records(
    session: Session, org_id: uuid.UUID, point_id: uuid.UUID, *, cursor: str | None, limit: int
) -> dict[str, Any]:
    get_point(session, org_id, point_id)
    page = list_records(
        session,
        org_id,
        records_repository.RecordFilters(point_id=point_id),
        cursor=cursor,
        limit=limit,
    )
    return page.model_dump(mode="json")


def record_detail(session: Session, org_id: uuid.UUID, record_id: uuid.UUID) -> dict[str, Any]:
    """The record, its latest diagnosis, its point and the cursors to draw."""
    record = get_record(session, org_id, record_id)
    latest = diagnoses_repository.latest_diagnoses(session, org_id, [record.id]).get(record.id)
    read = with_diagnosis(record, latest)
    body = read.model_dump(mode="json")
    diagnosis = body["diagnosis"]
    faults, speed = fault_basis(session, org_id, record, read.diagnosis)
    if speed is None:  # a diagnosis that could not estimate the speed
        speed = record.rpm / 60.0
    source = "refined" if diagnosis and diagnosis.get("speed_refined") else "nominal"
    point = (
        assets_repository.get_point(session, org_id, record.point_id)
        if record.point_id is not None
        else None
    )
    return {
        "record": body,
        "point": {"id": str(point.id), "name": point.name, "asset": point.asset.name}
        if point is not None
        else None,
        "quality_flags": _quality_flags(diagnosis) if diagnosis else [],
        "shaft_speed_hz": speed,
        "speed_source": source,
        "fault_frequencies_hz": faults,
        "cursors": [c.as_json() for c in plots.fault_cursors(faults, shaft_speed_hz=speed)],
    }


def record_traces(
    session: Session,
    org_id: uuid.UUID,
    record_id: uuid.UUID,
    *,
    settings: Settings,
    cache: SpectraCache,
    kinds: tuple[Kind, ...],
    lo: float | None,
    hi: float | None,
    columns: int,
) -> dict[str, Any]:
    """The charts of a record, reduced to ``columns`` pixel columns: the whole record and
    the default frequency ranges, or ``[lo, hi]`` of one chart (a zoom)."""
    record = get_record(session, org_id, record_id)
    row = diagnoses_repository.latest_for_record(session, org_id, record.id)
    latest = read_diagnosis(row) if row is not None else None
    band = latest.band_hz if latest is not None else None
    samples = plots.load_samples(BlobStore(settings.blob_dir).path(record.blob_key))
    out: dict[str, Any] = {"band_hz": list(band) if band else None}
    spectra = None
    if any(k != "waveform" for k in kinds):
        spectra = cache.get((record.id, record.blob_sha256, band), samples, record.fs_hz, band)
    for kind in kinds:
        top = hi
        if kind == "waveform":
            series, step = samples, 1.0 / record.fs_hz
        elif kind == "spectrum":
            assert spectra is not None
            series, step = spectra.amplitude, spectra.amplitude_step_hz
        elif spectra is not None and spectra.envelope is not None:
            series, step = spectra.envelope, spectra.envelope_step_hz
            if lo is None and hi is None and latest is not None:
                top = _envelope_top_hz(latest.fault_frequencies_hz)
        elif len(kinds) == 1:
            raise Unprocessable(
                "the record has no diagnosis yet, so no demodulation band for its envelope spectrum"
            )
        else:
            out[kind] = None
            continue
        out[kind] = plots.trace(kind, series, step=step, lo=lo, hi=top, columns=columns).as_json()
    return out


def _envelope_top_hz(faults: dict[str, float | None]) -> float | None:
    """Where the first view of the SES ends: past the harmonics of the highest of BPFO,
    BPFI and BSF (FTF is below them all)."""
    highest = max((v for k, v in faults.items() if k != "ftf_hz" and v), default=None)
    return ENVELOPE_HARMONICS * highest if highest else None


def bearing_choices(
    session: Session, org_id: uuid.UUID, query: str, limit: int
) -> list[dict[str, Any]]:
    """Catalogue and organization bearings whose name holds ``query`` (any case)."""
    needle = query.strip().casefold()
    found = [b for b in list_bearings(session, org_id) if needle in b.name.casefold()]
    return [
        {"name": b.name, "builtin": b.builtin, "n_balls": b.n_balls, "source": b.source}
        for b in found[:limit]
    ]


def point_choices(session: Session, org_id: uuid.UUID) -> list[dict[str, Any]]:
    """Every point of the organization, for the upload form."""
    out = []
    for asset in assets_repository.list_assets(session, org_id):
        for p in sorted(asset.points, key=lambda p: p.name):
            out.append(
                {"id": str(p.id), "label": f"{asset.name} / {p.name}", "bearing": p.bearing_name}
            )
    return out
