"""``bearing-cm calibrate``: fit the confidence model on the simulated bank.

Diagnoses every record of ``model.diagnosis.calibration.make_bank(seed, n)`` (in
``--workers`` processes), fits the logistic confidence model of each kind of
verdict to whether it was right, and prints the coefficients to paste into
``model/diagnosis/calibration.py`` with the bank's reliability figures (``--json``:
as JSON). No real record takes part.

The bank's own figures are in-sample: the coefficients were fitted to those very
verdicts. ``--holdout-seed`` also diagnoses a second bank of the same size drawn from
another seed and gives the fitted model's figures on it (ECE, Brier score, log loss,
wrong calls at >= 0.9), which is what a change of the bank or of the features should be
judged on. ``--rows`` and ``--holdout-rows`` refit and score on diagnoses that
``--save-rows`` kept, so a change of the features alone needs no bank run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

_COMMAND = "calibrate"


def register(sub: Any) -> None:
    p = sub.add_parser(_COMMAND, help="fit the confidence model on the simulated bank")
    p.add_argument("--seed", type=int, default=None, help="bank seed (default BANK_SEED)")
    p.add_argument("--n", type=int, default=None, help="bank size (default BANK_SIZE)")
    p.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--save-rows", metavar="FILE.json", help="also write each bank record's diagnosis"
    )
    p.add_argument(
        "--rows", metavar="FILE.json", help="fit on the diagnoses --save-rows wrote (no run)"
    )
    p.add_argument(
        "--holdout-seed",
        type=int,
        default=None,
        help="also score the fitted model on a second bank of this seed (out of sample)",
    )
    p.add_argument(
        "--holdout-rows",
        metavar="FILE.json",
        help="score the fitted model on a second bank's saved diagnoses (no run)",
    )
    p.set_defaults(func=_run)


def _diagnose_one(index_seed_n: tuple[int, int, int]) -> dict[str, Any]:
    from model.diagnosis import diagnose
    from model.diagnosis.calibration import bank_record

    index, seed, _n = index_seed_n
    record = bank_record(seed, index)
    d = diagnose(
        record.samples,
        fs_hz=record.fs_hz,
        geometry=record.geometry,
        shaft_speed_hz=record.rpm / 60.0,
        model_matching=False,
    )
    return {
        "label": record.label,
        "case": record.case,
        "snr_db": record.snr_db,
        "rpm_error": record.rpm / record.true_rpm - 1.0,
        "verdict": d.verdict,
        "significance": {k: v for k, v in d.significance.items() if k not in d.weak},
        "decoy_p": _decoy_p(d),
        "speed_refined": d.speed_refined,
        "n_revolutions": len(record.samples) / record.fs_hz * d.shaft_speed_hz,
        "confidence": d.confidence,
        "quality": list(d.quality.flags),
    }


def _decoy_p(d: Any) -> float:
    """The decoy p-value of the verdict's family (1 when none was computed)."""
    return float(d.decoy_p.get(d.verdict, 1.0))


def run_bank(seed: int, n: int, workers: int) -> list[dict[str, Any]]:
    """Every bank record's diagnosis, in bank order."""
    jobs = [(i, seed, n) for i in range(n)]
    if workers <= 1:
        return [_diagnose_one(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_diagnose_one, jobs, chunksize=4))


def _selected(rows: list[dict[str, Any]], kind: str) -> list[dict[str, Any]]:
    """The rows whose verdict is of ``kind`` ("fault" or "healthy")."""
    from model.diagnosis.calibration import FAULT_LABELS

    return [
        r
        for r in rows
        if (r["verdict"] in FAULT_LABELS if kind == "fault" else r["verdict"] == "healthy")
    ]


