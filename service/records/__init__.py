"""Records: ingest (stream, decode, validate, store durably, diagnose), read, list.

Modules
-------
upload
    The body of ``POST /v1/records`` streamed to a temporary file under the size limit
    (raw bodies) or parsed as multipart with the same limit.
schemas
    Metadata (query parameters, form fields or JSON fields) and response bodies.
repository
    The ``select()``s, keyset pagination included.
service
    The ingest path and the read side.
router
    The endpoints.
"""
