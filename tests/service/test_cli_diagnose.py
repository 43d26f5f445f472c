"""``bearing-cm diagnose FILE``: every record format, the rate and speed rules, the errors,
and simulate -> diagnose end to end through the installed console script."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat, wavfile

from service.cli import main

BEARING = "6205-2RS JEM SKF"
FS_HZ = 12000.0
RPM = 1797.0
BPFO_HZ = 3.5848 * RPM / 60.0  # CWRU's drive-end bearing, outer-race order
# The console script of the interpreter running the tests (.venv/bin/bearing-cm).
CONSOLE_SCRIPT = Path(sys.executable).with_name("bearing-cm")

pytest.importorskip("model.diagnosis", reason="the diagnosis engine is not installed")
if not hasattr(sys.modules["model.diagnosis"], "diagnose"):
    pytest.skip("model.diagnosis.diagnose has not landed yet", allow_module_level=True)


@pytest.fixture(scope="module")
def outer_record() -> np.ndarray:
    """Impulses at BPFO ringing a 3 kHz resonance, in noise: 2 s at 12 kHz, float32."""
    rng = np.random.default_rng(20261213)
    t = np.arange(int(2 * FS_HZ)) / FS_HZ
    x = np.zeros_like(t)
    for k in range(int(t[-1] * BPFO_HZ)):
        start = (k + rng.normal(0.0, 0.002)) / BPFO_HZ
        tau = t[t >= start] - start
        x[t >= start] += np.exp(-800.0 * tau) * np.sin(2 * np.pi * 3000.0 * tau)
    return (x + 0.05 * rng.standard_normal(t.size)).astype(np.float32)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def diagnose_json(capsys: pytest.CaptureFixture[str], path: Path, *extra: str) -> dict:
    code, out, err = run(
        capsys, "diagnose", str(path), "--bearing", BEARING, "--no-model-matching", "--json",
        *extra,
    )  # fmt: skip
    assert code == 0, err
    return json.loads(out)


def _write_all_formats(x: np.ndarray, directory: Path) -> dict[str, tuple[Path, list[str]]]:
    """The same samples in each format, with the extra arguments each needs."""
    files: dict[str, tuple[Path, list[str]]] = {}
    path = directory / "r.npz"
    np.savez(path, signal=x, fs=FS_HZ, rpm=RPM)
    files["npz"] = (path, [])
    path = directory / "r.npy"
    np.save(path, x)
    files["npy"] = (path, ["--fs-hz", "12000", "--rpm", "1797"])
    path = directory / "r.wav"
    wavfile.write(path, int(FS_HZ), x)
    files["wav"] = (path, ["--rpm", "1797"])
    path = directory / "r.csv"
    rows = "\n".join(f"{i / FS_HZ!r},{float(v)!r}" for i, v in enumerate(x))
    path.write_text("time_s,acc\n" + rows + "\n")
    files["csv"] = (path, ["--rpm", "1797"])
    path = directory / "r.mat"
    savemat(path, {"X105_DE_time": x[:, None], "X105_FE_time": x[:, None], "X105RPM": RPM})
    files["mat"] = (path, ["--fs-hz", "12000", "--channel", "DE"])
    path = directory / "r.json"
    path.write_text(json.dumps({"samples": x.tolist(), "fs_hz": FS_HZ, "rpm": RPM}))
    files["json"] = (path, [])
    path = directory / "r.f32"
    path.write_bytes(x.tobytes())
    files["raw"] = (path, ["--fs-hz", "12000", "--rpm", "1797", "--dtype", "float32"])
    return files


def test_every_format_gives_the_same_outer_race_diagnosis(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record: np.ndarray
) -> None:
    results = {
        fmt: diagnose_json(capsys, path, *extra)
        for fmt, (path, extra) in _write_all_formats(outer_record, tmp_path).items()
    }
    reference = results["npz"]
    assert reference["verdict"] == "outer"
    assert {"confidence", "shaft_speed_hz", "band_hz", "evidence", "algorithm_version"} <= set(
        reference
    )
    for fmt, result in results.items():
        assert result == reference, fmt


def test_human_summary(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record: np.ndarray
) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ, rpm=RPM)
    code, out, _ = run(capsys, "diagnose", str(path), "--bearing", "6205", "--no-model-matching")
    assert code == 0
    assert out.startswith("rec.npz: outer (confidence ")
    assert "24000 samples at 12000 Hz" in out and "BPFO 107." in out
    # one impulse per pass: the size is a bound, the top of the JSON's interval
    _, as_json, _ = run(
        capsys, "diagnose", str(path), "--bearing", "6205", "--no-model-matching", "--json"
    )
    result = json.loads(as_json)
    bound, resolution = result["size_interval_mm"][1], result["size_resolution_mm"]
    assert result["size_below_resolution"] and result["size_interval_mm"][0] == 0.0
    assert (
        f"size not resolved: below {bound:.2f} mm (this record separates sizes >= "
        f"{resolution:.2f} mm)" in out
    )
    # every line of the evidence, the called family's first
    evidence = [ln for ln in out.splitlines() if ": expected " in ln]
    assert len(evidence) == len(result["evidence"])
    assert evidence[0].startswith("  outer x1: expected ")


def test_fs_hz_contradicting_the_file_exits_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record: np.ndarray
) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ / 2, rpm=RPM)
    code, out, err = run(
        capsys, "diagnose", str(path), "--bearing", BEARING, "--fs-hz", "12000",
        "--no-model-matching", "--json",
    )  # fmt: skip
    assert (code, out) == (2, "")
    assert "error: --fs-hz=12000 contradicts the sampling rate in the npz file (6000 Hz)" in err


def test_rpm_overrides_the_file_with_a_warning(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record: np.ndarray
) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ, rpm=RPM + 3)
    code, out, err = run(
        capsys, "diagnose", str(path), "--bearing", BEARING, "--rpm", f"{RPM:g}",
        "--no-model-matching", "--json",
    )  # fmt: skip
    assert code == 0
    assert json.loads(out)["verdict"] == "outer"
    assert f"warning: --rpm={RPM:g} overrides the speed in the npz file ({RPM + 3:g} rpm)" in err


@pytest.mark.parametrize(
    ("write", "extra", "message"),
    [
        (
            lambda p, x: np.save(p, x),
            [],
            r"the npy file does not give the sampling rate \(give --fs-hz\)",
        ),
        (
            lambda p, x: np.save(p, x),
            ["--fs-hz", "12000"],
            r"the npy file does not give the shaft speed \(give --rpm\)",
        ),
        (lambda p, x: p.write_bytes(b"PK\x03\x04 not a zip"), [], r"npz: not a readable zip"),
        (lambda p, x: np.save(p, np.zeros((10, 2))), [], r"npy: array has shape \(10, 2\)"),
    ],
    ids=["no-fs", "no-rpm", "bad-npz", "2d-npy"],
)
def test_unusable_records_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record, write, extra, message
) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / ("r.npz" if "npz" in message else "r.npy")
    write(path, outer_record)
    code, out, err = run(capsys, "diagnose", str(path), "--bearing", BEARING, *extra)
    assert (code, out) == (2, "")
    assert err.startswith("bearing-cm diagnose: error: ")
    assert re.search(message, err)


def test_missing_file_and_unknown_bearing(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, _, err = run(capsys, "diagnose", str(tmp_path / "none.npz"), "--bearing", BEARING)
    assert code == 2 and "no such file" in err
    code, _, err = run(capsys, "diagnose", str(tmp_path / "none.npz"), "--bearing", "nope")
    assert code == 2 and "unknown bearing 'nope'" in err


def test_a_record_too_short_for_the_engine_exits_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "short.npz"
    np.savez(path, signal=np.ones(10), fs=FS_HZ, rpm=RPM)
    code, _, err = run(capsys, "diagnose", str(path), "--bearing", BEARING)
    assert code == 2 and "bearing-cm diagnose: error: " in err


def test_simulated_inner_race_defect_is_diagnosed_inner(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "inner.npz"
    code, _, err = run(
        capsys, "simulate", "--bearing", "6205", "--rpm", "1797", "--load-n", "500",
        "--defect", "inner", "--size-mm", "0.5", "--duration-s", "2", "--fs-hz", "20000",
        "--out", str(path),
    )  # fmt: skip
    assert code == 0, err
    assert diagnose_json(capsys, path)["verdict"] == "inner"


@pytest.mark.slow
def test_simulate_then_diagnose_through_the_console_script(tmp_path: Path) -> None:
    """The installed ``bearing-cm``, as a user runs it (signature matching on)."""
    if not CONSOLE_SCRIPT.is_file():
        pytest.skip(f"no console script at {CONSOLE_SCRIPT}: install with `make test`")
    path = tmp_path / "outer.npz"
    simulate = [
        str(CONSOLE_SCRIPT), "simulate", "--bearing", "6205", "--rpm", "1797", "--load-n", "500",
        "--defect", "outer", "--size-mm", "0.5", "--duration-s", "2", "--fs-hz", "20000",
        "--out", str(path), "--json",
    ]  # fmt: skip
    done = subprocess.run(simulate, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["out"] == str(path)
    diagnose = [str(CONSOLE_SCRIPT), "diagnose", str(path), "--bearing", BEARING, "--json"]
    done = subprocess.run(diagnose, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["verdict"] == "outer"
    assert result["model_matching"] is True


@pytest.mark.parametrize(
    ("name", "label"),
    [("12k_DE_IR007_0_105.npz", "inner"), ("12k_DE_OR007at6_0_130.npz", "outer")],
)
def test_cwru_records_get_their_label(
    capsys: pytest.CaptureFixture[str], cwru_dir: Path, name: str, label: str
) -> None:
    result = diagnose_json(capsys, cwru_dir / name)
    assert result["verdict"] == label


def test_a_ball_set_or_a_bearings_csv_row_gives_the_catalogue_answer(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record: np.ndarray
) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ, rpm=RPM)
    reference = diagnose_json(capsys, path)
    ball_set = ["--balls", "9", "--ball-diameter-mm", "7.94", "--pitch-diameter-mm", "39.0398"]
    code, out, err = run(capsys, "diagnose", str(path), *ball_set, "--no-model-matching", "--json")
    assert code == 0, err
    by_ball_set = json.loads(out)
    assert by_ball_set["verdict"] == "outer"
    assert by_ball_set["fault_frequencies_hz"] == reference["fault_frequencies_hz"]
    csv_path = tmp_path / "bearings.csv"
    csv_path.write_text(
        "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg\n"
        "pump DE,9,7.94,39.0398,0\n"
    )
    code, out, err = run(
        capsys, "diagnose", str(path), "--bearings", str(csv_path), "--no-model-matching",
        "--json",
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["fault_frequencies_hz"] == reference["fault_frequencies_hz"]


@pytest.mark.parametrize(
    ("name", "code", "message"),
    [
        ("6205 (test rig)", 0, ""),
        ("6205", 0, ""),  # a unique prefix, as for the catalogue
        (" 6205 (TEST rig)", 0, ""),
        ("620", 2, "matches several bearings (6203 (fan end); 6205 (test rig))"),
        ("7205", 2, "unknown bearing '7205'; known: 6203 (fan end); 6205 (test rig)"),
    ],
)
def test_a_bearings_csv_row_is_named_like_a_catalogue_bearing(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    outer_record: np.ndarray,
    name: str,
    code: int,
    message: str,
) -> None:
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ, rpm=RPM)
    reference = diagnose_json(capsys, path)
    csv_path = tmp_path / "bearings.csv"
    csv_path.write_text(
        "bearing_model,balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg\n"
        "6205 (test rig),9,7.94,39.0398,0\n"
        "6203 (fan end),8,6.7462,28.4988,0\n"
    )
    got, out, err = run(
        capsys, "diagnose", str(path), "--bearings", str(csv_path), "--bearing", name,
        "--no-model-matching", "--json",
    )  # fmt: skip
    assert got == code, err
    if code == 0:
        assert json.loads(out)["fault_frequencies_hz"] == reference["fault_frequencies_hz"]
    else:
        assert f"{csv_path}: " in err and message in err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--balls", "9"], "a ball set needs --ball-diameter-mm, --pitch-diameter-mm too"),
        (
            [
                "--balls",
                "9",
                "--ball-diameter-mm",
                "7",
                "--pitch-diameter-mm",
                "39",
                "--bearing",
                "6205",
            ],
            "not both",
        ),
        (["--balls", "2", "--ball-diameter-mm", "7", "--pitch-diameter-mm", "39"], "n_balls"),
        (["--bearings", "missing.csv"], "no such file"),
        ([], "name the bearing"),
        (["--bearing", "6203"], "matches several bearings"),
    ],
)
def test_bad_geometry_arguments_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, outer_record, extra, message
) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "rec.npz"
    np.savez(path, signal=outer_record, fs=FS_HZ, rpm=RPM)
    code, _, err = run(capsys, "diagnose", str(path), *extra, "--no-model-matching")
    assert code == 2
    assert message in err
