"""``bearing-cm evaluate DIR``: score a labelled dataset directory (see docs/contracts.md).

Exit status: 0 when every manifest row was scored, 1 when some rows or records could
not be (they are listed on stderr and in the JSON's ``errors``), 2 when the dataset
cannot be read at all.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _evaluate(args: argparse.Namespace) -> int:
    from service.evaluation import DatasetError, evaluate_dataset, write_report

    if args.server and not args.api_key:
        print("bearing-cm evaluate: --server needs --api-key", file=sys.stderr)
        return 2
    if args.workers and (args.server or (args.dask and args.dask != "local")):
        print("bearing-cm evaluate: --workers goes with no mode or --dask local", file=sys.stderr)
        return 2
    try:
        evaluation = evaluate_dataset(
            args.directory,
            workers=args.workers,
            dask=args.dask,
            server=args.server,
            api_key=args.api_key,
            model_matching=not args.no_model_matching,
            limit=args.limit,
            sample=args.sample,
            seed=args.seed,
            concurrency=args.concurrency,
            progress=True,
        )
    except (DatasetError, ValueError) as exc:
        print(f"bearing-cm evaluate: {exc}", file=sys.stderr)
        return 2
    for error in evaluation.errors:
        print(f"bearing-cm evaluate: {_describe(error)}", file=sys.stderr)
    _warn_of_labels_outside_vocabulary(evaluation)
    if args.report:
        written = write_report(evaluation, Path(args.report))
        print(f"report: {', '.join(str(p) for p in written)}", file=sys.stderr)
    if args.json:
        json.dump(evaluation.to_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        _print_summary(evaluation.summary())
    return 1 if evaluation.errors else 0


def _warn_of_labels_outside_vocabulary(evaluation: Any) -> None:
    from collections import Counter

    from service.evaluation.metrics import LABELS

    counts = Counter(r.label for r in evaluation.records if r.ok and r.label not in LABELS)
    for label, count in counts.items():
        print(
            f"bearing-cm evaluate: warning: label {label!r} ({count} record(s)) is not one of "
            f"{', '.join(LABELS)}: it is in the confusion and recall, not in "
            "accuracy_race_healthy, the false-alarm rate or the size figures",
            file=sys.stderr,
        )


def _describe(error: dict[str, Any]) -> str:
    where = f"manifest.csv line {error.get('row')}" if error.get("row") else "record"
    if error.get("file"):
        where += f" ({error['file']})"
    return f"{where}: {error.get('error')}"


def _print_summary(summary: dict[str, Any]) -> None:
    def fmt(value: Any) -> str:
        return "-" if value is None else f"{value:.3f}" if isinstance(value, float) else str(value)

    print(f"records scored: {summary['n_records']}  (errors: {summary['n_errors']})")
    print(f"accuracy (healthy/outer/inner): {fmt(summary['accuracy_race_healthy'])}")
    print(f"false-alarm rate: {fmt(summary['false_alarm_rate'])}")
    print("recall: " + ", ".join(f"{k} {fmt(v)}" for k, v in summary["recall"].items()))
    size = summary["size"]
    print(
        f"size: n {size['n']}, MAE {fmt(size['mae_mm'])} mm, Spearman {fmt(size['spearman'])}, "
        f"80% coverage {fmt(size['coverage_80'])}"
    )
    print("confusion (rows: label, columns: predicted):")
    columns = ("healthy", "outer", "inner", "ball", "no_call")
    print("  " + "".join(f"{c:>9}" for c in ("", *columns)))
    for label, row in summary["confusion"].items():
        print("  " + f"{label:>9}" + "".join(f"{row.get(c, 0):>9}" for c in columns))
    print(f"elapsed: {summary['elapsed_s']:.1f} s")


def register(subparsers: Any) -> None:
    """Add ``evaluate`` to the ``bearing-cm`` parser."""
    parser = subparsers.add_parser(
        "evaluate",
        help="score a labelled dataset directory (manifest.csv + records)",
        description=(
            "Diagnose every record of DIR/manifest.csv and compare with its label: in this "
            "process (default), a local process pool, a Dask cluster or a running server."
        ),
    )
    parser.add_argument("directory", metavar="DIR", help="dataset directory with manifest.csv")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--server", metavar="URL", help="POST each record to this bearing-cm API")
    where.add_argument(
        "--dask", metavar="ADDRESS", help="Dask scheduler address, or 'local' for a LocalCluster"
    )
    parser.add_argument(
        "--workers",
        type=_positive_int,
        metavar="N",
        help="local processes (with --dask local: the LocalCluster's workers)",
    )
    parser.add_argument("--api-key", metavar="KEY", help="API key (write role) for --server")
    parser.add_argument(
        "--concurrency",
        type=_positive_int,
        default=4,
        metavar="N",
        help="requests in flight with --server (default 4)",
    )
    parser.add_argument(
        "--no-model-matching",
        action="store_true",
        help="ablation: verdicts from spectral evidence only, no simulated signatures",
    )
    parser.add_argument("--json", action="store_true", help="Evaluation JSON on stdout")
    parser.add_argument("--report", metavar="FILE.md", help="Markdown report (+ PNG figures)")
    subset = parser.add_mutually_exclusive_group()
    subset.add_argument("--limit", type=_positive_int, metavar="N", help="first N rows only")
    subset.add_argument(
        "--sample", type=_positive_int, metavar="N",
        help="N records drawn at random, stratified by label (each label keeps its share)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=int, default=0, metavar="S", help="seed of --sample (default 0)"
    )
    parser.set_defaults(func=_evaluate)


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value
