"""``bearing-cm simulate``: run the Hertzian bearing simulator on one case.

Prints a summary (``--json``: the ``summarize_simulation`` figures plus ``elapsed_s``) and,
with ``--out``, writes an npz that ``bearing-cm diagnose`` reads: ``signal`` (acceleration
along the load, m/s^2), ``fs`` (Hz), ``rpm``, ``load_n``, and ``x``/``y`` (acceleration
along and across the load).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from service.commands._common import bearing_geometry, fail, finite_float, positive_float
from service.files import replacing

_COMMAND = "simulate"
# The signature library's defect depth (model.diagnosis.signatures.DEFECT_DEPTH_M): deep
# enough that the finite-ball correction, not the depth, sets the dip for L <= 2 mm.
DEFAULT_DEPTH_MM = 0.3
DEFAULT_DURATION_S = 1.0
DEFAULT_FS_HZ = 20_000.0


def _defect(args: argparse.Namespace) -> Any:
    from model.bearing import Defect

    if args.defect == "none":
        return None
    if args.size_mm is None:
        raise ValueError(f"--size-mm is required with --defect {args.defect}")
    return Defect(
        race=args.defect,
        length_m=args.size_mm * 1e-3,
        depth_m=args.depth_mm * 1e-3,
        position_rad=math.radians(args.position_deg),
    )


def _write_npz(path: Path, result: Any, rpm: float) -> None:
    """Write atomically: a reader never sees half a file."""
    arrays = {
        "signal": result.acceleration_x,
        "fs": np.float64(result.fs_hz),
        "rpm": np.float64(rpm),
        "load_n": np.float64(result.case.load_n),
        "x": result.acceleration_x,
        "y": result.acceleration_y,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, binary=True) as f:
        np.savez(f, **arrays)


def _human(summary: dict[str, Any]) -> str:
    ff = summary["fault_frequencies_hz"]
    defect = summary["defect"]
    what = "healthy bearing" if defect is None else (
        f"{defect['race']}{'' if defect['race'] == 'ball' else '-race'} defect "
        f"{defect['length_m'] * 1e3:g} mm long, "
        f"{defect['depth_m'] * 1e3:g} mm deep at {math.degrees(defect['position_rad']):g} deg"
    )  # fmt: skip
    lines = [
        f"{summary['bearing']}: {what}",
        f"  {summary['shaft_speed_hz'] * 60:g} rpm, {summary['load_n']:g} N; "
        f"{summary['n_samples']} samples at {summary['fs_hz']:g} Hz "
        f"({summary['duration_s']:g} s) in {summary['elapsed_s']:.2f} s",
        "  fault frequencies: "
        + ", ".join(f"{k.upper()} {ff[k]:.2f} Hz" for k in ("ftf", "bpfo", "bpfi", "bsf")),
        f"  rms acceleration along the load: {summary['rms_acceleration_m_s2']:.4g} m/s^2",
        "  strongest spectral lines: " + _lines(summary["spectral_lines"]),
        "  strongest envelope lines: " + _lines(summary["envelope_lines"]),
    ]
    if summary.get("out"):
        lines.append(f"  written to {summary['out']}")
    return "\n".join(lines)


def _lines(lines: list[dict[str, float]]) -> str:
    return ", ".join(f"{line['frequency_hz']:.1f} Hz ({line['amplitude']:.3g})" for line in lines)


def _run(args: argparse.Namespace) -> int:
    from model.bearing import SimulationCase, simulate_response
    from model.bearing.simulate import summarize_simulation
    from model.errors import ParameterError

    out = Path(args.out) if args.out else None
    if out is not None and out.suffix.lower() != ".npz":
        return fail(_COMMAND, f"--out must name an .npz file, got {args.out!r}")
    try:
        case = SimulationCase(
            shaft_speed_hz=args.rpm / 60.0, load_n=args.load_n, defect=_defect(args)
        )
        started = time.perf_counter()
        result = simulate_response(args.bearing, case, duration_s=args.duration_s, fs_hz=args.fs_hz)
        elapsed = time.perf_counter() - started
        summary = summarize_simulation(result, args.bearing)
    except (ParameterError, ValueError) as exc:
        return fail(_COMMAND, str(exc))
    summary["elapsed_s"] = elapsed
    if out is not None:
        try:
            _write_npz(out, result, args.rpm)
        except OSError as exc:
            return fail(_COMMAND, f"cannot write {out}: {exc}")
        summary["out"] = str(out)
    print(json.dumps(summary, indent=2) if args.json else _human(summary))
    return 0


def register(subparsers: Any) -> None:
    """Add ``simulate`` to the ``bearing-cm`` parser."""
    parser = subparsers.add_parser(
        _COMMAND,
        help="simulate a bearing's vibration (Patil 2010 Hertzian model)",
        description="Simulate one bearing case with the Hertzian 2-DOF model of Patil et al. "
        "(2010); print a summary and optionally write the record as an npz.",
    )
    parser.add_argument(
        "--bearing", required=True, type=bearing_geometry, metavar="NAME",
        help="catalogue bearing (case and spaces ignored; a unique prefix will do)",
    )  # fmt: skip
    parser.add_argument("--rpm", required=True, type=positive_float, help="shaft speed, rev/min")
    parser.add_argument("--load-n", required=True, type=positive_float, help="radial load, N")
    parser.add_argument("--defect", required=True, choices=("outer", "inner", "ball", "none"))
    parser.add_argument("--size-mm", type=positive_float, help="defect length along the race, mm")
    parser.add_argument(
        "--position-deg", type=finite_float, default=0.0,
        help="defect angle at t = 0, deg; 0 = under the load (default 0)",
    )  # fmt: skip
    parser.add_argument(
        "--depth-mm", type=positive_float, default=DEFAULT_DEPTH_MM,
        help=f"defect depth, mm (default {DEFAULT_DEPTH_MM})",
    )  # fmt: skip
    parser.add_argument(
        "--duration-s", type=positive_float, default=DEFAULT_DURATION_S,
        help=f"record length after the transient, s (default {DEFAULT_DURATION_S:g})",
    )  # fmt: skip
    parser.add_argument(
        "--fs-hz", type=positive_float, default=DEFAULT_FS_HZ,
        help=f"output sampling rate, Hz (default {DEFAULT_FS_HZ:g})",
    )  # fmt: skip
    parser.add_argument("--out", metavar="FILE.npz", help="write the record to this npz file")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(func=_run)
