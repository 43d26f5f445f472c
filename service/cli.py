"""The ``bearing-cm`` command line: serve, migrate, and the science commands."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

Command = Callable[[argparse.Namespace], int]


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from service.config import get_settings
    from service.db import migrate
    from service.malloc import limit_arenas

    limit_arenas()  # before uvicorn's and AnyIO's threads exist (see service.malloc)
    settings = get_settings()
    migrate(settings.database_url)
    _bootstrap(settings.database_url, host=args.host, port=args.port)
    uvicorn.run(
        "service.main:create_app",
        factory=True,
        host=args.host,
        port=args.port,
        workers=args.workers,
        log_level=settings.log_level,
        timeout_keep_alive=settings.keep_alive_s,
        http="service.server:TimedHttpToolsProtocol",
    )
    return 0


def _bootstrap(url: str, *, host: str, port: int) -> None:
    """First run on an empty database: a default organization and a write key, printed once."""
    from service.auth.service import bootstrap
    from service.db import make_engine

    engine = make_engine(url)
    try:
        created = bootstrap(engine)
    finally:
        engine.dispose()
    if created is not None:
        # stdout only, never a logger: the key exists nowhere else
        print(
            f"bearing-cm: first run, created organization {created.organization_name!r} "
            f"and a write API key (shown once, keep it):\n\n    {created.token}\n\n"
            f"    curl -H 'Authorization: Bearer {created.token}' "
            f"http://{host}:{port}/v1/bearings\n",
            flush=True,
        )


def _migrate(args: argparse.Namespace) -> int:
    from service.config import get_settings
    from service.db import downgrade, migrate

    url = get_settings().database_url
    if args.downgrade:
        downgrade(url, args.revision or "base")
    else:
        migrate(url, args.revision or "head")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bearing-cm", description="Condition monitoring of rolling-element bearings."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="migrate the database and start the API")
    serve.add_argument("--host", default="127.0.0.1")
    serve.add_argument("--port", type=int, default=8000)
    serve.add_argument("--workers", type=int, default=1)
    serve.set_defaults(func=_serve)

    mig = sub.add_parser("migrate", help="upgrade (or downgrade) the database schema")
    mig.add_argument("--revision", default=None)
    mig.add_argument("--downgrade", action="store_true")
    mig.set_defaults(func=_migrate)

    for module_name in _COMMAND_MODULES:
        importlib.import_module(module_name).register(sub)
    return parser


# Modules that add their own subcommand with ``register(subparsers)``.
_COMMAND_MODULES: tuple[str, ...] = (
    "service.commands.keys",
    "service.commands.blobs",
    "service.commands.evaluate",
    "service.commands.dataset",
    "service.commands.simulate",
    "service.commands.diagnose",
    "service.commands.calibrate",
)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Command = args.func
    return func(args)


if __name__ == "__main__":
    sys.exit(main())
