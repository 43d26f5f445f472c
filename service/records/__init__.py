"""Records: the stored accelerometer recordings, read and listed.

Storing an upload is ``service.ingest``; a record with its diagnosis is
``service.diagnoses``.

Modules
-------
upload
    The body of ``POST /v1/records`` streamed to a temporary file under the size limit
    (raw bodies) or parsed as multipart with the same limit.
schemas
    Metadata (query parameters, form fields or JSON fields) and the record's read form.
repository
    The ``select()``s over records.
service
    Look a record up, list a page, find its samples.
router
    The endpoints of ``/v1/records`` (upload, read, list, samples).
"""
