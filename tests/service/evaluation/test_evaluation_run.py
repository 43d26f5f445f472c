"""Whole runs on the synthetic dataset: its labels give the confusion matrix, and every
executor gives the same per-record results."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bcm_eval_synthetic import RECORDS

from service.cli import main
from service.evaluation import Evaluation, evaluate_dataset
from service.evaluation.runner import prediction_key

VERDICTS = ("healthy", "outer", "inner", "ball", "no_call")


def expected_confusion() -> dict[str, dict[str, int]]:
    """What a perfect diagnosis gives: each label counted in its own column."""
    out: dict[str, dict[str, int]] = {}
    for _, label, _, _ in RECORDS:
        row = out.setdefault(label, dict.fromkeys(VERDICTS, 0))
        row[label] += 1
    return out


def _keys(evaluation: Evaluation) -> list[tuple]:
    return [prediction_key(r) for r in evaluation.records]


def test_synthetic_labels_give_the_expected_confusion(in_process: Evaluation) -> None:
    assert in_process.errors == ()
    assert in_process.n_records == len(RECORDS)
    assert in_process.confusion == expected_confusion()
    assert in_process.accuracy_race_healthy == 1.0
    assert in_process.false_alarm_rate == 0.0
    assert in_process.recall == {"healthy": 1.0, "outer": 1.0, "inner": 1.0}
    assert [r.file for r in in_process.records] == [row[0] for row in RECORDS]
    assert in_process.run["model_matching"] is False


def test_process_pool_gives_identical_results(synthetic_dir: Path, in_process: Evaluation) -> None:
    pooled = evaluate_dataset(synthetic_dir, workers=2, model_matching=False)
    assert pooled.run["executor"] == "process pool (2 workers)"
    assert _keys(pooled) == _keys(in_process)
    assert pooled.summary()["confusion"] == in_process.summary()["confusion"]


def test_dask_local_cluster_gives_identical_results(
    synthetic_dir: Path, in_process: Evaluation
) -> None:
    # One worker process: the spawn and the imports (~10 s each on a small machine) dominate.
    on_dask = evaluate_dataset(synthetic_dir, dask="local", workers=1, model_matching=False)
    assert on_dask.run["executor"] == "dask local (1 workers)"
    assert _keys(on_dask) == _keys(in_process)


def test_cli_json_and_report(
    synthetic_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "out" / "eval.md"
    code = main(
        ["evaluate", str(synthetic_dir), "--no-model-matching", "--json", "--report", str(report)]
    )
    assert code == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["n_records"] == len(RECORDS)
    assert data["confusion"] == expected_confusion()
    assert {r["file"] for r in data["records"]} == {row[0] for row in RECORDS}
    assert captured.err.count("\r") == 0  # not a terminal: no progress bar
    text = report.read_text()
    assert "## Confusion matrix" in text and "| outer | 0 | 2 | 0 | 0 | 0 | 2 |" in text
    for section in ("### label", "### fault size (mm)", "### load (hp)", "### bearing"):
        assert section in text
    assert "## Misclassified records\n\nNone." in text
    assert "| below resolution |" in text and "| figure | all sizes | true size >= 1 mm |" in text
    for png in ("eval_confusion.png", "eval_size.png"):
        assert (report.parent / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"({png})" in text


def test_report_lists_misclassified_records_with_their_evidence(
    synthetic_dir: Path, tmp_path: Path
) -> None:
    from service.evaluation import write_report

    # Relabel a healthy record as outer: the honest prediction becomes a miss.
    root = tmp_path / "relabelled"
    root.mkdir()
    for path in synthetic_dir.iterdir():
        (root / path.name).write_bytes(path.read_bytes())
    manifest = (root / "manifest.csv").read_text().replace("inner_a.npz,inner", "inner_a.npz,ball")
    (root / "manifest.csv").write_text(manifest)
    evaluation = evaluate_dataset(root, model_matching=False)
    assert evaluation.confusion["ball"]["inner"] == 1
    written = write_report(evaluation, tmp_path / "r.md")
    text = written[0].read_text()
    assert "### inner_a.npz" in text
    assert "label **ball**, predicted **inner**" in text
    assert "| inner | 1 |" in text  # an evidence line of the inner family, harmonic 1


def test_limit_and_python_api(synthetic_dir: Path) -> None:
    evaluation = evaluate_dataset(synthetic_dir, limit=2, model_matching=False)
    assert evaluation.n_records == 2
    with pytest.raises(ValueError, match="choose one"):
        evaluate_dataset(synthetic_dir, workers=2, server="http://127.0.0.1:9", api_key="k")
    with pytest.raises(ValueError, match="api_key"):
        evaluate_dataset(synthetic_dir, server="http://127.0.0.1:9")


def test_in_process_records_carry_the_diagnosis_quality(
    synthetic_dir: Path, in_process: Evaluation
) -> None:
    from model.diagnosis import diagnose
    from service.evaluation import read_dataset
    from service.evaluation.runner import decode_record

    spec = read_dataset(synthetic_dir).records[0]
    samples, fs_hz, rpm = decode_record(spec.path.read_bytes(), spec)
    diagnosis = diagnose(
        samples,
        fs_hz=fs_hz,
        geometry=spec.geometry,
        shaft_speed_hz=rpm / 60.0,
        model_matching=False,
    ).to_dict()
    assert in_process.records[0].to_dict().get("quality") == diagnosis.get("quality")
