"""Reading the dataset directory: manifest validation, bearings.csv, loads."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest
from bcm_eval_synthetic import BEARING, write_dataset

from model.bearing import get_bearing
from service.cli import main
from service.evaluation import DatasetError, evaluate_dataset, read_bearings, read_dataset

HEADER = "file,label,bearing_model,rpm,fault_size_mm,load_hp,site\n"


def _dataset_with_rows(root: Path, source: Path, rows: list[str]) -> Path:
    """``source``'s records with a hand-written manifest."""
    shutil.copytree(source, root)
    (root / "manifest.csv").write_text(HEADER + "".join(f"{r}\n" for r in rows))
    return root


def test_reads_manifest_rows_with_units_and_extra_columns(synthetic_dir: Path) -> None:
    dataset = read_dataset(synthetic_dir)
    assert len(dataset.records) == 6 and dataset.problems == ()
    spec = dataset.records[2]
    assert spec.file == "outer_a.npz" and spec.label == "outer" and spec.row == 4
    assert spec.rpm == 1750.0 and spec.fs_hz is None  # fs left to the file
    assert spec.fault_size_mm == 0.5 and spec.load_hp == 0.0
    assert spec.columns == {"site": "bench"}  # carried through untouched
    assert spec.path.is_file()


def test_malformed_rows_are_reported_by_line_and_the_rest_scored(
    tmp_path: Path, synthetic_dir: Path
) -> None:
    root = _dataset_with_rows(
        tmp_path / "bad",
        synthetic_dir,
        [
            f"healthy_a.npz,healthy,{BEARING},1750,,0,bench",  # line 2: fine
            f"missing.npz,outer,{BEARING},1750,0.5,0,bench",  # line 3: no such file
            "outer_a.npz,outer,NO-SUCH-BEARING,1750,0.5,0,bench",  # line 4: unknown bearing
            f"outer_b.npz,outer,{BEARING}",  # line 5: row short of columns
            f"inner_a.npz,inner,{BEARING},fast,0.5,0,bench",  # line 6: rpm not a number
            f"inner_b.npz,,{BEARING},1750,1.0,0,bench",  # line 7: empty label
            f"inner_b.npz,inner,{BEARING},1750,1.0,0,bench",  # line 8: fine
        ],
    )
    evaluation = evaluate_dataset(root, model_matching=False)
    errors = {e["row"]: e for e in evaluation.errors}
    assert sorted(errors) == [3, 4, 5, 6, 7]
    assert "missing.npz" in errors[3]["error"] and "not found" in errors[3]["error"]
    assert "unknown bearing 'NO-SUCH-BEARING'" in errors[4]["error"]
    assert "missing column(s) rpm, fault_size_mm, load_hp, site" in errors[5]["error"]
    assert "'rpm' is not a number" in errors[6]["error"]
    assert "empty required column 'label'" in errors[7]["error"]
    assert errors[4]["file"] == "outer_a.npz"
    # The two good rows are scored.
    assert [r["file"] for r in evaluation.to_dict()["records"]] == ["healthy_a.npz", "inner_b.npz"]
    assert evaluation.n_records == 2


