"""The API process loads only what serving needs: the heavy optional libraries come later.

Every module the server imports before it forks its diagnosis workers is one copy for
all of them; every module a warm diagnosis imports afterwards is one copy per worker.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

# ~65 MiB (numba: only to simulate), ~30 MiB (matplotlib: the PNG route), h5py (MAT v7.3);
# ~45 MiB (scipy.signal, scipy.stats and scipy.optimize: the calibration fit; a library
# build solves its contacts with model._lean's root finder, not scipy.optimize's)
_LAZY = (
    "numba",
    "matplotlib",
    "h5py",
    "scipy.signal",
    "scipy.stats",
    "scipy.optimize",
    "model.diagnosis.signatures.simulate",
)


def _run(code: str) -> str:
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout.strip().splitlines()[-1]


def test_app_starts_without_the_simulator_or_the_heavy_libraries(tmp_path) -> None:
    loaded = _run(
        f"""
        import sys
        from service.config import Settings
        from service.main import create_app
        url = 'sqlite:///{tmp_path}/lean.db'
        create_app(Settings(database_url=url, data_dir='{tmp_path}'))
        print(sorted(m for m in {_LAZY!r} if m in sys.modules))
        """
    )
    assert loaded == "[]"


_DIAGNOSE = """
    import sys
    import numpy as np
    import service.main
    from model.bearing import get_bearing
    from model.diagnosis import diagnose
    from service.evaluation.signature_store import DirectorySignatureStore

    fs, fr = 12_000.0, 29.95
    rng = np.random.default_rng(3)
    t = np.arange(int(10 * fs)) / fs
    x = 0.2 * np.sin(2 * np.pi * fr * t) + rng.normal(0.0, 0.5, t.size)
    result = diagnose(
        x, fs_hz=fs, geometry=get_bearing("6205"), shaft_speed_hz=fr,
        signature_store=DirectorySignatureStore({directory!r}),
    )
    print(result.verdict)
    print(sorted(m for m in {lazy!r} if m in sys.modules))
"""


def test_a_warm_diagnosis_loads_neither_the_simulator_nor_scipy_signal(tmp_path) -> None:
    directory = str(tmp_path / "signatures")
    # the first diagnosis builds the library: the simulator and numba come in, neither
    # scipy.signal nor scipy.optimize (a bearing's first record waits for every module
    # it imports) ...
    built = _run(_DIAGNOSE.format(directory=directory, lazy=_LAZY))
    assert built == str(["model.diagnosis.signatures.simulate", "numba"])
    # ... the next, in a fresh process, reads it and runs on scipy.special/fft/ndimage
    assert _run(_DIAGNOSE.format(directory=directory, lazy=_LAZY)) == "[]"
