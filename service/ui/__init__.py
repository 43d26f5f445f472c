"""The analyst's web console at ``/ui/``: fleet, point trends, record charts, upload.

Modules
-------
auth
    Sign-in with an API key, the session cookie, CSRF and same-origin checks.
repository
    The console's sessions and the fleet query (latest diagnosis per point, worst first).
plots
    Min/max reduction of waveforms and spectra to pixel columns; fault-frequency cursors.
service
    The JSON of the pages, built on the records, diagnoses, assets and bearings services.
router
    The pages, their JSON under ``/ui/api``, and ``install_console(app)``.
"""
