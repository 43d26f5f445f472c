"""Organizations and API keys: create, authenticate, bootstrap the first run."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import Engine
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.auth import repository
from service.auth.tokens import generate_token, token_matches, token_prefix
from service.db import session_scope
from service.orm.organizations import ApiKey, Organization

Role = Literal["read", "write"]
ROLES: tuple[Role, ...] = ("read", "write")
DEFAULT_ORGANIZATION = "default"


@dataclass(frozen=True)
class Principal:
    """Who is calling: the organization, the key's role and the key's id."""

    org_id: uuid.UUID
    role: Role
    key_id: uuid.UUID

    @property
    def can_write(self) -> bool:
        return self.role == "write"


@dataclass(frozen=True)
class CreatedKey:
    """A key just created; ``token`` exists nowhere else and is shown once."""

    token: str
    key_id: uuid.UUID
    organization_id: uuid.UUID
    organization_name: str
    role: Role


def get_or_create_organization(session: Session, name: str) -> Organization:
    """The organization called ``name``, created when missing."""
    organization = repository.get_organization_by_name(session, name)
    if organization is None:
        organization = Organization(name=name)
        session.add(organization)
        session.flush()
    return organization


def create_key(
    session: Session, *, organization: str, role: Role = "write", name: str | None = None
) -> CreatedKey:
    """Create a key of ``role`` for the organization (created when missing)."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}, got {role!r}")
    org = get_or_create_organization(session, organization)
    new = generate_token()
    key = ApiKey(
        organization_id=org.id, prefix=new.prefix, key_sha256=new.sha256, role=role, name=name
    )
    session.add(key)
    session.flush()
    return CreatedKey(
        token=new.token,
        key_id=key.id,
        organization_id=org.id,
        organization_name=org.name,
        role=role,
    )


def authenticate(session: Session, token: str) -> Principal | None:
    """The principal of a presented token, or None when it is unknown or revoked."""
    prefix = token_prefix(token)
    if prefix is None:
        return None
    key = repository.get_active_key_by_prefix(session, prefix)
    if key is None or not token_matches(token, key.key_sha256):
        return None
    role: Role = "write" if key.role == "write" else "read"
    return Principal(org_id=key.organization_id, role=role, key_id=key.id)


def bootstrap(engine: Engine) -> CreatedKey | None:
    """On an empty database, create the default organization and a write key for it.

    Returns the key (to be printed once), or None when an organization already exists
    (another replica may have won the race: the unique name makes that safe).
    """
    try:
        with session_scope(engine) as session:
            if repository.count_organizations(session) > 0:
                return None
            return create_key(
                session, organization=DEFAULT_ORGANIZATION, role="write", name="bootstrap"
            )
    except IntegrityError:
        return None
