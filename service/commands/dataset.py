"""``bearing-cm dataset cwru DIR``: make a directory of CWRU downloads a dataset.

Writes ``DIR/manifest.csv`` for the ``.mat`` files the CWRU Bearing Data Center
publishes (``service.evaluation.cwru``), so that ``bearing-cm evaluate DIR`` scores
them. Exit status: 0 written (files it could not use are listed on stderr), 2 nothing
to write or a manifest already there (``--force`` replaces it).
"""

from __future__ import annotations

import argparse
import collections
import sys
from typing import Any

from service.commands._common import fail


def _cwru(args: argparse.Namespace) -> int:
    from service.evaluation.cwru import CwruError, write_cwru_manifest

    try:
        made = write_cwru_manifest(args.directory, overwrite=args.force)
    except CwruError as exc:
        return fail("dataset cwru", str(exc))
    for name, why in made.skipped:
        print(f"skipped {name}: {why}", file=sys.stderr)
    groups = collections.Counter(row["cwru_group"] for row in made.rows)
    labels = collections.Counter(row["label"] for row in made.rows)
    print(f"wrote {made.path} with {len(made.rows)} records")
    print("  " + ", ".join(f"{group} {n}" for group, n in sorted(groups.items())))
    print("  " + ", ".join(f"{label} {n}" for label, n in sorted(labels.items())))
    print(f"score it with: bearing-cm evaluate {args.directory}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``dataset cwru`` to the ``bearing-cm`` parser."""
    dataset = subparsers.add_parser("dataset", help="make a dataset directory of published data")
    dataset_sub = dataset.add_subparsers(dest="dataset_command", required=True)
    cwru = dataset_sub.add_parser(
        "cwru",
        help="write manifest.csv for CWRU .mat downloads (105.mat, ...)",
        description="Write DIR/manifest.csv for the CWRU Bearing Data Center's .mat files "
        "in DIR, identified by their numbers: label, bearing, sampling rate, channel, "
        "fault size, motor load and outer-race position from the data centre's listing.",
    )
    cwru.add_argument("directory", metavar="DIR", help="the directory of .mat files")
    cwru.add_argument("--force", action="store_true", help="replace an existing manifest.csv")
    cwru.set_defaults(func=_cwru)
