"""``evaluate_dataset``: the whole evaluation from Python (the CLI is a thin wrapper)."""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TextIO

from service.evaluation.dataset import read_dataset
from service.evaluation.executors import run_in_pool, run_in_process, run_on_dask
from service.evaluation.metrics import Evaluation, build_evaluation
from service.evaluation.progress import Progress
from service.evaluation.runner import RecordResult, RecordTask
from service.evaluation.sampling import stratified_sample


def evaluate_dataset(
    path: str | Path,
    *,
    workers: int | None = None,
    dask: str | None = None,
    server: str | None = None,
    api_key: str | None = None,
    model_matching: bool = True,
    limit: int | None = None,
    sample: int | None = None,
    seed: int = 0,
    concurrency: int = 4,
    progress: bool | TextIO = False,
    group_by: Sequence[str] = (),
    signature_dir: str | Path | None = None,
) -> Evaluation:
    """Score every record of a dataset directory against its manifest labels.

    Parameters
    ----------
    path
        Dataset directory (``manifest.csv``, optional ``bearings.csv``, the records).
    workers
        Score in this many local processes (None: one per CPU core, the work is
        CPU-bound; 1: in this process); with ``dask="local"``, the number of workers
        of the LocalCluster. The processes share each bearing's signature library
        through a temporary directory: each speed node is simulated once per run.
    dask
        Address of a Dask scheduler (``tcp://host:8786``), or ``"local"`` for a
        LocalCluster on this machine.
    server, api_key
        Base URL of a running bearing-cm API and a key with the write role: every
        record is POSTed to it and its stored diagnosis read back.
    model_matching
        False for the ablation: the verdict from spectral evidence alone.
    limit
        Only the first ``limit`` manifest rows.
    sample, seed
        Only ``sample`` records, stratified by label (each label keeps its share),
        drawn with ``seed``.
    concurrency
        Requests in flight at once in server mode.
    progress
        True: a progress bar on stderr when it is a terminal; or the stream to draw on.
    group_by
        Manifest columns: every figure is also given per value of each
        (``Evaluation.groups``). Checked against the manifest's header before any
        record is scored.
    signature_dir
        Directory that keeps the signature libraries from one run to the next (created
        if missing); default a temporary one for this run.

    Returns
    -------
    Evaluation
        Metrics, per-record results and the rows that could not be scored (``errors``).

    Raises
    ------
    DatasetError
        The manifest cannot be read, or lacks a ``group_by`` column (the message lists
        its columns).
    """
    pooled = workers not in (None, 1) and dask is None
    if sum((pooled, dask is not None, server is not None)) > 1 or (server and workers):
        raise ValueError("choose one of workers, dask and server (workers may size dask='local')")
    if server is not None and not api_key:
        raise ValueError("server mode needs an api_key (bearing-cm keys create --role write)")
    start = time.perf_counter()
    if limit is not None and sample is not None:
        raise ValueError("choose one of limit and sample")
    dataset = read_dataset(path, limit=limit)
    dataset.check_columns(group_by)
    records = dataset.records
    if sample is not None:
        records = stratified_sample(records, sample, seed=seed)
    if workers is None and dask is None and server is None:
        workers = os.cpu_count() or 1
    # One directory of signature libraries for the run's processes (local ones only).
    local = server is None and dask in (None, "local")
    with _signature_dir(signature_dir if local else None, temporary=local) as shared:
        tasks = [
            RecordTask(index=i, spec=spec, model_matching=model_matching, signature_dir=shared)
            for i, spec in enumerate(records)
        ]
        results = _collect(
            _results(tasks, dataset, workers, dask, server, api_key, concurrency),
            len(tasks),
            progress,
        )
    run: dict[str, Any] = {
        "dataset": str(Path(path)),
        **({"sample": sample, "seed": seed} if sample is not None else {}),
        "model_matching": model_matching,
        "executor": _executor_name(workers, dask, server),
        "bearings_csv": sorted(dataset.geometries),
        "group_by": list(dict.fromkeys(group_by)),
    }
    algorithm = {r.diagnosis.get("algorithm_version") for r in results if r.ok}
    run["algorithm_version"] = sorted(v for v in algorithm if v)
    return build_evaluation(
        results,
        elapsed_s=time.perf_counter() - start,
        errors=[p.to_dict() for p in dataset.problems],
        run=run,
        group_by=group_by,
    )


@contextlib.contextmanager
def _signature_dir(path: str | Path | None, *, temporary: bool) -> Iterator[str | None]:
    if path is not None:
        Path(path).mkdir(parents=True, exist_ok=True)
        yield str(path)
    elif temporary:
        with tempfile.TemporaryDirectory(prefix="bcm-signatures-") as tmp:
            yield tmp
    else:
        yield None


def _results(
    tasks: Sequence[RecordTask],
    dataset: Any,
    workers: int | None,
    dask: str | None,
    server: str | None,
    api_key: str | None,
    concurrency: int,
) -> Iterator[RecordResult]:
    if server is not None:
        from service.evaluation.client import run_on_server

        return run_on_server(
            tasks,
            base_url=server,
            api_key=api_key or "",
            geometries=dataset.geometries,
            concurrency=concurrency,
        )
    if dask is not None:
        return run_on_dask(tasks, address=dask, local_workers=workers)
    if workers not in (None, 1):
        return run_in_pool(tasks, workers=int(workers))  # type: ignore[arg-type]
    return run_in_process(tasks)


def _collect(
    results: Iterator[RecordResult], total: int, progress: bool | TextIO
) -> Sequence[RecordResult]:
    bar = Progress(total, stream=None if progress is True else progress) if progress else None
    out = []
    for result in results:
        out.append(result)
        if bar is not None:
            bar.advance(failed=not result.ok)
    if bar is not None:
        bar.close()
    return out


def _executor_name(workers: int | None, dask: str | None, server: str | None) -> str:
    if server is not None:
        return f"server {server}"
    if dask is not None:
        return f"dask {dask}" + (f" ({workers} workers)" if dask == "local" and workers else "")
    if workers not in (None, 1):
        return f"process pool ({workers} workers)"
    return "in-process"
