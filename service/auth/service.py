"""Organizations and API keys: create, authenticate, bootstrap the first run."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Literal

from sqlalchemy import Engine
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.auth import repository
from service.auth.tokens import generate_token, token_matches, token_prefix
from service.db import session_scope
from service.orm.organizations import ApiKey, Organization

# admin: write, and manage the organization's keys (list, create, revoke)
Role = Literal["read", "write", "admin"]
ROLES: tuple[Role, ...] = ("read", "write", "admin")
DEFAULT_ORGANIZATION = "default"


@dataclass(frozen=True)
class Principal:
    """Who is calling: the organization, the key's role and the key's id."""

    org_id: uuid.UUID
    role: Role
    key_id: uuid.UUID

    @property
    def can_write(self) -> bool:
        return self.role in ("write", "admin")

    @property
    def is_admin(self) -> bool:
        return self.role == "admin"


@dataclass(frozen=True)
class CreatedKey:
    """A key just created; ``token`` exists nowhere else and is shown once."""

    token: str
    row: ApiKey
    organization_name: str

    @property
    def organization_id(self) -> uuid.UUID:
        return self.row.organization_id

    @property
    def role(self) -> Role:
        return self.row.role  # type: ignore[return-value]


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
    return _add_key(session, get_or_create_organization(session, organization), role, name)


def create_key_for(
    session: Session, org_id: uuid.UUID, *, role: Role, name: str | None
) -> CreatedKey:
    """Create a key of ``role`` for the existing organization ``org_id``."""
    org = session.get(Organization, org_id)
    if org is None:
        raise LookupError(f"no organization {org_id}")
    return _add_key(session, org, role, name)


def _add_key(session: Session, org: Organization, role: Role, name: str | None) -> CreatedKey:
    new = generate_token()
    key = ApiKey(
        organization_id=org.id, prefix=new.prefix, key_sha256=new.sha256, role=role, name=name
    )
    session.add(key)
    session.flush()
    return CreatedKey(token=new.token, row=key, organization_name=org.name)


def authenticate(session: Session, token: str) -> Principal | None:
    """The principal of a presented token, or None when it is unknown or revoked."""
    prefix = token_prefix(token)
    if prefix is None:
        return None
    key = repository.get_active_key_by_prefix(session, prefix)
    if key is None or not token_matches(token, key.key_sha256):
        return None
    role: Role = key.role if key.role in ROLES else "read"  # type: ignore[assignment]
    return Principal(org_id=key.organization_id, role=role, key_id=key.id)


def list_keys(session: Session, org_id: uuid.UUID | None = None) -> list[ApiKey]:
    """The keys of an organization (every organization's when None), revoked ones too."""
    return repository.list_keys(session, org_id)


def revoke_key(session: Session, ref: str, *, org_id: uuid.UUID | None = None) -> ApiKey | None:
    """Revoke the key whose id or prefix is ``ref``; None when there is no such key.

    A revoked key gets 401 on its next request in every process: each request looks
    its key up in the database, nothing caches it. Revoking twice keeps the first time.
    """
    key = repository.find_key(session, ref, org_id)
    if key is not None and key.revoked_at is None:
        key.revoked_at = datetime.now(UTC)
        session.flush()
    return key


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
