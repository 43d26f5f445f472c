"""Simulator-predicted envelope signatures of localised bearing defects.

For one bearing, speed and radial load the Hertzian simulator of ``model.bearing``
runs an outer-race, an inner-race and a ball defect over a grid of defect lengths,
plus the healthy bearing; each defective run is reduced to a scale-free pattern that
a housing accelerometer can check (harmonic ratios and sideband/carrier ratios of the
squared envelope), a ``Signature``. ``model.diagnosis.match`` scores measured evidence
against them. With the load unknown the library is built at 1, 3 and 10 % of the
static rating C_0 (ISO 76) and matching marginalises over them.

Modules
-------
library
    ``Signature``, ``SignatureLibrary`` (JSON-safe ``to_dict``/``from_dict``) and the
    ``SignatureStore`` protocol of a persistent cache.
keys
    Speed nodes (``speed_node_hz``: ``2^(k/8)`` Hz, the patterns being read in shaft
    orders) and cache keys (``node_key``, ``library_key``).
cache
    The in-memory LRUs and their counters.
build
    ``build_signature_library``: memory, then store, then simulation of the node.
simulate
    The batched simulator runs of one node.
pattern
    A simulated response reduced to its envelope pattern.

References
----------
Patil M.S. et al., "A theoretical model to predict the effect of localized defect on
vibrations associated with ball bearing", Int. J. Mech. Sci. 52 (2010) 1193-1201.
Sawalhi N., Randall R.B., "Vibration response of spalled rolling element bearings",
MSSP 25 (2011) 846-870.
"""

from model.diagnosis.signatures.build import build_signature_library, default_loads_n
from model.diagnosis.signatures.cache import clear_signature_cache, signature_cache_info
from model.diagnosis.signatures.keys import (
    MIN_SHAFT_SPEED_HZ,
    SPEED_NODES_PER_OCTAVE,
    library_key,
    node_key,
    speed_node_hz,
)
from model.diagnosis.signatures.library import (
    DEFAULT_SIZES_MM,
    DEFECT_DEPTH_M,
    HYPOTHESES,
    N_HARMONICS,
    SIGNATURE_VERSION,
    Signature,
    SignatureLibrary,
    SignatureStore,
)

__all__ = [
    "DEFAULT_SIZES_MM",
    "DEFECT_DEPTH_M",
    "HYPOTHESES",
    "MIN_SHAFT_SPEED_HZ",
    "N_HARMONICS",
    "SIGNATURE_VERSION",
    "SPEED_NODES_PER_OCTAVE",
    "Signature",
    "SignatureLibrary",
    "SignatureStore",
    "build_signature_library",
    "clear_signature_cache",
    "default_loads_n",
    "library_key",
    "node_key",
    "signature_cache_info",
    "speed_node_hz",
]
