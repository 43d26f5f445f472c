"""``bearing-cm dataset cwru``: the CWRU listing, the manifest it writes, the channel."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from bcm_eval_synthetic import FS_HZ, RPM, record_samples
from scipy.io import savemat

from service.cli import main
from service.evaluation import evaluate_dataset
from service.evaluation.cwru import CWRU_FILES, NOMINAL_RPM, CwruError, write_cwru_manifest
from service.evaluation.dataset import read_dataset
from service.evaluation.runner import decode_record


def _mat(path: Path, number: int, series: dict[str, np.ndarray], rpm: float | None) -> None:
    """A file in the data centre's layout: X105_DE_time, X105_FE_time (column), X105RPM."""
    arrays: dict[str, np.ndarray] = {
        f"X{number:03d}_{end}_time": np.asarray(x, dtype=np.float64)[:, None]
        for end, x in series.items()
    }
    if rpm is not None:
        arrays[f"X{number:03d}RPM"] = np.array([[rpm]])
    savemat(path, arrays)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _noise(seed: int, n: int = 24_000) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 0.3, n)


def test_the_listing_agrees_with_every_record_of_the_cwru_directory(cwru_dir: Path) -> None:
    """Label, rate, end, fault size, load and position of each of the 119 records'
    numbers, against the directory's own manifest (built from the data centre's pages)."""
    rows = _rows(cwru_dir / "manifest.csv")
    assert len(rows) == 119
    for row in rows:
        number = int(row["original_name"].split(".")[0])
        entry = CWRU_FILES[number]
        assert entry.label == row["label"], number
        assert entry.fs_hz == float(row["fs"]), number
        assert {"DE": "6205-2RS JEM SKF", "FE": "6203-2RS JEM SKF"}[entry.end] == row[
            "bearing_model"
        ], number
        # the faulty bearing's series: X105_DE_time, or "FE (npz key)" for a re-saved file
        assert re.search(rf"_{entry.end}_time|^{entry.end}\b", row["variable"]), number
        if row["file"].split("_")[1] in ("DE", "FE"):
            assert row["file"].split("_")[1] == entry.end, number
        assert entry.load_hp == int(row["load_hp"]), number
        assert entry.or_position == row["or_position"], number
        size = float(row["fault_size_in"]) if row["fault_size_in"] else None
        assert entry.fault_size_in == size, number


def test_the_listing_has_every_condition_at_each_load() -> None:
    counts: dict[str, int] = {}
    for entry in CWRU_FILES.values():
        counts[entry.group] = counts.get(entry.group, 0) + 1
    assert counts == {
        "normal baseline": 4,
        "12k drive end": 60,
        "48k drive end": 52,
        "12k fan end": 45,
    }
    assert all(e.fault_size_in is None for e in CWRU_FILES.values() if e.label == "healthy")
    assert all(e.or_position for e in CWRU_FILES.values() if e.label == "outer")


