"""The decoding child's entry point: ``_isolated.main`` with the decoder table.

Kept apart from ``_isolated`` so that the decoders (the MAT one runs HDF5 files through
``_isolated``) and the child's main do not import each other.
"""

from __future__ import annotations

from service.readers import _isolated
from service.readers._decoders import DECODERS


def main(argv: list[str]) -> int:
    """Decode the one record of stdin to stdout (``_isolated.main``)."""
    return _isolated.main(argv, DECODERS)
