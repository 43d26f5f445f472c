"""``bearing-cm keys create --org NAME [--role read|write]``: print a new API key once."""

from __future__ import annotations

import argparse
from typing import Any


def _create(args: argparse.Namespace) -> int:
    from service.auth.service import create_key
    from service.config import get_settings
    from service.db import make_engine, migrate, session_scope

    url = get_settings().database_url
    migrate(url)
    engine = make_engine(url)
    try:
        with session_scope(engine) as session:
            created = create_key(session, organization=args.org, role=args.role, name=args.name)
    finally:
        engine.dispose()
    # stdout only, never a logger: the key exists nowhere else
    print(f"organization: {created.organization_name} ({created.organization_id})")
    print(f"role: {created.role}")
    print(f"api key (shown once): {created.token}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``keys create`` to the ``bearing-cm`` parser."""
    keys = subparsers.add_parser("keys", help="manage API keys")
    keys_sub = keys.add_subparsers(dest="keys_command", required=True)
    create = keys_sub.add_parser(
        "create", help="create an API key (and its organization when new); prints it once"
    )
    create.add_argument("--org", required=True, help="organization name")
    create.add_argument("--role", choices=("read", "write"), default="write")
    create.add_argument("--name", default=None, help="a label for the key")
    create.set_defaults(func=_create)