def test_cli_names_the_bad_row_on_stderr_and_exits_1(
    tmp_path: Path, synthetic_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = _dataset_with_rows(
        tmp_path / "bad",
        synthetic_dir,
        [
            f"healthy_a.npz,healthy,{BEARING},1750,,0,bench",
            "outer_a.npz,outer,NO-SUCH-BEARING,1750,0.5,0,bench",
        ],
    )
    assert main(["evaluate", str(root), "--no-model-matching"]) == 1
    captured = capsys.readouterr()
    assert "manifest.csv line 3 (outer_a.npz): unknown bearing 'NO-SUCH-BEARING'" in captured.err
    assert "records scored: 1" in captured.out


def test_labels_are_case_folded_and_unknown_words_kept_and_warned_of(
    tmp_path: Path, synthetic_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = _dataset_with_rows(
        tmp_path / "labels",
        synthetic_dir,
        [
            f"healthy_a.npz,Healthy,{BEARING},1750,,0,bench",
            f"inner_a.npz, INNER ,{BEARING},1750,0.5,0,bench",
            f"healthy_b.npz,normal,{BEARING},1750,,0,bench",
        ],
    )
    evaluation = evaluate_dataset(root, model_matching=False)
    assert [r["label"] for r in evaluation.to_dict()["records"]] == ["healthy", "inner", "normal"]
    # "normal" is not guessed to mean healthy: it stays out of the race accuracy.
    assert set(evaluation.to_dict()["confusion"]) == {"healthy", "inner", "normal"}
    assert main(["evaluate", str(root), "--no-model-matching"]) == 0
    err = capsys.readouterr().err
    assert "warning: label 'normal' (1 record(s)) is not one of healthy, outer, inner, ball" in err
    assert "'healthy'" not in err and "'inner'" not in err


def test_missing_required_header_column_is_a_clear_error(
    tmp_path: Path, synthetic_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = tmp_path / "nolabel"
    shutil.copytree(synthetic_dir, root)
    (root / "manifest.csv").write_text(f"file,bearing_model,rpm\nouter_a.npz,{BEARING},1750\n")
    with pytest.raises(DatasetError, match=r"header lacks required column.*label"):
        read_dataset(root)
    assert main(["evaluate", str(root)]) == 2
    assert "header lacks required column(s) label" in capsys.readouterr().err


def test_missing_manifest_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"manifest.csv' not found"):
        read_dataset(tmp_path)
    with pytest.raises(DatasetError, match="does not exist"):
        read_dataset(tmp_path / "nowhere")


def test_rpm_and_fs_fall_back_to_the_file(tmp_path: Path, synthetic_dir: Path) -> None:
    root = tmp_path / "fromfile"
    shutil.copytree(synthetic_dir, root)
    (root / "manifest.csv").write_text(f"file,label,bearing_model\ninner_a.npz,inner,{BEARING}\n")
    evaluation = evaluate_dataset(root, model_matching=False)
    (record,) = evaluation.to_dict()["records"]
    assert record["rpm"] == 1750.0 and record["fs_hz"] == 12000.0
    assert record["predicted"] == "inner"


def test_bearings_csv_gives_si_geometries(tmp_path: Path) -> None:
    path = tmp_path / "bearings.csv"
    path.write_text(
        "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg,notes\n"
        "MY-6206,9,9.525,46.0,15.0,own rig\n"
        f"{BEARING},9,7.94,39.0398,0.0,same as the catalogue\n"
        "6203-2RS JEM SKF,8,7.0,28.5,0.0,redefined\n"
    )
    geometries = read_bearings(path)
    mine = geometries["MY-6206"]
    assert mine.n_balls == 9
    assert mine.ball_diameter_m == pytest.approx(9.525e-3, rel=1e-12)
    assert mine.pitch_diameter_m == pytest.approx(46.0e-3, rel=1e-12)
    assert mine.contact_angle_rad == pytest.approx(math.radians(15.0), rel=1e-12)
    # The same ball set as the catalogue: the catalogue entry itself.
    assert geometries[BEARING] == get_bearing(BEARING)
    # A catalogue name redefined: the file's numbers win for this run.
    assert geometries["6203-2RS JEM SKF"].ball_diameter_m == pytest.approx(7.0e-3)


def test_bearing_only_in_bearings_csv_is_used(tmp_path: Path) -> None:
    root = write_dataset(tmp_path / "own", bearings_csv=False)
    manifest = (root / "manifest.csv").read_text().replace(BEARING, "RIG-A")
    (root / "manifest.csv").write_text(manifest)
    assert len(read_dataset(root).problems) == 6  # unknown without bearings.csv
    (root / "bearings.csv").write_text(
        "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg\n"
        "RIG-A,9,7.94,39.0398,0\n"
    )
    dataset = read_dataset(root)
    assert dataset.problems == () and dataset.records[0].geometry.name == "RIG-A"


def test_bad_bearings_csv_names_its_line(tmp_path: Path) -> None:
    path = tmp_path / "bearings.csv"
    path.write_text(
        "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg\n"
        "A,9,7.94,39.0,0\n"
        "B,nine,7.94,39.0,0\n"
    )
    with pytest.raises(DatasetError, match="line 3"):
        read_bearings(path)


def test_load_hp_is_not_turned_into_newtons(tmp_path: Path, synthetic_dir: Path) -> None:
    root = tmp_path / "loads"
    shutil.copytree(synthetic_dir, root)
    (root / "manifest.csv").write_text(
        "file,label,bearing_model,rpm,load_hp,load_n\n"
        f"outer_a.npz,outer,{BEARING},1750,2,\n"
        f"outer_b.npz,outer,{BEARING},1750,2,450\n"
    )
    first, second = read_dataset(root).records
    assert first.load_hp == 2.0 and first.load_n is None
    assert second.load_n == 450.0


def test_limit_reads_the_first_rows(synthetic_dir: Path) -> None:
    assert [s.file for s in read_dataset(synthetic_dir, limit=2).records] == [
        "healthy_a.npz",
        "healthy_b.npz",
    ]


def test_a_record_that_cannot_be_decoded_is_an_error_of_its_row(
    tmp_path: Path, synthetic_dir: Path
) -> None:
    root = _dataset_with_rows(
        tmp_path / "corrupt",
        synthetic_dir,
        [
            f"broken.npz,outer,{BEARING},1750,0.5,0,bench",
            f"inner_a.npz,inner,{BEARING},1750,0.5,0,bench",
        ],
    )
    (root / "broken.npz").write_bytes(b"PK\x03\x04 not really a zip archive")
    evaluation = evaluate_dataset(root, model_matching=False)
    (error,) = evaluation.errors
    assert error["row"] == 2 and error["file"] == "broken.npz"
    assert error["error"]  # the reader's message, one line
    assert [r["file"] for r in evaluation.to_dict()["records"]] == ["inner_a.npz"]


def test_the_text_summary_prints_the_size_figures_of_the_json(
    synthetic_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["evaluate", str(synthetic_dir), "--no-model-matching", "--json"]) == 0
    import json

    figures = json.loads(capsys.readouterr().out)
    assert main(["evaluate", str(synthetic_dir), "--no-model-matching"]) == 0
    text = capsys.readouterr().out
    for name, label in (("size", "size"), ("size_min_1mm", "size (true >= 1 mm)")):
        size = figures[name]
        coverage = size["coverage_80_all"]
        assert f"{label}: n {size['n']}," in text
        assert (
            f"with the bounds: {size['n_sized']} sized, "
            f"coverage {'-' if coverage is None else format(coverage, '.3f')}, "
            f"{size['n_below_resolution']} below resolution, "
            f"{size['n_point_unresolved']} point estimates below resolution"
        ) in text
    # the synthetic set has sized defects of 0.5 and 1.0 mm: both lines count some
    assert figures["size"]["n_sized"] > figures["size_min_1mm"]["n_sized"] > 0
