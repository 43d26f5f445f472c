"""Batch evaluation: score a labelled dataset directory (``bearing-cm evaluate``).

Modules
-------
dataset
    ``read_dataset``: manifest.csv and bearings.csv into ``RecordSpec`` objects (SI
    geometries) and ``RowProblem`` objects naming each row that cannot be scored.
runner
    ``RecordTask``, ``RecordResult`` and ``run_task``, the picklable unit of work that
    every executor runs.
executors
    In this process, in a ``ProcessPoolExecutor``, or on a Dask cluster.
client
    Over HTTP against a running bearing-cm API (bounded concurrency, retries with
    exponential backoff, an Idempotency-Key per record from its content hash).
metrics
    ``Evaluation`` (the Evaluation JSON of docs/contracts.md) and the scores it holds:
    confusion, sizing, calibration of the confidence, and the same per group of records
    (``group_by``).
report
    The Markdown report and its PNG figures (confusion, sizes, reliability diagrams).
api
    ``evaluate_dataset``, the one entry point for scripts and notebooks.
"""

from service.evaluation.api import evaluate_dataset
from service.evaluation.dataset import (
    Dataset,
    DatasetError,
    RecordSpec,
    RowProblem,
    read_bearings,
    read_dataset,
)
from service.evaluation.metrics import (
    CalibrationMetrics,
    Evaluation,
    SizeMetrics,
    build_evaluation,
)
from service.evaluation.report import render_report, write_report
from service.evaluation.runner import RecordResult, RecordTask, run_task

__all__ = [
    "CalibrationMetrics",
    "Dataset",
    "DatasetError",
    "Evaluation",
    "RecordResult",
    "RecordSpec",
    "RecordTask",
    "RowProblem",
    "SizeMetrics",
    "build_evaluation",
    "evaluate_dataset",
    "read_bearings",
    "read_dataset",
    "render_report",
    "run_task",
    "write_report",
]
