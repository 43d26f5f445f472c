"""The worker processes that run diagnoses and simulations.

A diagnosis holds the GIL most of its time, so threads cannot run more than about one
core's worth of them; and a signature-library build loads numba (~65 MiB) and the
simulator. Both therefore run in ``BCM_DIAGNOSIS_WORKERS`` worker processes and the
server keeps only HTTP, SQL and the blobs.

Start: the workers are forked from the server when the application starts, while it runs
no other Python thread (uvicorn's event loop is in the main thread): they share its
imported pages copy-on-write and cost ~18 MiB each on top (a separately started
interpreter costs ~100 MiB more). With the fork context, ``ProcessPoolExecutor`` launches
every worker on its first submit, before its manager thread exists: a no-op is submitted
at start. A process that already runs threads must not fork (a lock a thread holds, e.g.
one of SQLite's, stays locked in the child forever), so a pool built later (after a
worker died, or when the lifespan runs in a thread, as in ``TestClient``) uses the
forkserver start method with the service modules preloaded.

A worker that dies (kill -9, the OOM killer) breaks the whole executor: every task in
flight on it fails with :class:`WorkerFailed` (503; an ingest keeps its record and gives
its diagnosis back to the queue, ``service.diagnoses.queue``, which bounds the attempts),
and the next task runs on a new pool. Work is never retried here: the task in flight may
be the one that exhausted the memory.

A worker reads the record's blob itself (only the path is pickled) and reaches the
signature libraries through its own engine on the service's database. A library it does
not find is built in a process forked from the worker for that diagnosis, so numba never
stays resident; it is committed as soon as it is built, with ``INSERT ... ON CONFLICT DO
NOTHING``, so two workers that build the same one store it once. A simulation request
runs the same way (``call_isolated``), in a process of its own. A worker exits within a
second of its parent: no orphan outlives a killed server.
"""

from __future__ import annotations

import gc
import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from sqlalchemy import Engine

from model.diagnosis import ALGORITHM_VERSION
from model.diagnosis import Diagnosis as ModelDiagnosis
from model.signal.source import BlockSource
from service.db import make_engine, session_scope
from service.diagnoses.repository import SignatureLibraryStore
from service.errors import ServiceUnavailable
from service.malloc import give_back_memory
from service.settle import Settled, diagnose_settled
from service.storage.npy_blocks import NpyBlocks

logger = logging.getLogger("bearing_cm.workers")

T = TypeVar("T")

# What a forkserver loads once, so that its workers start with the model imported.
_PRELOAD = ["service.workers"]
# How often a worker checks that its parent is still alive, s.
_PARENT_POLL_S = 0.5


class WorkerFailed(ServiceUnavailable):
    """A worker process died while it ran the task (killed, out of memory)."""

    def __init__(self, detail: str) -> None:
        # the one argument: it also travels back pickled from a worker
        super().__init__(detail, headers={"Retry-After": "1"})


class _LibraryMissing(Exception):
    """The signature library a diagnosis needs is not stored yet."""


@dataclass(frozen=True)
class DiagnosisTask:
    """One diagnosis: where the samples are and what ``diagnose`` needs besides them."""

    blob_path: str
    inputs: Settled
    model_matching: bool

    def run(self, samples: np.ndarray | BlockSource, store: Any) -> ModelDiagnosis:
        """Diagnose ``samples`` (the blob's) with the signature libraries of ``store``."""
        return diagnose_settled(
            samples, self.inputs, model_matching=self.model_matching, signature_store=store
        )


# --- the worker side -------------------------------------------------------------------

_worker_engine: Engine | None = None


class _CommittingStore:
    """The signature-library table through the worker's own engine, a transaction a call;
    unless ``build``, a missing library raises ``_LibraryMissing`` instead of being built."""

    def __init__(self, engine: Engine, *, build: bool) -> None:
        self._engine = engine
        self._build = build

    def get(self, key: str) -> dict[str, Any] | None:
        with session_scope(self._engine) as session:
            value = SignatureLibraryStore(session, algorithm_version=ALGORITHM_VERSION).get(key)
        if value is None and not self._build:
            raise _LibraryMissing(key)
        return value

    def put(self, key: str, value: dict[str, Any]) -> None:
        with session_scope(self._engine) as session:
            SignatureLibraryStore(session, algorithm_version=ALGORITHM_VERSION).put(key, value)


