"""Diagnosis: from measured evidence (and simulated signatures) to a verdict.

Modules
-------
result
    ``Diagnosis`` (frozen, ``to_dict()`` JSON-safe), ``EvidenceLine``,
    ``ALGORITHM_VERSION``.
classify
    ``diagnose``: runs the pipeline (speed, bands, evidence, matching) and decides.
signatures, match, sizing
    Simulator-predicted signature library, the match score per hypothesis and
    the size estimate (owned by the signature work; see their docstrings).
"""

from model.diagnosis.classify import diagnose
from model.diagnosis.result import ALGORITHM_VERSION, VERDICTS, Diagnosis, EvidenceLine

__all__ = ["ALGORITHM_VERSION", "VERDICTS", "Diagnosis", "EvidenceLine", "diagnose"]
