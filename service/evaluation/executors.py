"""Where the records are scored: this process, a local process pool, or a Dask cluster.

Each executor takes the tasks and yields ``RecordResult`` objects as they complete (any
order; the metrics sort them back into manifest order). All run the same ``run_task``.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace

from service.evaluation.runner import RecordResult, RecordTask, error_result, run_task


def run_in_process(tasks: Sequence[RecordTask]) -> Iterator[RecordResult]:
    """One record after the other, here."""
    for task in tasks:
        yield run_task(task)


def bearings_interleaved(tasks: Sequence[RecordTask]) -> list[RecordTask]:
    """The tasks in submission order: one record of each bearing in turn.

    The first record of a bearing builds its signature library, and a worker that
    needs a library another is building waits for it. Taking the bearings in turn
    starts the workers on different libraries instead of one waiting for the other's;
    results are put back in manifest order by their index.
    """
    by_bearing: dict[str, list[RecordTask]] = {}
    for task in tasks:
        by_bearing.setdefault(task.spec.geometry.name, []).append(task)
    queues = list(by_bearing.values())
    out: list[RecordTask] = []
    for turn in range(max((len(q) for q in queues), default=0)):
        out.extend(q[turn] for q in queues if turn < len(q))
    return out


def run_in_pool(tasks: Sequence[RecordTask], *, workers: int) -> Iterator[RecordResult]:
    """``workers`` local processes (``concurrent.futures.ProcessPoolExecutor``)."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    # Each worker reads its record from disk: only the small task is pickled.
    with ProcessPoolExecutor(max_workers=min(workers, max(len(tasks), 1))) as pool:
        futures = {pool.submit(run_task, task): task for task in bearings_interleaved(tasks)}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # a worker that died (killed, out of memory)
                yield error_result(futures[future], f"worker failed: {type(exc).__name__}: {exc}")


# A loaded machine can take longer than Dask's defaults to spawn worker processes
# (each imports numpy, scipy and numba): allow more time, and try a second start
# before giving up.
_DASK_STARTUP_TIMEOUT = "120s"
_DASK_START_ATTEMPTS = 2


def _start_local_cluster(local_cluster: type, n_workers: int, directory: str) -> object:
    import dask

    last: Exception | None = None
    for _ in range(_DASK_START_ATTEMPTS):
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": _DASK_STARTUP_TIMEOUT}):
                return local_cluster(
                    n_workers=n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    local_directory=directory,
                )
        except Exception as exc:  # "Cluster closed without starting up", a timeout
            last = exc
    raise RuntimeError(f"the local Dask cluster did not start: {last}") from last


def run_on_dask(
    tasks: Sequence[RecordTask], *, address: str, local_workers: int | None = None
) -> Iterator[RecordResult]:
    """A Dask distributed cluster at ``address``, or a LocalCluster for ``"local"``
    (``local_workers`` processes; default one per CPU, at most 4).

    The record bytes travel with each task, so the workers need bearing-cm installed but
    not the dataset directory.
    """
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError as exc:  # dask comes with the eval extra
        raise RuntimeError(
            "--dask needs dask[distributed]: pip install 'bearing-cm[eval]'"
        ) from exc

    cluster = None
    scratch = None
    if address == "local":
        n = local_workers or min(os.cpu_count() or 1, 4)
        n = max(1, min(n, len(tasks)))
        # A private scratch directory: the default one is shared by every Dask user
        # of the machine.
        scratch = tempfile.TemporaryDirectory(prefix="bcm-dask-")
        cluster = _start_local_cluster(LocalCluster, n, scratch.name)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        payload = [replace(task, content=task.read_bytes()) for task in tasks]
        futures = client.map(run_task, payload, pure=False)
        by_key = {future.key: task for future, task in zip(futures, tasks, strict=True)}
        for future in dask_completed(futures):
            try:
                yield future.result()
            except Exception as exc:
                yield error_result(
                    by_key[future.key], f"dask task failed: {type(exc).__name__}: {exc}"
                )
            future.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
        if scratch is not None:
            scratch.cleanup()
