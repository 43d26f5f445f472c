"""``bearing-cm keys create|list|revoke``: manage API keys on the service's database.

``create`` prints a new key once; ``list`` shows keys without their secrets; ``revoke``
takes a key's id or prefix, and the key gets 401 on its next request on every replica.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy.orm import Session


@contextmanager
def _session() -> Iterator[Session]:
    from service.config import get_settings
    from service.db import make_engine, migrate, session_scope

    url = get_settings().database_url
    migrate(url)
    engine = make_engine(url)
    try:
        with session_scope(engine) as session:
            yield session
    finally:
        engine.dispose()


def _org_id(session: Session, name: str | None) -> Any:
    from service.auth.repository import get_organization_by_name

    if name is None:
        return None
    org = get_organization_by_name(session, name)
    if org is None:
        raise LookupError(f"no organization {name!r}")
    return org.id


def _create(args: argparse.Namespace) -> int:
    from service.auth.service import create_key

    with _session() as session:
        created = create_key(session, organization=args.org, role=args.role, name=args.name)
    # stdout only, never a logger: the key exists nowhere else
    print(f"organization: {created.organization_name} ({created.organization_id})")
    print(f"role: {created.role}")
    print(f"api key (shown once): {created.token}")
    return 0


def _list(args: argparse.Namespace) -> int:
    from service.auth.repository import organization_names
    from service.auth.service import list_keys

    with _session() as session:
        try:
            keys = list_keys(session, _org_id(session, args.org))
        except LookupError as exc:
            print(f"bearing-cm keys list: {exc}", file=sys.stderr)
            return 1
        names = organization_names(session)
        print("id\tprefix\torganization\trole\tname\tcreated_at\trevoked_at")
        for key in keys:
            revoked = key.revoked_at.isoformat() if key.revoked_at else "-"
            print(
                f"{key.id}\t{key.prefix}\t{names[key.organization_id]}\t{key.role}\t"
                f"{key.name or '-'}\t{key.created_at.isoformat()}\t{revoked}"
            )
    return 0


def _revoke(args: argparse.Namespace) -> int:
    from service.auth.service import revoke_key

    with _session() as session:
        try:
            key = revoke_key(session, args.key, org_id=_org_id(session, args.org))
        except LookupError as exc:
            print(f"bearing-cm keys revoke: {exc}", file=sys.stderr)
            return 1
        if key is None:
            print(f"bearing-cm keys revoke: no API key {args.key!r}", file=sys.stderr)
            return 1
        assert key.revoked_at is not None
        print(f"revoked {key.prefix} ({key.id}) at {key.revoked_at.isoformat()}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``keys create|list|revoke`` to the ``bearing-cm`` parser."""
    keys = subparsers.add_parser("keys", help="manage API keys")
    keys_sub = keys.add_subparsers(dest="keys_command", required=True)
    create = keys_sub.add_parser(
        "create", help="create an API key (and its organization when new); prints it once"
    )
    create.add_argument("--org", required=True, help="organization name")
    create.add_argument(
        "--role",
        choices=("read", "write", "admin"),
        default="write",
        help="read; write (read and write); admin (write, and manage the organization's keys)",
    )
    create.add_argument("--name", default=None, help="a label for the key")
    create.set_defaults(func=_create)
    listing = keys_sub.add_parser("list", help="list API keys (never their secrets)")
    listing.add_argument("--org", default=None, help="only this organization's keys")
    listing.set_defaults(func=_list)
    revoke = keys_sub.add_parser("revoke", help="revoke an API key: 401 from its next request")
    revoke.add_argument("key", help="the key's id or prefix (bcm_<12 hex digits>)")
    revoke.add_argument("--org", default=None, help="only within this organization")
    revoke.set_defaults(func=_revoke)
