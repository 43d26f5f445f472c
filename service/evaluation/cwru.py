"""A dataset directory from the CWRU bearing data as downloaded: the manifest written.

The Case Western Reserve University Bearing Data Center publishes one MATLAB file per
test, named by its number (``105.mat``), and says what each number is only on its
download pages: fault location and diameter, motor load, drive-end or fan-end bearing,
12 or 48 kHz. ``CWRU_FILES`` is that listing; ``write_cwru_manifest`` reads every
``.mat`` of a directory, identifies it by the number at the end of its name, checks
that it holds the accelerometer of the faulty bearing, and writes the ``manifest.csv``
that ``bearing-cm evaluate`` scores (the two bearings are in the built-in catalogue).

The files are left as they are: the manifest names them and picks their channel (``DE``
for drive-end faults and the normal baseline, ``FE`` for fan-end faults). The speed is
each file's own ``X...RPM`` where it has one, else the nominal speed of its motor load
(the 0.028 in files have none). The files carry no sampling rate: the manifest gives it.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

from service.evaluation.dataset import MANIFEST
from service.files import replacing

# Nominal motor speed at each motor load (hp), rev/min, as the download pages give it.
NOMINAL_RPM = {0: 1797.0, 1: 1772.0, 2: 1750.0, 3: 1730.0}
_INCH_MM = 25.4
_BEARING = {"DE": "6205-2RS JEM SKF", "FE": "6203-2RS JEM SKF"}
_GROUP = {
    (12000.0, "DE"): "12k drive end",
    (48000.0, "DE"): "48k drive end",
    (12000.0, "FE"): "12k fan end",
}


@dataclass(frozen=True)
class CwruFile:
    """What the data centre says one file number is."""

    number: int
    fs_hz: float
    end: str  # the faulty bearing's accelerometer: "DE" or "FE"
    label: str  # healthy | inner | ball | outer
    fault_size_in: float | None
    or_position: str  # o'clock of an outer-race fault ("" otherwise)
    load_hp: int

    @property
    def group(self) -> str:
        """The data centre's heading: normal baseline, 12k/48k drive end, 12k fan end."""
        return "normal baseline" if self.label == "healthy" else _GROUP[(self.fs_hz, self.end)]


# (kHz, end, label, fault size in, outer-race position, file number at 0, 1, 2, 3 hp);
# None where the data centre has no file at that load.
_LISTING: tuple[tuple[int, str, str, float | None, str, tuple[int | None, ...]], ...] = (
    (48, "DE", "healthy", None, "", (97, 98, 99, 100)),
    (12, "DE", "inner", 0.007, "", (105, 106, 107, 108)),
    (12, "DE", "ball", 0.007, "", (118, 119, 120, 121)),
    (12, "DE", "outer", 0.007, "6", (130, 131, 132, 133)),
    (12, "DE", "outer", 0.007, "3", (144, 145, 146, 147)),
    (12, "DE", "outer", 0.007, "12", (156, 158, 159, 160)),
    (12, "DE", "inner", 0.014, "", (169, 170, 171, 172)),
    (12, "DE", "ball", 0.014, "", (185, 186, 187, 188)),
    (12, "DE", "outer", 0.014, "6", (197, 198, 199, 200)),
    (12, "DE", "inner", 0.021, "", (209, 210, 211, 212)),
    (12, "DE", "ball", 0.021, "", (222, 223, 224, 225)),
    (12, "DE", "outer", 0.021, "6", (234, 235, 236, 237)),
    (12, "DE", "outer", 0.021, "3", (246, 247, 248, 249)),
    (12, "DE", "outer", 0.021, "12", (258, 259, 260, 261)),
    (12, "DE", "inner", 0.028, "", (3001, 3002, 3003, 3004)),
    (12, "DE", "ball", 0.028, "", (3005, 3006, 3007, 3008)),
    (48, "DE", "inner", 0.007, "", (109, 110, 111, 112)),
    (48, "DE", "ball", 0.007, "", (122, 123, 124, 125)),
    (48, "DE", "outer", 0.007, "6", (135, 136, 137, 138)),
    (48, "DE", "outer", 0.007, "3", (148, 149, 150, 151)),
    (48, "DE", "outer", 0.007, "12", (161, 162, 163, 164)),
    (48, "DE", "inner", 0.014, "", (174, 175, 176, 177)),
    (48, "DE", "ball", 0.014, "", (189, 190, 191, 192)),
    (48, "DE", "outer", 0.014, "6", (201, 202, 203, 204)),
    (48, "DE", "inner", 0.021, "", (213, 214, 215, 217)),
    (48, "DE", "ball", 0.021, "", (226, 227, 228, 229)),
    (48, "DE", "outer", 0.021, "6", (238, 239, 240, 241)),
    (48, "DE", "outer", 0.021, "3", (250, 251, 252, 253)),
    (48, "DE", "outer", 0.021, "12", (262, 263, 264, 265)),
    (12, "FE", "inner", 0.007, "", (278, 279, 280, 281)),
    (12, "FE", "ball", 0.007, "", (282, 283, 284, 285)),
    (12, "FE", "outer", 0.007, "6", (294, 295, 296, 297)),
    (12, "FE", "outer", 0.007, "3", (298, 299, 300, 301)),
    (12, "FE", "outer", 0.007, "12", (302, 305, 306, 307)),
    (12, "FE", "inner", 0.014, "", (274, 275, 276, 277)),
    (12, "FE", "ball", 0.014, "", (286, 287, 288, 289)),
    (12, "FE", "outer", 0.014, "6", (313, None, None, None)),
    (12, "FE", "outer", 0.014, "3", (310, 309, 311, 312)),
    (12, "FE", "inner", 0.021, "", (270, 271, 272, 273)),
    (12, "FE", "ball", 0.021, "", (290, 291, 292, 293)),
    (12, "FE", "outer", 0.021, "6", (315, None, None, None)),
    (12, "FE", "outer", 0.021, "3", (None, 316, 317, 318)),
)