def _design(rows: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """The calibration features of ``rows`` and whether each verdict was right."""
    from model.diagnosis.calibration import features

    x = np.array(
        [
            features(
                r["verdict"],
                r["significance"],
                speed_refined=r["speed_refined"],
                n_revolutions=r["n_revolutions"],
                decoy_p=r["decoy_p"],
            )
            for r in rows
        ]
    )
    return x, np.array([r["verdict"] == r["label"] for r in rows])


def reliability(x: np.ndarray, right: np.ndarray, coefficients: np.ndarray) -> dict[str, Any]:
    """How the logistic model of ``coefficients`` does on verdicts ``x`` (right or not)."""
    p = 1.0 / (1.0 + np.exp(-(x @ coefficients)))
    q = np.clip(p, 1e-12, 1.0 - 1e-12)
    return {
        "n": int(right.size),
        "right": int(right.sum()),
        "ece": _ece(p, right),
        "brier": round(float(np.mean((p - right) ** 2)), 4),
        "log_loss": round(float(-np.mean(np.where(right, np.log(q), np.log1p(-q)))), 4),
        "wrong_at_0_9": int(((p >= 0.9) & ~right).sum()),
        "calls_at_0_9": int((p >= 0.9).sum()),
    }


def fit(rows: list[dict[str, Any]], holdout: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Coefficients per kind of verdict and the bank's reliability under them; with
    ``holdout`` (another bank's diagnoses) the same figures out of sample."""
    from model.diagnosis.calibration import fit_calibration

    out: dict[str, Any] = {}
    held: dict[str, Any] = {}
    for kind in ("fault", "healthy"):
        sel = _selected(rows, kind)
        if not sel:
            out[kind] = held[kind] = None
            continue
        x, y = _design(sel)
        w = fit_calibration(x, y)
        out[kind] = {"coefficients": [round(float(v), 4) for v in w], **reliability(x, y, w)}
        if holdout is not None:
            other = _selected(holdout, kind)
            held[kind] = reliability(*_design(other), w) if other else None
    out["no_call"] = sum(r["verdict"] == "no_call" for r in rows)
    out["n_records"] = len(rows)
    if holdout is not None:
        out["holdout"] = {**held, "n_records": len(holdout)}
    return out


def _ece(p: np.ndarray, y: np.ndarray, bins: int = 10) -> float:
    idx = np.minimum((p * bins).astype(int), bins - 1)
    total = 0.0
    for b in range(bins):
        m = idx == b
        if m.any():
            total += m.sum() * abs(float(p[m].mean()) - float(y[m].mean()))
    return round(total / max(len(p), 1), 4)


def _run(args: argparse.Namespace) -> int:
    from model.diagnosis.calibration import BANK_SEED, BANK_SIZE

    seed = BANK_SEED if args.seed is None else args.seed
    n = BANK_SIZE if args.n is None else args.n
    if n < 1 or args.workers < 1:
        print("bearing-cm calibrate: --n and --workers must be >= 1", file=sys.stderr)
        return 2
    if args.holdout_seed == seed:
        print(
            "bearing-cm calibrate: --holdout-seed must differ from the bank seed", file=sys.stderr
        )
        return 2
    if args.holdout_rows and args.holdout_seed is not None:
        print(
            "bearing-cm calibrate: give --holdout-seed or --holdout-rows, not both",
            file=sys.stderr,
        )
        return 2
    rows = _load(args.rows) if args.rows else run_bank(seed, n, args.workers)
    if args.save_rows:
        with open(args.save_rows, "w", encoding="utf-8") as f:
            json.dump(rows, f)
    if args.holdout_rows:
        holdout = _load(args.holdout_rows)
    elif args.holdout_seed is not None:
        holdout = run_bank(args.holdout_seed, n, args.workers)
    else:
        holdout = None
    result = {"seed": seed, **fit(rows, holdout)}
    if holdout is not None:
        result["holdout"]["seed"] = args.holdout_seed
        if args.holdout_rows:
            result["holdout"]["rows"] = args.holdout_rows
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for kind in ("fault", "healthy"):
            r = result[kind]
            if r is None:
                print(f"{kind}: no verdicts")
                continue
            print(f"{kind}: {_figures(r)}")
            print(f"  coefficients = {tuple(r['coefficients'])}")
        print(f"no_call: {result['no_call']} of {result['n_records']}")
        held = result.get("holdout")
        if held is not None:
            source = held.get("rows") or f"seed {held['seed']}"
            print(f"held-out bank ({source}, {held['n_records']} records):")
            for kind in ("fault", "healthy"):
                print(
                    f"  {kind}: " + ("no verdicts" if held[kind] is None else _figures(held[kind]))
                )
    return (
        0
        if all(
            math.isfinite(c)
            for k in ("fault", "healthy")
            if result[k]
            for c in result[k]["coefficients"]
        )
        else 1
    )


def _load(path: str) -> list[dict[str, Any]]:
    """Bank diagnoses that ``--save-rows`` wrote."""
    with open(path, encoding="utf-8") as f:
        rows: list[dict[str, Any]] = json.load(f)
    return rows


def _figures(r: dict[str, Any]) -> str:
    """One line of reliability figures."""
    return (
        f"n={r['n']} right={r['right']} ece={r['ece']} brier={r['brier']} "
        f"log_loss={r['log_loss']} wrong>=0.9={r['wrong_at_0_9']}/{r['calls_at_0_9']}"
    )
