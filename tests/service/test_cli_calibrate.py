"""``bearing-cm calibrate``: the bank's diagnoses, saved and refitted, and its errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from service.cli import main


def test_refitting_saved_rows_gives_the_same_coefficients(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows_file = tmp_path / "rows.json"
    assert main(["calibrate", "--n", "6", "--json", "--save-rows", str(rows_file)]) == 0
    first = json.loads(capsys.readouterr().out)
    rows = json.loads(rows_file.read_text())
    assert len(rows) == 6 == first["n_records"]
    assert {r["label"] for r in rows} <= {"healthy", "outer", "inner", "ball"}
    assert main(["calibrate", "--rows", str(rows_file), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again == first


def test_a_bank_of_no_records_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "--n", "0"]) == 2
    assert "--n and --workers must be >= 1" in capsys.readouterr().err