CWRU_FILES: dict[int, CwruFile] = {
    number: CwruFile(number, khz * 1000.0, end, label, size_in, position, load)
    for khz, end, label, size_in, position, numbers in _LISTING
    for load, number in enumerate(numbers)
    if number is not None
}

MANIFEST_COLUMNS = (
    "file",
    "label",
    "bearing_model",
    "fs",
    "rpm",
    "channel",
    "fault_size_mm",
    "fault_size_in",
    "load_hp",
    "or_position",
    "cwru_number",
    "cwru_group",
)

_NUMBER = re.compile(r"(\d+)\D*$")


class CwruError(ValueError):
    """The directory cannot be made a dataset (no files, a manifest in the way)."""


@dataclass(frozen=True)
class CwruManifest:
    """What ``write_cwru_manifest`` wrote and what it left out, and why."""

    path: Path
    rows: tuple[dict[str, str], ...]
    skipped: tuple[tuple[str, str], ...]  # (file, why)


def file_number(name: str) -> int | None:
    """The CWRU number of a file name: the digits that end its stem (``105.mat``,
    ``12k_Drive_End_IR007_0_105.mat``), or None."""
    match = _NUMBER.search(Path(name).stem)
    return int(match.group(1)) if match else None


def write_cwru_manifest(directory: str | Path, *, overwrite: bool = False) -> CwruManifest:
    """Write ``directory/manifest.csv`` for the CWRU ``.mat`` files under ``directory``.

    Every file is decoded (the faulty bearing's channel) to check that it is what its
    number says; a file whose number the listing lacks, or that cannot be read, is left
    out and reported in ``skipped``. Two files of one number: the second is left out.

    Raises
    ------
    CwruError
        ``directory`` does not exist, holds no ``.mat`` file the listing knows, or
        already has a manifest and ``overwrite`` is False.
    """
    from service.readers import ReaderError, decode_samples

    root = Path(directory)
    if not root.is_dir():
        raise CwruError(f"directory {str(root)!r} does not exist")
    target = root / MANIFEST
    if target.exists() and not overwrite:
        raise CwruError(f"{str(target)!r} exists: pass overwrite (--force) to replace it")
    rows: list[dict[str, str]] = []
    skipped: list[tuple[str, str]] = []
    seen: dict[int, str] = {}
    for path in sorted(root.rglob("*"), key=lambda p: p.relative_to(root).as_posix()):
        if not path.is_file() or path.suffix.lower() != ".mat":
            continue
        name = path.relative_to(root).as_posix()
        number = file_number(path.name)
        entry = CWRU_FILES.get(number) if number is not None else None
        if entry is None:
            skipped.append((name, "not a file number of the CWRU listing"))
            continue
        if number in seen:
            skipped.append((name, f"file number {number} again (first: {seen[number]})"))
            continue
        try:
            decoded = decode_samples(path, channel=entry.end)
        except ReaderError as exc:
            skipped.append((name, str(exc)))
            continue
        seen[entry.number] = name
        rows.append(_row(name, entry, decoded.rpm))
    if not rows:
        raise CwruError(
            f"no CWRU .mat file in {str(root)!r} (files named by their number, as 105.mat)"
        )
    rows.sort(key=lambda r: int(r["cwru_number"]))
    _write_manifest(target, rows)
    return CwruManifest(path=target, rows=tuple(rows), skipped=tuple(skipped))


def _row(name: str, entry: CwruFile, file_rpm: float | None) -> dict[str, str]:
    size_in = entry.fault_size_in
    return {
        "file": name,
        "label": entry.label,
        "bearing_model": _BEARING[entry.end],
        "fs": f"{entry.fs_hz:g}",
        # the file's own speed where it has one (the manifest would override it)
        "rpm": "" if file_rpm is not None else f"{NOMINAL_RPM[entry.load_hp]:g}",
        "channel": entry.end,
        "fault_size_mm": "" if size_in is None else f"{size_in * _INCH_MM:.4f}",
        "fault_size_in": "" if size_in is None else f"{size_in:.3f}",
        "load_hp": str(entry.load_hp),
        "or_position": entry.or_position,
        "cwru_number": str(entry.number),
        "cwru_group": entry.group,
    }


def _write_manifest(target: Path, rows: list[dict[str, str]]) -> None:
    with replacing(target) as out:
        writer = csv.DictWriter(out, fieldnames=MANIFEST_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
