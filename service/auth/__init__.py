"""API keys and the authentication dependencies.

Modules
-------
tokens
    Generating a key, its visible prefix and its SHA-256 hash (the only form stored).
repository
    The ``select()``s over organizations and API keys.
service
    Creating organizations and keys, checking a presented key, the first-run bootstrap.
deps
    ``Principal`` and the ``ReadPrincipal`` / ``WritePrincipal`` route dependencies.
"""
