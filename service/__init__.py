"""bearing-cm service: the FastAPI application, SQL storage, blob storage and the CLI.

It imports ``model``, never the other way; docs/architecture.md gives the layers inside.
"""
