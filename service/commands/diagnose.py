"""``bearing-cm diagnose FILE``: diagnose one record file (any format the API accepts).

The rate comes from the file (npz ``fs``, the WAV header, a CSV time column, ...) or
``--fs-hz``, which must then agree with it; ``--rpm`` is the nominal speed (else the
file's), and wins over the file's with a warning. Prints the Diagnosis JSON
(``--json``) or a short summary.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from service.commands._common import bearing_geometry, fail, finite_float, positive_float

if TYPE_CHECKING:
    from model.bearing import BearingGeometry

_COMMAND = "diagnose"


def _human(result: dict[str, Any], path: Path, fs_hz: float, n_samples: int) -> str:
    verdict = result["verdict"]
    confidence = result["confidence"]
    lines = [
        f"{path.name}: {verdict.replace('_', ' ')}"
        + ("" if confidence is None else f" (confidence {confidence:.2f})"),
        f"  {n_samples} samples at {fs_hz:g} Hz; shaft speed {result['shaft_speed_hz']:.3f} Hz"
        + ("" if result.get("speed_refined", True) else " (nominal, not refined)"),
    ]
    band = result.get("band_hz")
    if band and None not in band:
        lines.append(f"  band {band[0]:.0f}-{band[1]:.0f} Hz")
    ff = result.get("fault_frequencies_hz") or {}
    if ff:
        lines.append(
            "  fault frequencies: "
            + ", ".join(f"{k.removesuffix('_hz').upper()} {v:.2f} Hz" for k, v in ff.items() if v)
        )
    if result.get("size_mm") is not None:
        interval = result.get("size_interval_mm")
        span = "" if not interval else f" (80 % interval {interval[0]:.2f}-{interval[1]:.2f})"
        lines.append(f"  size {result['size_mm']:.2f} mm{span}")
    elif result.get("size_below_resolution"):
        # the bound is the interval's top; the resolution is the least size the record
        # separates, which a defect whose entry shows no event can exceed
        lines.append(
            f"  size not resolved: below {result['size_interval_mm'][1]:.2f} mm (this record "
            f"separates sizes >= {result['size_resolution_mm']:.2f} mm)"
        )
    # the called family's lines first, then the other families that count
    evidence = sorted(result.get("evidence", []), key=lambda e: e["family"] != verdict)
    for line in evidence:
        found = line.get("found_hz")
        snr = line.get("snr_db")
        lines.append(
            f"  {line['family']} x{line['harmonic']}: expected {line['expected_hz']:.2f} Hz"
            + ("" if found is None else f", found {found:.2f} Hz")
            + ("" if snr is None else f", {snr:.1f} dB")
        )
    lines += [f"  note: {note}" for note in result.get("notes", [])]
    return "\n".join(lines)


_BALL_SET = ("balls", "ball_diameter_mm", "pitch_diameter_mm")


def _geometry(args: argparse.Namespace) -> BearingGeometry:
    """The bearing: a ball set given on the command line, a row of --bearings FILE.csv
    (the row named by --bearing, or its only row), or a catalogue name."""
    import math

    from model.bearing import BearingGeometry
    from model.bearing.catalogue import match_name
    from model.errors import ParameterError
    from service.evaluation.dataset import DatasetError, read_bearings

    given = [f"--{name.replace('_', '-')}" for name in _BALL_SET if getattr(args, name) is not None]
    if given or args.contact_angle_deg is not None:
        if args.bearing is not None or args.bearings is not None:
            raise ValueError("give the ball set or --bearing/--bearings, not both")
        missing = [f"--{n.replace('_', '-')}" for n in _BALL_SET if getattr(args, n) is None]
        if missing:
            raise ValueError(f"a ball set needs {', '.join(missing)} too")
        return BearingGeometry(
            name=f"{args.balls} x {args.ball_diameter_mm:g} mm on {args.pitch_diameter_mm:g} mm",
            n_balls=args.balls,
            ball_diameter_m=args.ball_diameter_mm * 1e-3,
            pitch_diameter_m=args.pitch_diameter_mm * 1e-3,
            contact_angle_rad=math.radians(args.contact_angle_deg or 0.0),
            source="command line",
        )
    if args.bearings is not None:
        path = Path(args.bearings)
        if not path.is_file():
            raise ValueError(f"no such file: {path}")
        try:
            rows = read_bearings(path)
        except DatasetError as exc:
            raise ValueError(str(exc)) from exc
        if args.bearing is None:
            if len(rows) != 1:
                raise ValueError(f"{path} has {len(rows)} rows: name one with --bearing")
            return next(iter(rows.values()))
        try:
            return match_name(args.bearing, rows)
        except ParameterError as exc:
            raise ValueError(f"{path}: {exc}") from None
    if args.bearing is None:
        raise ValueError("name the bearing: --bearing NAME, --bearings FILE.csv or --balls ...")
    try:
        return bearing_geometry(args.bearing)
    except argparse.ArgumentTypeError as exc:
        raise ValueError(str(exc)) from None


def _run(args: argparse.Namespace) -> int:
    from model.errors import ParameterError
    from service.readers import ReaderError, decode_samples
    from service.settle import Names, diagnose_settled, settle

    try:
        geometry = _geometry(args)
    except (ParameterError, ValueError) as exc:
        return fail(_COMMAND, str(exc))
    path = Path(args.file)
    if not path.is_file():
        return fail(_COMMAND, f"no such file: {path}")
    try:
        record = decode_samples(path, channel=args.channel, dtype=args.dtype)
        settled = settle(
            fs_hz=args.fs_hz,
            rpm=args.rpm,
            file_fs_hz=record.fs_hz,
            file_rpm=record.rpm,
            geometry=geometry,
            load_n=args.load_n,
            source=f"{record.source_format} file",
            names=Names(fs_hz="--fs-hz", rpm="--rpm"),
        )
        for note in settled.notes:
            print(f"bearing-cm {_COMMAND}: warning: {note}", file=sys.stderr)
        result = diagnose_settled(
            record.samples, settled, model_matching=not args.no_model_matching
        ).to_dict()
    except (ReaderError, ParameterError, ValueError) as exc:
        return fail(_COMMAND, str(exc))
    print(
        json.dumps(result, indent=2)
        if args.json
        else _human(result, path, settled.fs_hz, record.n_samples)
    )
    return 0


def register(subparsers: Any) -> None:
    """Add ``diagnose`` to the ``bearing-cm`` parser."""
    parser = subparsers.add_parser(
        _COMMAND,
        help="diagnose one record file (npz, npy, wav, csv, mat, json, raw)",
        description="Diagnose one accelerometer record: healthy, outer, inner, ball or "
        "no_call, with the evidence and, for a defect, its size.",
    )
    parser.add_argument("file", metavar="FILE", help="the record (format from its extension)")
    parser.add_argument(
        "--bearing", metavar="NAME",
        help="catalogue bearing, or the row of --bearings (case and spaces ignored; a unique "
        "prefix will do)",
    )  # fmt: skip
    parser.add_argument(
        "--bearings", metavar="FILE.csv",
        help="geometries (bearing_model, balls, ball_diameter_mm, pitch_diameter_mm, "
        "contact_angle_deg), as a dataset's bearings.csv",
    )  # fmt: skip
    parser.add_argument("--balls", type=int, metavar="N", help="number of balls (a ball set)")
    parser.add_argument(
        "--ball-diameter-mm", type=positive_float, metavar="D", help="ball diameter, mm"
    )
    parser.add_argument(
        "--pitch-diameter-mm", type=positive_float, metavar="P", help="pitch diameter, mm"
    )
    parser.add_argument(
        "--contact-angle-deg", type=finite_float, metavar="A", help="contact angle, deg (default 0)"
    )
    parser.add_argument(
        "--rpm", type=positive_float, help="nominal shaft speed, rev/min (default: the file's)"
    )
    parser.add_argument(
        "--fs-hz", type=positive_float, help="sampling rate, Hz (default: the file's)"
    )
    parser.add_argument("--load-n", type=positive_float, help="radial load, N (optional)")
    parser.add_argument(
        "--channel",
        help="which series: npz array, WAV channel index, CSV column, MAT variable or DE/FE/BA",
    )
    parser.add_argument(
        "--dtype", choices=("float32", "float64"), help="sample type of a raw file (.bin/.f32)"
    )
    parser.add_argument(
        "--no-model-matching", action="store_true",
        help="evidence only: no simulated signatures (faster; no size estimate)",
    )  # fmt: skip
    parser.add_argument("--json", action="store_true", help="print the Diagnosis JSON")
    parser.set_defaults(func=_run)