def test_a_directory_of_downloads_becomes_a_dataset(tmp_path: Path) -> None:
    de, fe = _noise(1), _noise(2)
    _mat(tmp_path / "97.mat", 97, {"DE": de, "FE": fe}, 1796.0)
    # a mirror's name, and a fan-end fault: its FE series is the faulty bearing's
    sub = tmp_path / "fan end"
    sub.mkdir()
    _mat(sub / "12k_Fan_End_OR007@6_1_295.mat", 295, {"DE": de, "FE": fe}, 1776.0)
    _mat(tmp_path / "3001.mat", 56, {"DE": de}, None)  # holds X056, no speed
    _mat(tmp_path / "278.mat", 278, {"DE": de}, 1796.0)  # a fan-end fault without FE
    _mat(tmp_path / "999.mat", 999, {"DE": de}, 1796.0)
    (tmp_path / "notes.txt").write_text("not a record")

    made = write_cwru_manifest(tmp_path)

    by_number = {row["cwru_number"]: row for row in made.rows}
    assert sorted(by_number) == ["295", "3001", "97"]
    assert by_number["97"] | {} == {
        "file": "97.mat",
        "label": "healthy",
        "bearing_model": "6205-2RS JEM SKF",
        "fs": "48000",
        "rpm": "",
        "channel": "DE",
        "fault_size_mm": "",
        "fault_size_in": "",
        "load_hp": "0",
        "or_position": "",
        "cwru_number": "97",
        "cwru_group": "normal baseline",
    }
    fan = by_number["295"]
    assert (fan["file"], fan["label"], fan["channel"], fan["or_position"]) == (
        "fan end/12k_Fan_End_OR007@6_1_295.mat",
        "outer",
        "FE",
        "6",
    )
    assert (fan["bearing_model"], fan["fault_size_mm"], fan["load_hp"]) == (
        "6203-2RS JEM SKF",
        "0.1778",
        "1",
    )
    assert by_number["3001"]["rpm"] == str(int(NOMINAL_RPM[0]))  # the file has none
    skipped = dict(made.skipped)
    assert skipped["999.mat"] == "not a file number of the CWRU listing"
    assert "FE" in skipped["278.mat"] and "X278_DE_time" in skipped["278.mat"]
    assert "notes.txt" not in skipped

    dataset = read_dataset(tmp_path)
    assert not dataset.problems
    spec = {s.file: s for s in dataset.records}["fan end/12k_Fan_End_OR007@6_1_295.mat"]
    samples, settled = decode_record(spec.path.read_bytes(), spec)
    assert np.array_equal(np.asarray(samples, dtype=np.float64), fe)  # not the DE series
    assert (settled.fs_hz, settled.rpm) == (12000.0, 1776.0)


def test_an_existing_manifest_is_kept_unless_forced(tmp_path: Path, capsys) -> None:
    _mat(tmp_path / "105.mat", 105, {"DE": _noise(3), "FE": _noise(4)}, 1797.0)
    (tmp_path / "manifest.csv").write_text("file,label,bearing_model\n")
    with pytest.raises(CwruError, match="exists"):
        write_cwru_manifest(tmp_path)
    assert main(["dataset", "cwru", str(tmp_path)]) == 2
    assert "exists" in capsys.readouterr().err
    assert (tmp_path / "manifest.csv").read_text() == "file,label,bearing_model\n"
    assert main(["dataset", "cwru", str(tmp_path), "--force"]) == 0
    out = capsys.readouterr().out
    assert "with 1 records" in out and "12k drive end 1" in out and "inner 1" in out
    assert [r["cwru_number"] for r in _rows(tmp_path / "manifest.csv")] == ["105"]


def test_nothing_to_write_is_a_usage_error(tmp_path: Path, capsys) -> None:
    _mat(tmp_path / "999.mat", 999, {"DE": _noise(5)}, 1797.0)
    assert main(["dataset", "cwru", str(tmp_path)]) == 2
    assert "no CWRU .mat file" in capsys.readouterr().err
    assert not (tmp_path / "manifest.csv").exists()
    assert main(["dataset", "cwru", str(tmp_path / "absent")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_evaluate_scores_the_channel_the_manifest_names(tmp_path: Path) -> None:
    """An outer-race fault on the drive end, noise on the fan end: the written manifest
    reads the DE series and finds it; the same file read as FE is another record."""
    outer = record_samples("outer", 3).astype(np.float64)
    quiet = record_samples("healthy", 1).astype(np.float64)
    _mat(tmp_path / "130.mat", 130, {"DE": outer, "FE": quiet}, RPM)
    write_cwru_manifest(tmp_path)
    rows = _rows(tmp_path / "manifest.csv")
    assert rows[0]["fs"] == "12000" and FS_HZ == 12000.0
    run = evaluate_dataset(tmp_path, workers=1, model_matching=False)
    assert [r["predicted"] for r in run.to_dict()["records"]] == ["outer"]

    rows[0]["channel"] = "FE"
    with (tmp_path / "manifest.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    run = evaluate_dataset(tmp_path, workers=1, model_matching=False)
    record = run.to_dict()["records"][0]
    assert record["predicted"] != "outer"
    assert record["channel"] == "FE"
