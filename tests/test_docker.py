"""Docker cannot run here: check that compose.yaml parses and the Dockerfile's command exists."""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCKER = ROOT / "docker"


def test_compose_has_api_and_healthy_postgres() -> None:
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    services = compose["services"]
    assert {"api", "db"} <= set(services)
    assert "healthcheck" in services["db"]
    assert services["api"]["depends_on"]["db"]["condition"] == "service_healthy"
    env = services["api"]["environment"]
    assert env["BCM_DATABASE_URL"].startswith("postgresql+psycopg://")
    volumes = " ".join(services["api"]["volumes"])
    assert "/app/data" in volumes
    assert set(compose["volumes"]) >= {"pgdata", "signals"}


def test_dockerfile_command_is_a_project_console_script() -> None:
    text = (DOCKER / "Dockerfile").read_text()
    assert re.search(r"^USER\s+(?!root)\S+", text, re.M), "the image must not run as root"
    assert len(re.findall(r"^FROM\s", text, re.M)) >= 2, "multi-stage build expected"
    cmd = re.search(r"^CMD\s+(\[.*\])", text, re.M)
    assert cmd, "Dockerfile has no exec-form CMD"
    argv = [a.strip().strip('"') for a in cmd.group(1).strip("[]").split(",")]
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert argv[0] in scripts
    module, func = scripts[argv[0]].split(":")
    from service.cli import build_parser

    parsed = build_parser().parse_args(argv[1:])
    assert parsed.command == "serve"
    assert module == "service.cli" and func == "main"
    # every path the image copies exists in the project
    for line in re.findall(r"^COPY\s+(?!--from)(.+)$", text, re.M):
        *sources, _dest = shlex.split(line)
        for source in sources:
            if not source.startswith("--"):
                assert (ROOT / source).exists(), source
