"""``/v1/keys``: an organization's admin lists, creates and revokes its API keys."""

from __future__ import annotations

import uuid

from fastapi import APIRouter, Response, status

from service.auth import service
from service.auth.deps import AdminPrincipal
from service.auth.schemas import KeyCreate, KeyCreated, KeyList, KeyRead
from service.deps import SessionDep
from service.errors import NotFound
from service.routing import TransactionRoute

router = APIRouter(prefix="/keys", tags=["keys"], route_class=TransactionRoute)


@router.get("", response_model=KeyList, summary="List the organization's API keys")
def list_keys(principal: AdminPrincipal, session: SessionDep) -> KeyList:
    """Every key of the caller's organization, revoked ones included (admin keys only)."""
    keys = service.list_keys(session, principal.org_id)
    return KeyList(items=[KeyRead.model_validate(k, from_attributes=True) for k in keys])


@router.post(
    "",
    response_model=KeyCreated,
    status_code=status.HTTP_201_CREATED,
    summary="Create an API key",
)
def create_key(payload: KeyCreate, principal: AdminPrincipal, session: SessionDep) -> KeyCreated:
    """A new key of the caller's organization; the answer is the only copy of the key."""
    created = service.create_key_for(
        session, principal.org_id, role=payload.role, name=payload.name
    )
    read = KeyRead.model_validate(created.row, from_attributes=True)
    return KeyCreated(**read.model_dump(), key=created.token)


@router.delete(
    "/{key_id}",
    status_code=status.HTTP_204_NO_CONTENT,
    response_class=Response,
    summary="Revoke an API key",
)
def revoke_key(key_id: uuid.UUID, principal: AdminPrincipal, session: SessionDep) -> Response:
    """Revoke a key: its next request gets 401, on every replica. Revoking again is a no-op."""
    if service.revoke_key(session, str(key_id), org_id=principal.org_id) is None:
        raise NotFound(f"no API key {key_id}")
    return Response(status_code=status.HTTP_204_NO_CONTENT)