def _init_worker(database_url: str) -> None:
    global _worker_engine
    if _worker_engine is not None:  # a builder forked from a worker (see _diagnose_blob)
        _worker_engine.dispose(close=False)
    # A forked worker inherits the server's handlers: uvicorn's would shut the server
    # down for a signal sent to a worker. Ctrl-C reaches the whole process group; the
    # server then stops the pool itself.
    signal.set_wakeup_fd(-1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # never the server's engine or its pooled connections: a new one, connected lazily
    _worker_engine = make_engine(database_url)
    parent = os.getppid()
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()


def _exit_with_parent(parent: int) -> None:
    # The task queue's pipe stays open in the other workers, so a worker whose server
    # was killed would wait on it forever.
    while os.getppid() == parent:
        time.sleep(_PARENT_POLL_S)
    os._exit(0)


def _diagnose_here(task: DiagnosisTask, *, build: bool) -> ModelDiagnosis:
    assert _worker_engine is not None, "not a worker process"
    store = _CommittingStore(_worker_engine, build=build)
    return task.run(NpyBlocks(task.blob_path), store)


def _diagnose_building(task: DiagnosisTask) -> ModelDiagnosis:
    return _diagnose_here(task, build=True)


def _diagnose_blob(task: DiagnosisTask) -> ModelDiagnosis:
    try:
        try:
            return _diagnose_here(task, build=False)
        except _LibraryMissing:
            # Building a library loads numba and the simulator, ~140 MiB that would stay
            # in this worker for good: a process forked for the build takes them along
            # when it exits (a worker may fork: its only other Python thread is the
            # parent watch). The library is stored: the next diagnosis finds it.
            assert _worker_engine is not None
            url = _worker_engine.url.render_as_string(hide_password=False)
            return _in_child(
                _diagnose_building,
                task,
                what="building the signature library for this diagnosis",
                initializer=_init_worker,
                initargs=(url,),
            )
    finally:
        give_back_memory()


def _in_child(
    fn: Callable[..., T],
    *args: Any,
    what: str,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
) -> T:
    """``fn(*args)`` in a one-shot process forked from this one; what it loads goes with it."""
    with ProcessPoolExecutor(
        max_workers=1,
        mp_context=multiprocessing.get_context("fork"),
        initializer=initializer,
        initargs=initargs,
    ) as child:
        try:
            return child.submit(fn, *args).result()
        except BrokenProcessPool as exc:
            raise WorkerFailed(
                f"the process {what} died (killed, or out of memory); retry the request"
            ) from exc


def _call(fn: Callable[..., T], args: tuple[Any, ...], kwargs: dict[str, Any]) -> T:
    try:
        return fn(*args, **kwargs)
    finally:
        give_back_memory()


def _call_isolated(fn: Callable[..., T], args: tuple[Any, ...], kwargs: dict[str, Any]) -> T:
    return _in_child(_call, fn, args, kwargs, what="running this task")


def _ready() -> int:
    return os.getpid()


# --- the server side -------------------------------------------------------------------


class WorkerPool:
    """``workers`` processes that run diagnoses and simulations for the request threads."""

    def __init__(self, *, workers: int, database_url: str) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._database_url = database_url
        self._lock = threading.Lock()
        self._executor: ProcessPoolExecutor | None = None
        self.start_method: str | None = None
        self.rebuilds = 0

    def start(self) -> None:
        """Launch the workers now (in the app's startup, before any thread runs)."""
        # The cyclic collector writes to the header of every object it visits: in a
        # forked worker (or in the server after the fork) a collection would copy
        # every page of the inherited objects. Frozen, they are never visited again.
        # Measured: the server and 2 workers 34 MiB (PSS) smaller after 2,000 GETs.
        gc.collect()
        gc.freeze()
        executor = self._current()
        executor.submit(_ready).result()

    def _current(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._executor is None:
                self._executor = self._new_executor()
            return self._executor

    def _new_executor(self) -> ProcessPoolExecutor:
        if threading.active_count() == 1:
            context = multiprocessing.get_context("fork")
        else:
            context = multiprocessing.get_context("forkserver")
            context.set_forkserver_preload(_PRELOAD)
        self.start_method = context.get_start_method()
        logger.info("starting %d diagnosis workers (%s)", self.workers, self.start_method)
        return ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=context,
            initializer=_init_worker,
            initargs=(self._database_url,),
        )

    def _replace(self, broken: ProcessPoolExecutor) -> None:
        with self._lock:
            if self._executor is broken:
                logger.error("a diagnosis worker died; starting a new pool")
                broken.shutdown(wait=False, cancel_futures=True)
                self._executor = None
                self.rebuilds += 1

    def _submit(self, fn: Callable[..., Any], *args: Any) -> tuple[ProcessPoolExecutor, Future]:
        for _ in range(3):
            executor = self._current()
            try:
                return executor, executor.submit(fn, *args)
            except BrokenProcessPool:
                # broken while idle: nothing of this task ran yet, a new pool takes it
                self._replace(executor)
            except RuntimeError:
                # shut down by another thread's _replace between _current and submit
                continue
        raise WorkerFailed("the diagnosis workers cannot be started; retry later")

    def _result(self, fn: Callable[..., T], *args: Any) -> T:
        executor, future = self._submit(fn, *args)
        try:
            result: T = future.result()
        except BrokenProcessPool as exc:
            self._replace(executor)
            raise WorkerFailed(
                "the worker process running this diagnosis died (killed, or out of "
                "memory); nothing was stored by it, retry the request"
            ) from exc
        return result

    def diagnose(self, task: DiagnosisTask) -> ModelDiagnosis:
        """Run ``task`` in a worker; raises what ``diagnose`` raised, or WorkerFailed."""
        return self._result(_diagnose_blob, task)

    def call(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``fn(*args, **kwargs)`` in a worker (``fn`` and its arguments must pickle)."""
        return self._result(_call, fn, args, kwargs)

    def call_isolated(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``fn(*args, **kwargs)`` in a process forked from a worker for this call alone.

        For a task that loads what a worker should not keep (numba and the compiled
        simulator: some 70 MiB): it leaves with that process.
        """
        return self._result(_call_isolated, fn, args, kwargs)

    def pids(self) -> list[int]:
        """The worker processes' ids (for tests and operators)."""
        executor = self._executor
        processes = getattr(executor, "_processes", None) or {}
        return sorted(int(pid) for pid in processes)

    def shutdown(self) -> None:
        """Stop the workers (a task in flight is finished first)."""
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)


def run_call(pool: WorkerPool | None, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` in a worker of ``pool``, or here when there is no pool."""
    if pool is None:
        return fn(*args, **kwargs)
    return pool.call(fn, *args, **kwargs)


def run_isolated(pool: WorkerPool | None, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` in a one-shot process forked from a worker of ``pool``, or
    here when there is no pool."""
    if pool is None:
        return fn(*args, **kwargs)
    return pool.call_isolated(fn, *args, **kwargs)
