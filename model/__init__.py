"""bearing-cm science: bearing physics, signal analysis and diagnosis.

Pure numerics: this package imports only the standard library, numpy and scipy
(plus numba for the simulator kernel). Nothing here knows the service exists.

Subpackages
-----------
bearing
    Geometry and catalogue, kinematics (fault frequencies), Hertzian contact,
    the Patil et al. (2010) 2-DOF dynamics and the batched simulator.
signal
    Spectra, envelope, fast kurtogram, peak search, speed refinement.
diagnosis
    Signature library, matching, classification, sizing, the ``Diagnosis`` result.
"""

from model.errors import ModelError, ParameterError, SimulationError

__all__ = ["ModelError", "ParameterError", "SimulationError"]
