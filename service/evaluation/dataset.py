"""Reading a dataset directory: ``manifest.csv``, optional ``bearings.csv``, the records.

The format is the one of docs/contracts.md. Every manifest row becomes either a ``RecordSpec``
(ready to evaluate) or a ``RowProblem`` that names the row and says what is wrong with it;
one bad row never stops the others. Only a manifest that cannot be read at all (no file,
no header, a required column absent from the header) raises ``DatasetError``.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from model.bearing import BearingGeometry, get_bearing

MANIFEST = "manifest.csv"
BEARINGS = "bearings.csv"

# Columns a manifest header must have: without them no row can be scored.
REQUIRED_COLUMNS = ("file", "label", "bearing_model")
# Columns the evaluation interprets; every other column is carried through untouched.
KNOWN_COLUMNS = (
    *REQUIRED_COLUMNS,
    "rpm",
    "fs",
    "fault_size_mm",
    "load_n",
    "load_hp",
    "or_position",
    "channel",
)
BEARING_COLUMNS = (
    "bearing_model",
    "balls",
    "ball_diameter_mm",
    "pitch_diameter_mm",
    "contact_angle_deg",
)

_MM = 1e-3


class DatasetError(ValueError):
    """The dataset directory cannot be read at all (the message says why)."""


@dataclass(frozen=True)
class RowProblem:
    """A manifest row (1-based line number of the CSV file) that could not be scored."""

    row: int
    file: str
    error: str

    def to_dict(self) -> dict[str, Any]:
        return {"row": self.row, "file": self.file, "error": self.error}

    def __str__(self) -> str:
        where = f"manifest.csv line {self.row}"
        if self.file:
            where += f" ({self.file})"
        return f"{where}: {self.error}"


@dataclass(frozen=True)
class RecordSpec:
    """One manifest row, parsed and checked.

    ``rpm`` and ``fs_hz`` are None when the manifest leaves them to the file.
    ``load_n`` is only ever taken from a ``load_n`` column: see ``load_from_row``.
    """

    row: int
    file: str
    path: Path
    label: str
    bearing_model: str
    geometry: BearingGeometry
    rpm: float | None
    fs_hz: float | None
    fault_size_mm: float | None
    load_n: float | None
    load_hp: float | None
    or_position: str
    columns: Mapping[str, str] = field(default_factory=dict)
    # which series of a multi-series file (None: the reader's default)
    channel: str | None = None

    def describe(self) -> dict[str, Any]:
        """The manifest facts a result carries beside the prediction."""
        return {
            "row": self.row,
            "bearing_model": self.bearing_model,
            "fault_size_mm": self.fault_size_mm,
            "load_n": self.load_n,
            "load_hp": self.load_hp,
            "or_position": self.or_position,
            "channel": self.channel,
            "columns": dict(self.columns),
        }


@dataclass(frozen=True)
class Dataset:
    """A read dataset directory: the records to score and the rows that cannot be.

    ``header`` lists the manifest's columns in file order (what ``--group-by`` accepts).
    """

    root: Path
    records: tuple[RecordSpec, ...]
    problems: tuple[RowProblem, ...]
    geometries: Mapping[str, BearingGeometry]
    header: tuple[str, ...] = ()

    def check_columns(self, columns: Iterable[str]) -> None:
        """Raise ``DatasetError`` naming any of ``columns`` the manifest does not have."""
        unknown = [c for c in columns if c not in self.header]
        if unknown:
            raise DatasetError(
                f"no manifest column {', '.join(repr(c) for c in unknown)}; "
                f"the columns are: {', '.join(self.header)}"
            )


def read_dataset(path: str | Path, *, limit: int | None = None) -> Dataset:
    """Read ``path/manifest.csv`` (and ``path/bearings.csv`` when present).

    Parameters
    ----------
    path
        The dataset directory.
    limit
        Read only the first ``limit`` data rows of the manifest (None: all).

    Raises
    ------
    DatasetError
        No manifest, an empty one, a required column missing from its header, or a
        bearings.csv that cannot be parsed.
    """
    root = Path(path)
    manifest = root / MANIFEST
    if not root.is_dir():
        raise DatasetError(f"dataset directory {str(root)!r} does not exist")
    if not manifest.is_file():
        raise DatasetError(f"{str(manifest)!r} not found: a dataset directory needs a manifest")
    if limit is not None and limit < 0:
        raise DatasetError(f"limit must be >= 0, got {limit}")
    geometries = read_bearings(root / BEARINGS)

    records: list[RecordSpec] = []
    problems: list[RowProblem] = []
    with manifest.open(newline="", encoding="utf-8-sig") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        if not header:
            raise DatasetError(f"{str(manifest)!r} is empty: no header row")
        missing = [name for name in REQUIRED_COLUMNS if name not in header]
        if missing:
            raise DatasetError(
                f"{str(manifest)!r}: header lacks required column(s) {', '.join(missing)} "
                f"(has {', '.join(header)})"
            )
        reader.fieldnames = header
        for index, raw in enumerate(reader):
            if limit is not None and index >= limit:
                break
            # DictReader starts at line 2; a quoted field with newlines shifts this, rarely.
            row = reader.line_num
            try:
                records.append(_parse_row(raw, row=row, root=root, geometries=geometries))
            except _RowError as exc:
                problems.append(
                    RowProblem(row=row, file=(raw.get("file") or "").strip(), error=str(exc))
                )
    return Dataset(
        root=root,
        records=tuple(records),
        problems=tuple(problems),
        geometries=geometries,
        header=tuple(header),
    )


def read_bearings(path: Path) -> dict[str, BearingGeometry]:
    """Geometries of ``bearings.csv`` (empty when the file is absent), in SI.

    A row with the ball set of the built-in catalogue entry of the same name gives that
    entry; any other row gets the defaults of ``BearingGeometry`` (steel, conformity
    0.52), as the service does for an organization's bearing.
    """
    if not path.is_file():
        return {}
    out: dict[str, BearingGeometry] = {}
    with path.open(newline="", encoding="utf-8-sig") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        missing = [name for name in BEARING_COLUMNS if name not in header]
        if missing:
            raise DatasetError(f"{str(path)!r}: header lacks column(s) {', '.join(missing)}")
        reader.fieldnames = header
        for raw in reader:
            line = reader.line_num
            try:
                geometry = _geometry_from_row(raw)
            except (ValueError, TypeError) as exc:
                raise DatasetError(f"{str(path)!r} line {line}: {exc}") from exc
            out[geometry.name] = geometry
    return out


def resolve_bearing(name: str, geometries: Mapping[str, BearingGeometry]) -> BearingGeometry:
    """The geometry of ``bearings.csv`` for this run, else the built-in catalogue's."""
    if name in geometries:
        return geometries[name]
    return get_bearing(name)


