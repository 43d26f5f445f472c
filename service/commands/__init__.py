"""Subcommands of ``bearing-cm`` that register themselves (``register(subparsers)``)."""
