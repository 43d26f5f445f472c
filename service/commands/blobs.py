"""``bearing-cm blobs sweep``: delete sample blobs that no record refers to.

A blob without a row is left behind when the process dies between writing the samples and
committing the row; it is harmless, and this reclaims the space.
"""

from __future__ import annotations

import argparse
from typing import Any


def _sweep(args: argparse.Namespace) -> int:
    from sqlalchemy import select

    from service.config import get_settings
    from service.db import make_engine, session_scope
    from service.orm.records import Record
    from service.storage import BlobStore

    settings = get_settings()
    engine = make_engine(settings.database_url)
    try:
        with session_scope(engine) as session:
            known = set(session.scalars(select(Record.blob_key)))
    finally:
        engine.dispose()
    removed = BlobStore(settings.blob_dir).sweep_orphans(known, older_than_s=args.older_than_s)
    print(f"removed {removed} orphan file(s) from {settings.blob_dir}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``blobs sweep`` to the ``bearing-cm`` parser."""
    blobs = subparsers.add_parser("blobs", help="maintain the sample blob store")
    blobs_sub = blobs.add_subparsers(dest="blobs_command", required=True)
    sweep = blobs_sub.add_parser("sweep", help="delete blobs no record refers to")
    sweep.add_argument(
        "--older-than-s",
        type=float,
        default=3600.0,
        help="only files older than this (a blob being committed right now is young)",
    )
    sweep.set_defaults(func=_sweep)