def load_from_row(raw: Mapping[str, str]) -> float | None:
    """The radial load of a row, N, or None.

    Only a ``load_n`` column gives one. A ``load_hp`` column (CWRU's motor load) is
    the power the dynamometer absorbs, i.e. a torque on the shaft: with the rig's
    direct, flexible coupling it puts no documented radial force on the bearings, and
    the CWRU documentation states none, so no conversion to newtons rests on physics.
    The diagnosis then uses its own default load; ``load_hp`` is kept for grouping.
    """
    return _optional_float(raw, "load_n", minimum=0.0)


class _RowError(ValueError):
    pass


def _parse_row(
    raw: Mapping[str, str | None],
    *,
    row: int,
    root: Path,
    geometries: Mapping[str, BearingGeometry],
) -> RecordSpec:
    if None in raw:  # more fields than the header
        raise _RowError(
            f"has {len(raw) - 1 + len(raw[None] or [])} fields, the header has {len(raw) - 1}"
        )  # type: ignore[index]
    absent = [name for name, value in raw.items() if value is None]
    if absent:
        raise _RowError(f"missing column(s) {', '.join(absent)} (row shorter than the header)")
    values = {name: (value or "").strip() for name, value in raw.items()}
    for name in REQUIRED_COLUMNS:
        if not values[name]:
            raise _RowError(f"empty required column {name!r}")
    file = values["file"]
    path = root / file
    if not path.is_file():
        raise _RowError(f"record file {file!r} not found in {str(root)!r}")
    bearing_model = values["bearing_model"]
    try:
        geometry = resolve_bearing(bearing_model, geometries)
    except ValueError as exc:
        raise _RowError(
            f"unknown bearing {bearing_model!r}: not in bearings.csv nor the built-in catalogue"
        ) from exc
    try:
        rpm = _optional_float(values, "rpm", minimum=0.0, open_min=True)
        fs_hz = _optional_float(values, "fs", minimum=0.0, open_min=True)
        fault_size_mm = _optional_float(values, "fault_size_mm", minimum=0.0)
        load_n = load_from_row(values)
        load_hp = _optional_float(values, "load_hp", minimum=0.0)
    except ValueError as exc:
        raise _RowError(str(exc)) from exc
    return RecordSpec(
        row=row,
        file=file,
        path=path.resolve(),
        # "Outer" and "outer" are one label; other words ("normal", "OR") are kept as
        # they are (``evaluate`` warns of them on stderr), never mapped by guess.
        label=values["label"].lower(),
        bearing_model=bearing_model,
        geometry=geometry,
        rpm=rpm,
        fs_hz=fs_hz,
        fault_size_mm=fault_size_mm,
        load_n=load_n,
        load_hp=load_hp,
        or_position=values.get("or_position", ""),
        columns={k: v for k, v in values.items() if k not in KNOWN_COLUMNS},
        channel=values.get("channel") or None,
    )


def _optional_float(
    values: Mapping[str, str | None], name: str, *, minimum: float, open_min: bool = False
) -> float | None:
    text = (values.get(name) or "").strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"column {name!r} is not a number: {text!r}") from None
    if not math.isfinite(value) or value < minimum or (open_min and value == minimum):
        bound = ">" if open_min else ">="
        raise ValueError(f"column {name!r} must be finite and {bound} {minimum:g}, got {text!r}")
    return value


def _geometry_from_row(raw: Mapping[str, str | None]) -> BearingGeometry:
    name = (raw.get("bearing_model") or "").strip()
    if not name:
        raise ValueError("empty bearing_model")
    n_balls = int((raw.get("balls") or "").strip())
    ball_diameter_m = float((raw.get("ball_diameter_mm") or "").strip()) * _MM
    pitch_diameter_m = float((raw.get("pitch_diameter_mm") or "").strip()) * _MM
    contact_text = (raw.get("contact_angle_deg") or "").strip()
    contact_angle_rad = math.radians(float(contact_text)) if contact_text else 0.0
    ball_set = {
        "n_balls": n_balls,
        "ball_diameter_m": ball_diameter_m,
        "pitch_diameter_m": pitch_diameter_m,
        "contact_angle_rad": contact_angle_rad,
    }
    try:
        base = get_bearing(name)
    except ValueError:
        return BearingGeometry(name=name, source="bearings.csv of the dataset", **ball_set)
    if all(math.isclose(getattr(base, k), v, rel_tol=1e-9) for k, v in ball_set.items()):
        return base
    # The file redefines a catalogue name: its ball set with the default materials, as the
    # service builds an organization's bearing (so that --server gives the same answers).
    return BearingGeometry(name=name, source="bearings.csv of the dataset", **ball_set)
