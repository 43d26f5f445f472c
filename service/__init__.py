"""bearing-cm service: the FastAPI application, SQL storage, blob storage and the CLI.

Imports flow one way: ``service`` -> ``model``.
"""
