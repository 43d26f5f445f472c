"""``build_signature_library``: the library of one bearing, speed and load, cached.

A miss simulates the speed node once (``simulate``), a hit in the persistent store
skips that; what a record is matched against is the node's view at its speed.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import replace

from model import _validate as check
from model.bearing.geometry import BearingGeometry
from model.bearing.rating import static_load_rating_n
from model.diagnosis.signatures.cache import (
    _CACHE,
    _CACHE_LOCK,
    _NODES,
    _STATS,
    _from_store,
    _key_lock,
    _memory_get,
    _remember,
)
from model.diagnosis.signatures.keys import (
    LOAD_BIN_REL,
    SPEED_BIN_REL,
    _check_sizes,
    _log_bin,
    library_key,
    node_key,
    speed_node_hz,
)
from model.diagnosis.signatures.library import SignatureLibrary, SignatureStore
from model.errors import ParameterError

# Loads used when the record's load is unknown, as fractions of C_0.
DEFAULT_LOAD_FRACTIONS_OF_C0 = (0.01, 0.03, 0.1)


def default_loads_n(geometry: BearingGeometry) -> tuple[float, ...]:
    """The radial loads (N) simulated when the record's load is unknown: 1, 3, 10 % of C_0."""
    c0 = static_load_rating_n(geometry)
    return tuple(round(f * c0, 1) for f in DEFAULT_LOAD_FRACTIONS_OF_C0)


def build_signature_library(
    geometry: BearingGeometry,
    *,
    shaft_speed_hz: float,
    load_n: float | None = None,
    sizes_mm: Sequence[float] | None = None,
    store: SignatureStore | None = None,
) -> SignatureLibrary:
    """Signature library of one bearing at one speed and load (cached).

    Parameters
    ----------
    geometry : BearingGeometry
        The bearing.
    shaft_speed_hz : float
        Refined shaft speed, Hz, >= ``SPEED_FLOOR_MARGIN * MIN_SHAFT_SPEED_HZ``.
        Served by the nearest speed node (:func:`speed_node_hz`).
    load_n : float or None, default None
        Radial load, N, > 0. ``None`` (unknown): simulated at
        :func:`default_loads_n` (1, 3 and 10 % of C_0) and matched over all three.
    sizes_mm : sequence of float, optional
        Defect lengths, mm, strictly increasing, in (0, 20]. Default
        :data:`DEFAULT_SIZES_MM` (0.1-3 mm).
    store : SignatureStore, optional
        Persistent cache of the speed nodes, consulted on an in-memory miss and fed
        after a build.

    Returns
    -------
    SignatureLibrary
        At the centre of the speed's 1 % bin: the node's signatures, their
        entry-to-exit times rescaled to that speed.

    Raises
    ------
    ParameterError
        For an invalid argument.
    SimulationError
        When the simulator fails.

    Notes
    -----
    One call of ``model.bearing.simulate_batch`` per chunk simulates, per load, the
    healthy bearing and every (hypothesis, size) at the node speed
    (``benchmarks/bench_signatures.py``).
    """
    check.instance("geometry", geometry, BearingGeometry)
    speed = check.positive("shaft_speed_hz", shaft_speed_hz)
    if load_n is not None:
        check.positive("load_n", load_n)
    sizes = _check_sizes(sizes_mm)
    if store is not None and not isinstance(store, SignatureStore):
        raise ParameterError(f"store must implement get(key) and put(key, value), got {store!r}")
    nkey = node_key(geometry, shaft_speed_hz=speed, load_n=load_n, sizes_mm=sizes)
    key = library_key(geometry, shaft_speed_hz=speed, load_n=load_n, sizes_mm=sizes)
    cached = _memory_get(_CACHE, key)
    if cached is not None:
        return cached
    node = _memory_get(_NODES, nkey, count=False)
    if node is None:
        # One build per node at a time: concurrent requests for the same node
        # (worker threads of the service) wait for the first instead of simulating too.
        with _key_lock(nkey):
            node = _memory_get(_NODES, nkey, count=False)
            if node is None:
                node = _build_node(geometry, nkey, speed_node_hz(speed), load_n, sizes, store)
    view = _view(node, key, _log_bin(speed, SPEED_BIN_REL))
    return _remember(_CACHE, key, view)


def _build_node(
    geometry: BearingGeometry,
    key: str,
    node_hz: float,
    load_n: float | None,
    sizes: tuple[float, ...],
    store: SignatureStore | None,
) -> SignatureLibrary:
    building = getattr(store, "building", None)
    with building(key) if callable(building) else contextlib.nullcontext():
        library = _from_store(store, key) if store is not None else None
        if library is not None:
            with _CACHE_LOCK:
                _STATS["store_hits"] += 1
        else:
            load_bin = None if load_n is None else _log_bin(float(load_n), LOAD_BIN_REL)
            loads = default_loads_n(geometry) if load_bin is None else (round(load_bin, 3),)
            # here, not at the top: the simulator brings numba and its compiled kernel,
            # which only a process that builds loads
            from model.diagnosis.signatures.simulate import simulate_signatures

            signatures = simulate_signatures(geometry, node_hz, loads, sizes)
            with _CACHE_LOCK:
                _STATS["simulations"] += 1
            library = SignatureLibrary(
                key=key,
                bearing_name=geometry.name,
                shaft_speed_hz=node_hz,
                load_n=load_bin,
                loads_n=loads,
                signatures=signatures,
            )
            if store is not None:
                store.put(key, library.to_dict())
    return _remember(_NODES, key, library)


def _view(node: SignatureLibrary, key: str, shaft_speed_hz: float) -> SignatureLibrary:
    """The node's signatures at ``shaft_speed_hz``: only the entry-to-exit time, L / v_rel
    with v_rel proportional to the speed, is not an order and is rescaled."""
    scale = node.shaft_speed_hz / shaft_speed_hz
    return SignatureLibrary(
        key=key,
        bearing_name=node.bearing_name,
        shaft_speed_hz=shaft_speed_hz,
        load_n=node.load_n,
        loads_n=node.loads_n,
        signatures=tuple(
            replace(s, pulse_duration_s=s.pulse_duration_s * scale) for s in node.signatures
        ),
    )
