"""Vulnerability audit of the installed dependency set (pip-audit, PyPI advisory data).

Runs when the package index is reachable and skips, saying why, when it is not.
"""

from __future__ import annotations

import importlib.metadata
import json
import re
import subprocess
import sys
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

PYPI = "https://pypi.org/pypi"

# Known advisories accepted for now, each with the reason. Key: (package, advisory id).
ACCEPTED: dict[tuple[str, str], str] = {}

# Packages that pip-audit cannot look up on an index because they are not published there.
UNPUBLISHED = {"bearing-cm"}


def _index_reachable() -> bool:
    try:
        with urllib.request.urlopen(f"{PYPI}/pip/json", timeout=10) as response:
            return bool(response.status == 200)
    except (urllib.error.URLError, TimeoutError, OSError):
        return False


def _installed() -> dict[str, str]:
    return {
        re.sub(r"[-_.]+", "-", dist.metadata["Name"]).lower(): dist.version
        for dist in importlib.metadata.distributions()
    }


def _pip_audit() -> dict[str, Any]:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip_audit",
            "--local",
            "--skip-editable",
            "--format",
            "json",
            "--progress-spinner",
            "off",
            "--timeout",
            "30",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    # exit 1 means vulnerabilities were found; the JSON is on stdout either way
    assert result.returncode in (0, 1), result.stderr
    return dict(json.loads(result.stdout))


def _latest_release_advisories(name: str) -> tuple[str | None, list[dict[str, Any]]]:
    """The latest version of ``name`` on the index and the advisories that affect it."""
    try:
        with urllib.request.urlopen(f"{PYPI}/{name}/json", timeout=30) as response:
            data = json.load(response)
    except urllib.error.HTTPError:
        return None, []
    vulns = [v for v in data.get("vulnerabilities") or [] if not v.get("withdrawn")]
    return str(data["info"]["version"]), vulns


def _unexplained(found: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    return [(pkg, ver, vid) for pkg, ver, vid in found if (pkg, vid) not in ACCEPTED]


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_installed_dependencies_have_no_known_vulnerabilities() -> None:
    if not _index_reachable():
        pytest.skip("the package index (PyPI JSON API) is not reachable: no audit possible")
    report = _pip_audit()
    deps = report["dependencies"]
    audited = [d for d in deps if "skip_reason" not in d]
    found = [(d["name"], d["version"], v["id"]) for d in audited for v in d.get("vulns", [])]
    print(f"pip-audit: {len(audited)} of {len(deps)} dependencies audited, {len(found)} advisories")
    assert _unexplained(found) == []

    # pip-audit asks the index for each installed *release*; an index that only serves the
    # project pages skips them all. Those pages still carry the advisories of the latest
    # release, which is an audit for every package installed at its latest version.
    skipped = {d["name"]: d for d in deps if "skip_reason" in d and d["name"] not in UNPUBLISHED}
    installed = _installed()
    with ThreadPoolExecutor(max_workers=8) as pool:
        latest = dict(zip(skipped, pool.map(_latest_release_advisories, skipped), strict=True))
    covered, behind = [], []
    for name, (version, vulns) in latest.items():
        if version is not None and version == installed.get(name):
            covered.append(name)
            found += [(name, version, str(v["id"])) for v in vulns]
        else:
            behind.append(f"{name} {installed.get(name)} (latest {version})")
    print(
        f"latest-release advisories: {len(covered)} more packages audited, "
        f"{len(found)} advisories in all; not auditable here: {', '.join(behind) or 'none'}"
    )
    assert _unexplained(found) == []
    if not audited and not covered:
        pytest.skip("the index answered no advisory data for any installed dependency")
