"""``POST /v1/simulations``: a plain ``def`` route, the integration runs in a worker process."""

from __future__ import annotations

from fastapi import APIRouter, status

from service.auth.deps import WritePrincipal
from service.deps import SessionDep, SettingsDep, WorkerPoolDep
from service.diagnoses.queue import QueueDep
from service.routing import TransactionRoute
from service.simulations import service
from service.simulations.schemas import SimulationRead, SimulationRequest

router = APIRouter(tags=["simulations"], route_class=TransactionRoute)


@router.post(
    "/simulations",
    response_model=SimulationRead,
    status_code=status.HTTP_201_CREATED,
    summary="Run the bearing simulator",
)
def create_simulation(
    request: SimulationRequest,
    principal: WritePrincipal,
    session: SessionDep,
    settings: SettingsDep,
    pool: WorkerPoolDep,
    queue: QueueDep,
) -> SimulationRead:
    """Simulate a bearing for a bounded duration; summarise it, optionally store it as a record."""
    return service.run_simulation(
        session, principal.org_id, request, settings=settings, pool=pool, queue=queue
    )
