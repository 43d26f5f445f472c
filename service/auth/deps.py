"""Authentication dependencies: every route but ``/health`` takes one of these.

``ReadPrincipal``: any valid key. ``WritePrincipal``: a key with the write (or admin)
role (a read key gets 403). ``AdminPrincipal``: an admin key (any other gets 403). A
missing, malformed, unknown or revoked key gets 401 with
``WWW-Authenticate: Bearer``.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from service.auth.service import Principal, authenticate
from service.deps import SessionDep
from service.errors import Forbidden, Unauthorized

__all__ = [
    "AdminPrincipal",
    "Principal",
    "ReadPrincipal",
    "WritePrincipal",
    "get_principal",
    "require_admin",
    "require_write",
]

_bearer = HTTPBearer(
    auto_error=False,
    scheme_name="ApiKey",
    description="An API key: `Authorization: Bearer bcm_...` (`bearing-cm keys create`).",
)

_REALM = 'Bearer realm="bearing-cm"'


def get_principal(
    session: SessionDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> Principal:
    """The caller of the request, from its bearer key."""
    if credentials is None:
        raise Unauthorized(
            "missing API key: send 'Authorization: Bearer <key>'",
            headers={"WWW-Authenticate": _REALM},
        )
    principal = authenticate(session, credentials.credentials)
    # End the lookup's read transaction here, in this thread: an open one would hold
    # its pooled connection while the request waits for a thread to run its route
    # (service.routing).
    session.commit()
    if principal is None:
        raise Unauthorized(
            "invalid API key (unknown, malformed or revoked)",
            headers={"WWW-Authenticate": f'{_REALM}, error="invalid_token"'},
        )
    return principal


def require_write(principal: Annotated[Principal, Depends(get_principal)]) -> Principal:
    """The caller, who must hold a write key."""
    if not principal.can_write:
        raise Forbidden("this API key is read-only; this request needs a write key")
    return principal


def require_admin(principal: Annotated[Principal, Depends(get_principal)]) -> Principal:
    """The caller, who must hold an admin key of its organization."""
    if not principal.is_admin:
        raise Forbidden(
            f"this API key has the {principal.role} role; managing keys needs an admin key"
        )
    return principal


ReadPrincipal = Annotated[Principal, Depends(get_principal)]
WritePrincipal = Annotated[Principal, Depends(require_write)]
AdminPrincipal = Annotated[Principal, Depends(require_admin)]
