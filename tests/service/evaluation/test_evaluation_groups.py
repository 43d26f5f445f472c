"""``evaluate --group-by``: every figure per group, in the JSON, the table and the report;
the calibration section and its reliability diagrams."""

from __future__ import annotations

import contextlib
import csv
import json
import shutil
from pathlib import Path

import pytest

from service.cli import main
from service.evaluation import DatasetError, evaluate_dataset
from service.evaluation.metrics import EMPTY_GROUP

PNG = b"\x89PNG\r\n\x1a\n"
# file -> (grade, load_hp) written over the synthetic manifest; one grade left empty.
GRADES = {
    "healthy_a.npz": ("Y", "0"),
    "healthy_b.npz": ("N", "1"),
    "outer_a.npz": ("Y", "1"),
    "outer_b.npz": ("", "0"),
    "inner_a.npz": ("N", "2"),
    "inner_b.npz": ("Y", "2"),
}


@pytest.fixture(scope="module")
def graded_dir(synthetic_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The synthetic dataset with a ``grade`` column and three motor loads."""
    root = tmp_path_factory.mktemp("graded") / "data"
    shutil.copytree(synthetic_dir, root)
    with (root / "manifest.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    with (root / "manifest.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=[*rows[0], "grade"])
        writer.writeheader()
        for row in rows:
            grade, load_hp = GRADES[row["file"]]
            writer.writerow({**row, "grade": grade, "load_hp": load_hp})
    return root


@pytest.fixture(scope="module")
def grouped_json(graded_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict:
    report = tmp_path_factory.mktemp("report") / "eval.md"
    args = ["evaluate", str(graded_dir), "--no-model-matching", "--json", "--report", str(report)]
    args += ["--group-by", "grade", "--group-by", "load_hp, label"]
    out = report.parent / "stdout.json"
    with out.open("w") as handle, contextlib.redirect_stdout(handle):
        assert main(args) == 0
    return {"data": json.loads(out.read_text()), "report": report}


def test_json_gives_every_figure_per_group(grouped_json: dict) -> None:
    data = grouped_json["data"]
    groups = data["groups"]
    assert list(groups) == ["grade", "load_hp", "label"]
    assert data["run"]["group_by"] == ["grade", "load_hp", "label"]
    assert list(groups["grade"]) == ["N", "Y", EMPTY_GROUP]
    assert list(groups["load_hp"]) == ["0", "1", "2"]
    assert list(groups["label"]) == ["healthy", "outer", "inner"]
    assert [g["n_records"] for g in groups["grade"].values()] == [2, 3, 1]
    # Each group has the overall summary's fields, its own confusion and calibration.
    for column in groups.values():
        for figures in column.values():
            assert set(figures) == {k for k in data if k in figures} and "size" in figures
            assert "calibration" in figures and "quality" in figures
    assert groups["grade"][EMPTY_GROUP]["confusion"] == {
        "outer": {"healthy": 0, "outer": 1, "inner": 0, "ball": 0, "no_call": 0}
    }
    assert groups["label"]["inner"]["recall"] == {"inner": 1.0}
    assert groups["load_hp"]["0"]["false_alarm_rate"] == 0.0
    calls = sum(g["calibration"]["n_calls"] for g in groups["grade"].values())
    assert calls == data["calibration"]["n_calls"] == 6
    assert data["ball"]["n"] == 0


def test_report_has_group_tables_and_reliability_diagrams(grouped_json: dict) -> None:
    report: Path = grouped_json["report"]
    text = report.read_text()
    assert "## Calibration" in text and "![reliability diagram](eval_reliability.png)" in text
    assert "## By grade" in text and "| metric | N | Y | (empty) |" in text
    assert "| ECE (10 bins) |" in text and "| Brier score |" in text
    assert "### grade = (empty): confusion" in text
    for png in ("eval_reliability.png", "eval_reliability_grade.png", "eval_reliability_label.png"):
        assert (report.parent / png).read_bytes()[:8] == PNG
        assert f"({png})" in text


def test_table_output_prints_each_group(graded_dir: Path, capsys: pytest.CaptureFixture) -> None:
    args = ["evaluate", str(graded_dir), "--no-model-matching", "--limit", "3"]
    assert main([*args, "--group-by", "grade"]) == 0
    out = capsys.readouterr().out
    assert (
        "by grade:" in out and "grade = Y  (2 records)" in out and "grade = N  (1 records)" in out
    )
    assert "    calls: 2, no_call: 0" in out


def test_unknown_column_is_a_clear_error_before_any_record(
    graded_dir: Path, capsys: pytest.CaptureFixture
) -> None:
    assert main(["evaluate", str(graded_dir), "--group-by", "grade,machine"]) == 2
    err = capsys.readouterr().err
    assert "no manifest column 'machine'" in err
    assert "the columns are: file, label, bearing_model, rpm, fault_size_mm, load_hp" in err
    with pytest.raises(DatasetError, match="'bearing'"):
        evaluate_dataset(graded_dir, group_by=["bearing"])


@pytest.mark.parametrize("value", ["", "grade,,load_hp", " , "])
def test_empty_column_names_are_refused(
    graded_dir: Path, value: str, capsys: pytest.CaptureFixture
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["evaluate", str(graded_dir), "--group-by", value])
    assert exit_info.value.code == 2
    assert "empty column name" in capsys.readouterr().err
