"""Run the simulator for a request, within the server's bounds on its cost."""

from __future__ import annotations

import io
import math
import uuid
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from model.bearing import (
    BearingGeometry,
    Defect,
    SimulationCase,
    simulate_response,
    summarize_simulation,
)
from model.bearing.simulate import PATIL_STEP_DEG
from model.errors import ModelError, ParameterError
from service.bearings.service import resolve_bearing
from service.config import Settings
from service.diagnoses.queue import DiagnosisQueue
from service.errors import Unprocessable
from service.ingest import ingest_record
from service.records.schemas import RecordMetadata
from service.records.upload import Upload
from service.simulations.schemas import SimulationRead, SimulationRequest
from service.workers import WorkerPool, run_isolated

# The simulator's default start-up transient is at most this long (see simulate_batch).
_MAX_TRANSIENT_S = 1.0


def run_simulation(
    session: Session,
    org_id: uuid.UUID,
    request: SimulationRequest,
    *,
    settings: Settings,
    pool: WorkerPool | None,
    queue: DiagnosisQueue | None = None,
) -> SimulationRead:
    """Simulate the case of ``request`` (in a process forked from a worker of ``pool``);
    with ``store``, keep it as a record and diagnose it."""
    _check_bounds(request, settings)
    geometry = resolve_bearing(session, org_id, request.bearing).geometry
    try:
        acceleration, fs_hz, summary = run_isolated(
            pool,
            simulate_case,
            geometry,
            rpm=request.rpm,
            load_n=request.load_n,
            defect=request.defect,
            size_mm=request.size_mm,
            depth_mm=request.depth_mm,
            position_deg=request.position_deg,
            duration_s=request.duration_s,
            fs_hz=request.fs_hz,
        )
    except ParameterError as exc:
        raise Unprocessable(f"invalid simulation: {exc}") from exc
    except ModelError as exc:
        raise Unprocessable(f"the simulation failed: {exc}") from exc
    if not request.store:
        return SimulationRead(summary=summary, record_id=None, measured_at=None, diagnosis=None)
    return _store(
        session,
        org_id,
        request,
        acceleration,
        fs_hz,
        summary,
        settings=settings,
        pool=pool,
        queue=queue,
    )


def simulate_case(
    geometry: BearingGeometry,
    *,
    rpm: float,
    load_n: float,
    defect: str,
    size_mm: float | None,
    depth_mm: float,
    position_deg: float,
    duration_s: float,
    fs_hz: float,
) -> tuple[np.ndarray, float, dict[str, Any]]:
    """One case simulated and summarised: the acceleration along the load (float64,
    m/s^2), its sampling rate and ``summarize_simulation``'s summary.

    With a worker pool this runs in a process of its own (``run_isolated``): numba and
    the simulator's compiled kernel, some 70 MiB, leave with it.
    """
    fault = None
    if defect != "none" and size_mm is not None:
        fault = Defect(
            race=defect,  # type: ignore[arg-type]
            length_m=size_mm * 1e-3,
            depth_m=depth_mm * 1e-3,
            position_rad=math.radians(position_deg),
        )
    case = SimulationCase(shaft_speed_hz=rpm / 60.0, load_n=load_n, defect=fault)
    result = simulate_response(geometry, case, duration_s=duration_s, fs_hz=fs_hz)
    acceleration = np.asarray(result.acceleration_x, dtype=np.float64)
    return acceleration, float(result.fs_hz), summarize_simulation(result, geometry)


def rk4_steps(request: SimulationRequest) -> int:
    """Upper bound of the RK4 steps the simulator takes for ``request`` (its cost)."""
    shaft_hz = request.rpm / 60.0
    step_s = math.radians(PATIL_STEP_DEG) / (2.0 * math.pi * shaft_hz)
    per_sample = max(1, math.ceil((1.0 / request.fs_hz) / step_s))
    n_samples = (request.duration_s + _MAX_TRANSIENT_S) * request.fs_hz
    return int(n_samples * per_sample)


def _check_bounds(request: SimulationRequest, settings: Settings) -> None:
    if request.duration_s > settings.max_simulation_s:
        raise Unprocessable(
            f"duration_s must be at most {settings.max_simulation_s} s, got {request.duration_s}"
        )
    if request.fs_hz > settings.max_simulation_fs_hz:
        raise Unprocessable(
            f"fs_hz must be at most {settings.max_simulation_fs_hz} Hz, got {request.fs_hz}"
        )
    steps = rk4_steps(request)
    if steps > settings.max_simulation_steps:
        raise Unprocessable(
            f"this simulation needs about {steps} integration steps, more than the limit "
            f"{settings.max_simulation_steps}: shorten duration_s or lower rpm or fs_hz"
        )


def _store(
    session: Session,
    org_id: uuid.UUID,
    request: SimulationRequest,
    acceleration: np.ndarray,
    fs_hz: float,
    summary: dict[str, Any],
    *,
    settings: Settings,
    pool: WorkerPool | None,
    queue: DiagnosisQueue | None = None,
) -> SimulationRead:
    # the ordinary ingest path: the same checks, durable storage and diagnosis as a POST
    buffer = io.BytesIO()
    np.save(buffer, acceleration, allow_pickle=False)
    n_bytes = buffer.tell()
    buffer.seek(0)
    upload = Upload(
        file=buffer, content_type="application/x-npy", filename="simulation.npy", n_bytes=n_bytes
    )
    metadata = RecordMetadata(
        point_id=request.point_id,
        bearing=None if request.point_id is not None else request.bearing,
        fs_hz=fs_hz,
        rpm=request.rpm,
        load_n=request.load_n,
        measured_at=request.measured_at,
        units="m/s^2",
    )
    ingested = ingest_record(
        session,
        org_id=org_id,
        upload=upload,
        query=metadata,
        idempotency_key=None,
        settings=settings,
        pool=pool,
        queue=queue,
    )
    stored = ingested.record
    return SimulationRead(
        summary=summary,
        record_id=stored.id,
        measured_at=stored.measured_at,
        diagnosis=stored.diagnosis,
    )
