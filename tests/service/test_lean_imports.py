"""The API process loads only what serving needs: the heavy optional libraries come later."""

from __future__ import annotations

import subprocess
import sys

# ~65 MiB (numba: only to simulate), ~30 MiB (matplotlib: the PNG route), h5py (MAT v7.3)
_LAZY = ("numba", "matplotlib", "h5py")


def test_app_starts_without_numba_matplotlib_or_h5py(tmp_path) -> None:
    code = (
        "import sys\n"
        "from service.config import Settings\n"
        "from service.main import create_app\n"
        f"url = 'sqlite:///{tmp_path}/lean.db'\n"
        f"create_app(Settings(database_url=url, data_dir='{tmp_path}'))\n"
        f"print(sorted(m for m in {_LAZY!r} if m in sys.modules))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert result.stdout.strip() == "[]", result.stdout + result.stderr
