"""Bearings: look-up by name or id across catalogue and organization, creation, and the
conversion to ``model.bearing.BearingGeometry`` that records and diagnoses use."""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from model.bearing import CATALOGUE, BearingGeometry, fault_orders, get_bearing
from model.errors import ParameterError
from service.bearings import repository
from service.bearings.schemas import BearingCreate, BearingRead, FaultOrders
from service.errors import Conflict, NotFound, Unprocessable
from service.fields import control_character
from service.orm.bearings import Bearing

_MM = 1e-3


@dataclass(frozen=True)
class ResolvedBearing:
    """A bearing a point or record refers to: its name, its row id (None if built-in)
    and its geometry in SI units."""

    name: str
    bearing_id: uuid.UUID | None
    geometry: BearingGeometry


def _catalogue_name(ref: str, *, prefix: bool = True) -> str | None:
    try:
        return get_bearing(ref, prefix=prefix).name
    except ParameterError:
        return None


def _parse_id(ref: str) -> uuid.UUID | None:
    try:
        return uuid.UUID(ref)
    except ValueError:
        return None


def find_bearing(session: Session, org_id: uuid.UUID, ref: str) -> ResolvedBearing | None:
    """The bearing ``ref`` names: an organization bearing's id or name, else a catalogue
    name (exact, then ignoring case)."""
    if control_character(ref) is not None:
        return None  # no name holds one (service.fields), and PostgreSQL cannot compare NUL
    bearing_id = _parse_id(ref)
    row = (
        repository.get_bearing_by_id(session, org_id, bearing_id)
        if bearing_id is not None
        else repository.get_bearing_by_name(session, org_id, ref)
    )
    if row is not None:
        return ResolvedBearing(name=row.name, bearing_id=row.id, geometry=row.geometry)
    name = _catalogue_name(ref)
    if name is None:
        return None
    return ResolvedBearing(name=name, bearing_id=None, geometry=CATALOGUE[name])


def resolve_bearing(session: Session, org_id: uuid.UUID, ref: str) -> ResolvedBearing:
    """Like :func:`find_bearing`, but an unknown bearing is a 422 that lists the choices."""
    found = find_bearing(session, org_id, ref)
    if found is None:
        reason = f"unknown bearing {ref!r}"
        try:
            get_bearing(ref)
        except ParameterError as exc:  # unknown, or the prefix of several names
            reason = str(exc)
        raise Unprocessable(
            f"{reason}: give a catalogue name (a unique prefix will do) or the name or id "
            "of one of your bearings (GET /v1/bearings)"
        )
    return found


def geometry_for(
    session: Session, org_id: uuid.UUID, *, bearing_id: uuid.UUID | None, bearing_name: str
) -> BearingGeometry:
    """The geometry a stored point or record refers to (for the diagnosis)."""
    if bearing_id is not None:
        row = repository.get_bearing_by_id(session, org_id, bearing_id)
        if row is not None:
            return row.geometry
    return get_bearing(bearing_name)


def _catalogue_read(geometry: BearingGeometry) -> BearingRead:
    """A catalogue bearing in the API's units (mm, degrees)."""
    return BearingRead(
        id=None,
        name=geometry.name,
        builtin=True,
        n_balls=geometry.n_balls,
        ball_diameter_mm=geometry.ball_diameter_m / _MM,
        pitch_diameter_mm=geometry.pitch_diameter_m / _MM,
        contact_angle_deg=math.degrees(geometry.contact_angle_rad),
        source=geometry.source,
        fault_orders=FaultOrders.model_validate(fault_orders(geometry)),
        created_at=None,
    )


def read_resolved(session: Session, org_id: uuid.UUID, resolved: ResolvedBearing) -> BearingRead:
    if resolved.bearing_id is None:
        return _catalogue_read(resolved.geometry)
    row = repository.get_bearing_by_id(session, org_id, resolved.bearing_id)
    assert row is not None
    return BearingRead.model_validate(row)


def list_bearings(session: Session, org_id: uuid.UUID) -> list[BearingRead]:
    """The catalogue, then the organization's bearings."""
    builtin = [_catalogue_read(geometry) for _, geometry in sorted(CATALOGUE.items())]
    own = [BearingRead.model_validate(row) for row in repository.list_bearings(session, org_id)]
    return builtin + own


def get_bearing_read(session: Session, org_id: uuid.UUID, ref: str) -> BearingRead:
    found = find_bearing(session, org_id, ref)
    if found is None:
        raise NotFound(f"no bearing {ref!r}")
    return read_resolved(session, org_id, found)


def create_bearing(session: Session, org_id: uuid.UUID, payload: BearingCreate) -> BearingRead:
    """Define an organization bearing; its geometry is checked by the model."""
    name = payload.name.strip()
    if _catalogue_name(name, prefix=False) is not None:
        raise Conflict(f"{name!r} is a built-in catalogue bearing; choose another name")
    if repository.get_bearing_by_name(session, org_id, name) is not None:
        raise Conflict(f"your organization already has a bearing named {name!r}")
    row = Bearing(
        organization_id=org_id,
        name=name,
        n_balls=payload.n_balls,
        ball_diameter_mm=payload.ball_diameter_mm,
        pitch_diameter_mm=payload.pitch_diameter_mm,
        contact_angle_deg=payload.contact_angle_deg,
        source=payload.source,
    )
    try:
        geometry = row.geometry
    except ParameterError as exc:
        raise Unprocessable(f"invalid bearing geometry: {exc}") from exc
    orders = fault_orders(geometry).as_dict()
    if not all(math.isfinite(v) for v in orders.values()):
        raise Unprocessable(f"invalid bearing geometry: its fault orders are not finite ({orders})")
    session.add(row)
    try:
        session.flush()
    except IntegrityError as exc:
        raise Conflict(f"your organization already has a bearing named {name!r}") from exc
    return BearingRead.model_validate(row)
