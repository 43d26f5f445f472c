"""``bearing-cm simulate``: the summary, the npz it writes, and its argument errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from service.cli import main
from service.readers import decode_samples

BASE = ["simulate", "--rpm", "1797", "--load-n", "500", "--duration-s", "0.25", "--fs-hz", "12000"]
OUTER = [*BASE, "--bearing", "6205-2rs  jem skf", "--defect", "outer", "--size-mm", "0.5"]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_summary_has_the_fault_frequencies_and_lines(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = run(capsys, *OUTER, "--json")
    assert code == 0
    summary = json.loads(out)
    assert summary["bearing"] == "6205-2RS JEM SKF"
    assert (summary["fs_hz"], summary["n_samples"]) == (12000.0, 3000)
    bpfo = summary["fault_frequencies_hz"]["bpfo"]
    assert bpfo == pytest.approx(107.36, rel=2e-3)  # CWRU's 3.5848 x 29.95 Hz
    assert summary["elapsed_s"] > 0
    # The outer-race defect shows in the envelope at BPFO harmonics (4 Hz bins).
    top = summary["envelope_lines"][0]["frequency_hz"]
    assert abs(top / bpfo - round(top / bpfo)) * bpfo < 8.0
    assert {"spectral_lines", "defect", "rms_acceleration_m_s2"} <= set(summary)


def test_out_writes_an_npz_the_readers_decode(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "sim" / "outer.npz"
    code, out, _ = run(capsys, *OUTER, "--position-deg", "30", "--out", str(path))
    assert code == 0
    assert f"written to {path}" in out and "BPFO 107.36 Hz" in out
    record = decode_samples(path)
    assert (record.fs_hz, record.rpm, record.n_samples) == (12000.0, 1797.0, 3000)
    with np.load(path, allow_pickle=False) as npz:
        np.testing.assert_array_equal(npz["signal"], npz["x"])
        np.testing.assert_array_equal(record.samples, npz["x"])
        assert npz["y"].shape == (3000,) and float(npz["load_n"]) == 500.0
    assert not list(path.parent.glob("*.tmp"))


def test_healthy_bearing_needs_no_size(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, *BASE, "--bearing", "6305", "--defect", "none")
    assert code == 0
    assert out.startswith("6305 (Patil 2010): healthy bearing")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--bearing", "6999 XYZ"], r"argument --bearing: unknown bearing '6999 XYZ'; known: "),
        (["--bearing", "62"], r"'62' matches several bearings"),
        (["--bearing", "6205", "--rpm", "-5"], r"argument --rpm: must be > 0, got -5"),
        (["--bearing", "6205", "--fs-hz", "fast"], r"argument --fs-hz: expected a number"),
        (["--bearing", "6205", "--defect", "cage"], r"argument --defect: invalid choice"),
        (["--bearing", "6205", "--position-deg", "nan"], r"--position-deg: must be finite"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(
    capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    argv = [*BASE, "--defect", "outer", "--size-mm", "1", *extra]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert re.search(message, capsys.readouterr().err)


def test_missing_size_and_bad_out_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, *BASE, "--bearing", "6205", "--defect", "inner")
    assert (code, out) == (2, "")
    assert "bearing-cm simulate: error: --size-mm is required with --defect inner" in err
    code, _, err = run(capsys, *OUTER, "--out", "record.csv")
    assert code == 2 and "--out must name an .npz file, got 'record.csv'" in err


def test_model_rejections_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    # A defect longer than the raceway can hold is the model's to refuse.
    code, _, err = run(capsys, *OUTER[:-1], "500")
    assert code == 2
    assert err.startswith("bearing-cm simulate: error: ")
