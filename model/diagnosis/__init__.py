"""Diagnosis: from measured evidence (and simulated signatures) to a verdict.

Modules
-------
result
    ``Diagnosis`` (frozen, ``to_dict()`` JSON-safe), ``EvidenceLine``,
    ``ALGORITHM_VERSION``.
classify
    ``diagnose``: runs the pipeline (speed, bands, evidence, matching) and decides.
calibration
    The confidence: a logistic model fitted on a simulated bank.
signatures
    The simulator-predicted signature library (a package, one module per job).
match
    The match score of each hypothesis against a library.
entry_exit, sizing
    The entry-to-exit delay of the ball passes and the defect size from it.
"""

from model.diagnosis.classify import diagnose
from model.diagnosis.result import ALGORITHM_VERSION, VERDICTS, Diagnosis, EvidenceLine

__all__ = ["ALGORITHM_VERSION", "VERDICTS", "Diagnosis", "EvidenceLine", "diagnose"]
