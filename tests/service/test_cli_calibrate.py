"""``bearing-cm calibrate``: the bank's diagnoses, saved and refitted, and its errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from model.diagnosis.calibration import BANK_SEED
from service.cli import main


@pytest.fixture
def saved_bank(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[Path, dict[str, Any]]:
    """A bank of six records diagnosed and saved, and what calibrate printed for it."""
    rows_file = tmp_path / "rows.json"
    assert main(["calibrate", "--n", "6", "--json", "--save-rows", str(rows_file)]) == 0
    return rows_file, json.loads(capsys.readouterr().out)


def test_refitting_saved_rows_gives_the_same_coefficients(
    saved_bank: tuple[Path, dict[str, Any]], capsys: pytest.CaptureFixture[str]
) -> None:
    rows_file, first = saved_bank
    rows = json.loads(rows_file.read_text())
    assert len(rows) == 6 == first["n_records"]
    assert {r["label"] for r in rows} <= {"healthy", "outer", "inner", "ball"}
    assert main(["calibrate", "--rows", str(rows_file), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again == first


def test_a_bank_of_no_records_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "--n", "0"]) == 2
    assert "--n and --workers must be >= 1" in capsys.readouterr().err


def test_a_held_out_bank_scores_the_fitted_model_out_of_sample(
    saved_bank: tuple[Path, dict[str, Any]], capsys: pytest.CaptureFixture[str]
) -> None:
    rows_file, in_sample = saved_bank
    args = ["calibrate", "--rows", str(rows_file), "--holdout-seed", "7", "--n", "6", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    # the fit is the saved bank's; the held-out bank is another one, of the same size
    for kind in ("fault", "healthy"):
        if in_sample[kind] is not None:
            assert result[kind]["coefficients"] == in_sample[kind]["coefficients"]
    held = result["holdout"]
    assert held["seed"] == 7 and held["n_records"] == 6
    scored = [held[kind] for kind in ("fault", "healthy") if held[kind] is not None]
    assert scored, "six records give at least one fault or healthy verdict"
    for figures in scored:
        assert 0 < figures["n"] <= 6
        assert 0.0 <= figures["brier"] <= 1.0 and figures["log_loss"] >= 0.0
        assert 0 <= figures["wrong_at_0_9"] <= figures["calls_at_0_9"] <= figures["n"]


def test_a_held_out_bank_of_the_fitted_seed_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "--n", "2", "--holdout-seed", str(BANK_SEED)]) == 2
    assert "--holdout-seed must differ" in capsys.readouterr().err


def test_saved_held_out_rows_score_like_the_bank_they_came_from(
    saved_bank: tuple[Path, dict[str, Any]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows_file, _ = saved_bank
    held_file = tmp_path / "held.json"
    run = ["calibrate", "--rows", str(rows_file), "--n", "6", "--json"]
    assert main([*run, "--holdout-seed", "7"]) == 0
    scored_by_run = json.loads(capsys.readouterr().out)["holdout"]
    # the same held-out bank, diagnosed once and saved, scores the same without a run
    assert main(["calibrate", "--seed", "7", "--n", "6", "--save-rows", str(held_file)]) == 0
    capsys.readouterr()
    assert main([*run, "--holdout-rows", str(held_file)]) == 0
    scored_from_file = json.loads(capsys.readouterr().out)["holdout"]
    assert scored_from_file.pop("rows") == str(held_file)
    assert scored_from_file.pop("seed") is None and scored_by_run.pop("seed") == 7
    assert scored_from_file == scored_by_run


def test_a_held_out_seed_and_held_out_rows_together_are_refused(
    saved_bank: tuple[Path, dict[str, Any]], capsys: pytest.CaptureFixture[str]
) -> None:
    rows_file, _ = saved_bank
    args = ["calibrate", "--rows", str(rows_file), "--holdout-rows", str(rows_file)]
    assert main([*args, "--holdout-seed", "7"]) == 2
    assert "not both" in capsys.readouterr().err
