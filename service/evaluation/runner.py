"""Scoring one record: the task sent to an executor and the result it sends back.

``RecordTask`` and ``RecordResult`` are plain frozen dataclasses of picklable values, and
``run_task`` is a module-level function, so the same task runs in this process, in a
``ProcessPoolExecutor`` worker or on a Dask worker with identical results.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any

from service.evaluation.dataset import RecordSpec
from service.evaluation.signature_store import DirectorySignatureStore
from service.readers import decode_samples
from service.settle import Names, Settled, diagnose_settled, settle

# Media types of the self-describing formats (service/readers), by file extension.
CONTENT_TYPES = {
    ".npz": "application/x-npz",
    ".npy": "application/x-npy",
    ".json": "application/json",
    ".wav": "audio/wav",
    ".csv": "text/csv",
    ".mat": "application/x-matlab-data",
}

# how a manifest gives fs and speed, for the messages
_MANIFEST_NAMES = Names(fs_hz="the manifest's fs", rpm="the manifest's rpm")

# Diagnosis fields kept beside the contract's record fields (the report shows them).
DIAGNOSIS_EXTRAS = (
    "shaft_speed_hz",
    "band_hz",
    "fault_frequencies_hz",
    "evidence",
    "signature_match",
    "notes",
    "algorithm_version",
    "quality",  # {"ok", "flags", "message"}, when the diagnosis checked the record
    "size_basis",
    "size_resolution_mm",
    "size_below_resolution",
)


@dataclass(frozen=True)
class RecordTask:
    """Everything a worker needs to score one record.

    ``content`` carries the file's bytes when the worker may not see the file system
    (a remote Dask cluster); otherwise the worker reads ``path``.
    """

    index: int
    spec: RecordSpec
    model_matching: bool = True
    content: bytes | None = None
    # a directory that the workers of one run share their signature libraries through
    signature_dir: str | None = None

    def read_bytes(self) -> bytes:
        return self.content if self.content is not None else Path(self.spec.path).read_bytes()


@dataclass(frozen=True)
class RecordResult:
    """The outcome of one record: its prediction, or the error that stopped it."""

    index: int
    file: str
    label: str
    predicted: str | None
    confidence: float | None
    size_mm: float | None
    size_interval_mm: tuple[float, float] | None
    fs_hz: float | None = None
    rpm: float | None = None
    manifest: dict[str, Any] = field(default_factory=dict)
    diagnosis: dict[str, Any] = field(default_factory=dict)
    error: str | None = None
    record_id: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None and self.predicted is not None

    @property
    def fault_size_mm(self) -> float | None:
        value = self.manifest.get("fault_size_mm")
        return None if value is None else float(value)

    def to_dict(self) -> dict[str, Any]:
        """The contract's record object, then the extras beside it."""
        out: dict[str, Any] = {
            "file": self.file,
            "label": self.label,
            "predicted": self.predicted,
            "confidence": self.confidence,
            "size_mm": self.size_mm,
            "size_interval_mm": None
            if self.size_interval_mm is None
            else list(self.size_interval_mm),
            "fs_hz": self.fs_hz,
            "rpm": self.rpm,
        }
        out.update(self.manifest)
        out.update({k: self.diagnosis[k] for k in DIAGNOSIS_EXTRAS if k in self.diagnosis})
        if self.record_id is not None:
            out["record_id"] = self.record_id
        if self.error is not None:
            out["error"] = self.error
        return out

    def same_prediction(self, other: RecordResult) -> bool:
        """Same file, verdict, confidence and size (what executors must agree on)."""
        return prediction_key(self) == prediction_key(other)


def prediction_key(result: RecordResult) -> tuple[Any, ...]:
    return (
        result.file,
        result.predicted,
        result.confidence,
        result.size_mm,
        result.size_interval_mm,
    )


def content_hash(data: bytes) -> str:
    """SHA-256 of a record file's bytes (hex)."""
    return hashlib.sha256(data).hexdigest()


def run_task(task: RecordTask) -> RecordResult:
    """Decode and diagnose one record; any failure becomes the result's ``error``."""
    spec = task.spec
    try:
        samples, settled = decode_record(task.read_bytes(), spec)
        store = (
            DirectorySignatureStore(task.signature_dir) if task.signature_dir is not None else None
        )
        diagnosis = diagnose_settled(
            samples, settled, model_matching=task.model_matching, signature_store=store
        ).to_dict()
    except Exception as exc:  # one record's failure must not end the run
        return error_result(task, f"{type(exc).__name__}: {exc}")
    if settled.notes:  # the manifest's speed over the file's: said where the record is
        diagnosis["notes"] = [*settled.notes, *diagnosis.get("notes", [])]
    return result_from_diagnosis(task, diagnosis, fs_hz=settled.fs_hz, rpm=settled.rpm)


def result_from_diagnosis(
    task: RecordTask,
    diagnosis: dict[str, Any],
    *,
    fs_hz: float | None,
    rpm: float | None,
    record_id: str | None = None,
) -> RecordResult:
    """Build the result from a Diagnosis JSON object (``to_dict()`` or the API's)."""
    interval = diagnosis.get("size_interval_mm")
    return RecordResult(
        index=task.index,
        file=task.spec.file,
        label=task.spec.label,
        predicted=diagnosis["verdict"],
        confidence=_float_or_none(diagnosis.get("confidence")),
        size_mm=_float_or_none(diagnosis.get("size_mm")),
        size_interval_mm=None if interval is None else (float(interval[0]), float(interval[1])),
        fs_hz=fs_hz,
        rpm=rpm,
        manifest=task.spec.describe(),
        diagnosis={k: diagnosis[k] for k in DIAGNOSIS_EXTRAS if k in diagnosis},
        record_id=record_id,
    )


def error_result(task: RecordTask, error: str) -> RecordResult:
    """The result of a record that could not be scored (one line saying why)."""
    return RecordResult(
        index=task.index,
        file=task.spec.file,
        label=task.spec.label,
        predicted=None,
        confidence=None,
        size_mm=None,
        size_interval_mm=None,
        fs_hz=task.spec.fs_hz,
        rpm=task.spec.rpm,
        manifest=task.spec.describe(),
        error=error,
    )


def decode_record(data: bytes, spec: RecordSpec) -> tuple[Any, Settled]:
    """Samples of a record and its settled inputs: the manifest's fs and rpm checked
    against the file's as an upload's are (``service.settle``)."""
    # the same content type the server mode sends, so both decode the bytes alike
    name = PurePath(spec.file).name
    decoded = decode_samples(
        data, content_type=content_type_for(name), filename=name, channel=spec.channel
    )
    settled = settle(
        fs_hz=spec.fs_hz,
        rpm=spec.rpm,
        file_fs_hz=decoded.fs_hz,
        file_rpm=decoded.rpm,
        geometry=spec.geometry,
        load_n=spec.load_n,
        source=f"{decoded.source_format} file",
        names=_MANIFEST_NAMES,
    )
    return decoded.samples, settled


def content_type_for(filename: str) -> str:
    """Media type of a record file, from its extension (octet-stream: raw float32)."""
    return CONTENT_TYPES.get(PurePath(filename).suffix.lower(), "application/octet-stream")


def _float_or_none(value: Any) -> float | None:
    if value is None:
        return None
    out = float(value)
    return out if math.isfinite(out) else None
