"""``bearing-cm calibrate``: fit the confidence model on the simulated bank.

Diagnoses every record of ``model.diagnosis.calibration.make_bank(seed, n)`` (in
``--workers`` processes), fits the logistic confidence model of each kind of
verdict to whether it was right, and prints the coefficients to paste into
``model/diagnosis/calibration.py`` with the bank's reliability figures (``--json``:
as JSON). No real record takes part.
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


def fit(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Coefficients per kind of verdict and the bank's reliability under them."""
    from model.diagnosis.calibration import FAULT_LABELS, features, fit_calibration

    out: dict[str, Any] = {}
    for kind in ("fault", "healthy"):
        sel = [
            r
            for r in rows
            if (r["verdict"] in FAULT_LABELS if kind == "fault" else r["verdict"] == "healthy")
        ]
        if not sel:
            out[kind] = None
            continue
        x = np.array(
            [
                features(
                    r["verdict"],
                    r["significance"],
                    speed_refined=r["speed_refined"],
                    n_revolutions=r["n_revolutions"],
                    decoy_p=r["decoy_p"],
                )
                for r in sel
            ]
        )
        y = np.array([r["verdict"] == r["label"] for r in sel])
        w = fit_calibration(x, y)
        p = 1.0 / (1.0 + np.exp(-(x @ w)))
        out[kind] = {
            "coefficients": [round(float(v), 4) for v in w],
            "n": len(sel),
            "right": int(y.sum()),
            "ece": _ece(p, y),
            "wrong_at_0_9": int(((p >= 0.9) & ~y).sum()),
            "calls_at_0_9": int((p >= 0.9).sum()),
        }
    out["no_call"] = sum(r["verdict"] == "no_call" for r in rows)
    out["n_records"] = len(rows)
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
    if args.rows:
        with open(args.rows, encoding="utf-8") as f:
            rows = json.load(f)
    else:
        rows = run_bank(seed, n, args.workers)
    if args.save_rows:
        with open(args.save_rows, "w", encoding="utf-8") as f:
            json.dump(rows, f)
    result = {"seed": seed, **fit(rows)}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for kind in ("fault", "healthy"):
            r = result[kind]
            if r is None:
                print(f"{kind}: no verdicts")
                continue
            print(
                f"{kind}: n={r['n']} right={r['right']} ece={r['ece']} "
                f"wrong>=0.9={r['wrong_at_0_9']}/{r['calls_at_0_9']}"
            )
            print(f"  coefficients = {tuple(r['coefficients'])}")
        print(f"no_call: {result['no_call']} of {result['n_records']}")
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
