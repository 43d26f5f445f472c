"""``bearing-cm evaluate DIR``: score a labelled dataset directory (see docs/contracts.md).

Exit status: 0 when every manifest row was scored, 1 when some rows or records could
not be (they are listed on stderr and in the JSON's ``errors``), 2 when the dataset
cannot be read at all or a ``--group-by`` column is not in its manifest.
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
            group_by=[column for columns in args.group_by for column in columns],
            signature_dir=args.signatures,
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
            "accuracy_race_healthy, the false-alarm rate or the size figures; "
            "a call on it is a wrong call in the calibration figures",
            file=sys.stderr,
        )


def _describe(error: dict[str, Any]) -> str:
    where = f"manifest.csv line {error.get('row')}" if error.get("row") else "record"
    if error.get("file"):
        where += f" ({error['file']})"
    return f"{where}: {error.get('error')}"


def _print_summary(summary: dict[str, Any]) -> None:
    print(f"records scored: {summary['n_records']}  (errors: {summary['n_errors']})")
    _print_figures(summary)
    for column, groups in summary["groups"].items():
        print(f"by {column}:")
        for value, figures in groups.items():
            print(f"  {column} = {value}  ({figures['n_records']} records)")
            _print_figures(figures, indent="    ")
    print(f"elapsed: {summary['elapsed_s']:.1f} s")


def _print_figures(figures: dict[str, Any], *, indent: str = "") -> None:
    """The figures of the whole run or of one group, as lines of text."""

    def fmt(value: Any) -> str:
        return "-" if value is None else f"{value:.3f}" if isinstance(value, float) else str(value)

    def say(text: str) -> None:
        print(indent + text)

    say(f"accuracy (healthy/outer/inner): {fmt(figures['accuracy_race_healthy'])}")
    say(f"false-alarm rate: {fmt(figures['false_alarm_rate'])}")
    say("recall: " + ", ".join(f"{k} {fmt(v)}" for k, v in figures["recall"].items()))
    for name, label in (("size", "size"), ("size_min_1mm", "size (true >= 1 mm)")):
        size = figures[name]
        say(
            f"{label}: n {size['n']}, MAE {fmt(size['mae_mm'])} mm, "
            f"Spearman {fmt(size['spearman'])}, 80% coverage {fmt(size['coverage_80'])}; "
            f"with the bounds: {size['n_sized']} sized, coverage {fmt(size['coverage_80_all'])}, "
            f"{size['n_below_resolution']} below resolution, "
            f"{size['n_point_unresolved']} point estimates below resolution"
        )
    cal = figures["calibration"]
    say(
        f"calls: {cal['n_calls']}, no_call: {cal['no_call']} (rate {fmt(cal['no_call_rate'])}); "
        f"ECE {fmt(cal['ece'])}, Brier {fmt(cal['brier'])}"
    )
    say(
        f"at confidence >= {cal['confident_threshold']}: {cal['n_confident']} calls, "
        f"{cal['confident_wrong']} wrong (share of calls {fmt(cal['confident_wrong_share'])}), "
        f"right {fmt(cal['confident_accuracy'])}"
    )
    ball = figures["ball"]
    if ball["n"]:
        misses = ", ".join(f"{k} {v}" for k, v in ball["misses"].items() if v) or "none"
        say(
            f"ball: {ball['n']} records, recall {fmt(ball['recall'])}, misses called: {misses}; "
            f"called a race fault at >= {cal['confident_threshold']}: "
            f"{ball['confident_race_calls']}"
        )
    quality = figures["quality"]
    if quality["n_checked"]:
        flags = ", ".join(f"{k} {v}" for k, v in quality["flags"].items()) or "none"
        say(f"quality: {quality['n_failed']} of {quality['n_checked']} failed; flags: {flags}")
    say("confusion (rows: label, columns: predicted):")
    columns = ("healthy", "outer", "inner", "ball", "no_call")
    say("  " + "".join(f"{c:>9}" for c in ("", *columns)))
    for label, row in figures["confusion"].items():
        say("  " + f"{label:>9}" + "".join(f"{row.get(c, 0):>9}" for c in columns))


def register(subparsers: Any) -> None:
    """Add ``evaluate`` to the ``bearing-cm`` parser."""
    parser = subparsers.add_parser(
        "evaluate",
        help="score a labelled dataset directory (manifest.csv + records)",
        description=(
            "Diagnose every record of DIR/manifest.csv and compare with its label: in a "
            "local process pool of one process per core (default; --workers 1: in this "
            "process), a Dask cluster or a running server."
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
        help="local processes, default one per core (with --dask local: the LocalCluster's "
        "workers)",
    )
    parser.add_argument("--api-key", metavar="KEY", help="API key (write role) for --server")
    parser.add_argument(
        "--signatures",
        metavar="DIR",
        help="keep the simulated signature libraries in DIR for later runs "
        "(default: simulated afresh each run)",
    )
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
    parser.add_argument(
        "--group-by",
        type=_column_list,
        action="append",
        default=[],
        metavar="COLUMN",
        help="every figure also per value of this manifest column (repeat, or a,b,c)",
    )
    parser.set_defaults(func=_evaluate)


def _column_list(text: str) -> list[str]:
    columns = [c.strip() for c in text.split(",")]
    if not all(columns):
        raise argparse.ArgumentTypeError(f"empty column name in {text!r}")
    return columns


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value
