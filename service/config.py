"""One settings object for the whole service (environment variables prefixed ``BCM_``)."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

# The slowest shaft the diagnosis serves: the lowest speed node of the signature
# library (model.diagnosis.signatures.MIN_SHAFT_SPEED_HZ, 2 Hz; a test holds the two
# equal). Below it a node, simulated for fixed shaft turns at a fixed sampling rate,
# costs in proportion to 1 / speed.
MIN_DIAGNOSIS_RPM = 120.0

REPO_ROOT = Path(__file__).resolve().parent.parent
# A diagnosis is CPU-bound, so workers beyond the cores add no throughput; each one can
# hold a long record's working set, so a large host does not get one per core unasked.
MAX_AUTO_WORKERS = 4


class Settings(BaseSettings):
    """Service configuration; every field can be set as ``BCM_<FIELD>``."""

    model_config = SettingsConfigDict(env_prefix="BCM_", extra="ignore")

    database_url: str = Field(
        default="sqlite:///./data/bearing-cm.db",
        description="SQLAlchemy URL (SQLite file by default; postgresql+psycopg://... for PG).",
    )
    data_dir: Path = Field(
        default=Path("./data"), description="Directory for the signal blob store and SQLite file."
    )
    migrations_dir: Path = Field(
        default=REPO_ROOT / "migrations", description="Alembic script directory."
    )
    log_level: str = Field(default="info", description="uvicorn / service log level.")
    # connections: idle clients are kept, slow ones are not
    keep_alive_s: int = Field(
        default=75,
        ge=1,
        description="How long an idle kept-alive connection stays open, s: longer than "
        "the clients and proxies in front keep theirs (60 s is common), so that the server "
        "never closes a connection a client is about to reuse.",
    )
    header_timeout_s: float = Field(
        default=30.0, gt=0, description="Longest a request head may take to arrive, s (408)."
    )
    body_timeout_s: float = Field(
        default=60.0,
        gt=0,
        description="Longest a request body may send nothing, s (408 on uploads; the "
        "connection is closed).",
    )
    # records: limits and validation
    max_body_bytes: int = Field(
        default=256 * 1024 * 1024,
        ge=1024,
        description="Largest request body POST /v1/records accepts, bytes (else 413).",
    )
    max_json_bytes: int = Field(
        default=16 * 1024 * 1024,
        ge=1024,
        description="Largest JSON record body, bytes (else 413): JSON is for small records.",
    )
    max_samples: int = Field(
        default=20_000_000, ge=1, description="Most samples in one record (else 413)."
    )
    min_record_s: float = Field(
        default=1.0, ge=0, description="Shortest record accepted for a diagnosis, s (else 422)."
    )
    min_rpm: float = Field(
        default=MIN_DIAGNOSIS_RPM,
        ge=MIN_DIAGNOSIS_RPM,
        description="Lowest shaft speed accepted, rpm (else 422); not below the slowest "
        f"speed the signature library serves, {MIN_DIAGNOSIS_RPM:g} rpm.",
    )
    max_rpm: float = Field(default=60_000.0, gt=0, description="Highest shaft speed accepted, rpm.")
    max_fs_hz: float = Field(
        default=10_000_000.0, gt=0, description="Highest sampling rate accepted, Hz."
    )
    decoder_memory_bytes: int = Field(
        default=2 * 1024**3,
        ge=64 * 1024**2,
        description="Memory a record's decoder process may use beyond its imports, bytes "
        "(else 413); every format but raw and .npy is decoded in such a process.",
    )
    decoder_timeout_s: float = Field(
        default=120.0, gt=0, description="Longest a record's decoding may take, s (else 413)."
    )
    diagnose_on_ingest: bool = Field(
        default=True,
        description="Diagnose each record in its POST (else it is stored with diagnosis "
        "pending, for the diagnosis queue).",
    )
    diagnosis_queue: bool = Field(
        default=True,
        description="This process takes pending diagnoses from the queue in the database "
        "(records stored without one, or whose diagnosis died with its process).",
    )
    queue_poll_s: float = Field(
        default=1.0, gt=0, description="How often the queue is polled for pending work, s."
    )
    diagnosis_lease_s: float = Field(
        default=30.0,
        gt=0,
        description="How long a claimed diagnosis stays claimed without its holder renewing "
        "the claim (every third of it); a dead holder's work is taken over after this, s.",
    )
    diagnosis_attempts: int = Field(
        default=3,
        ge=1,
        description="Attempts at a record's diagnosis before it is failed (a process that "
        "dies, e.g. out of memory, counts as one).",
    )
    # diagnoses, spectra, simulations
    diagnosis_workers: int | None = Field(
        default=None,
        ge=0,
        description="Worker processes that run the diagnoses and simulations (unset: one per "
        f"CPU, at most {MAX_AUTO_WORKERS}; 0: in the request's thread, in the server process).",
    )
    max_simulation_s: float = Field(
        default=2.0, gt=0, description="Longest simulated record POST /v1/simulations runs, s."
    )
    max_simulation_fs_hz: float = Field(
        default=100_000.0, gt=0, description="Highest sampling rate of a simulated record, Hz."
    )
    max_simulation_steps: int = Field(
        default=2_000_000,
        ge=1000,
        description="Most RK4 steps one simulation may take (about 5 s of CPU per million).",
    )
    max_spectrum_points: int = Field(
        default=4096,
        ge=16,
        description="Most points an envelope spectrum answer holds (peak-preserving decimation).",
    )
    max_page_size: int = Field(default=500, ge=1, description="Most items in one listing page.")
    # webhooks
    webhook_dispatch: bool = Field(
        default=True, description="Run the webhook dispatcher in this process."
    )
    webhook_poll_s: float = Field(
        default=1.0, gt=0, description="How often the dispatcher looks for due deliveries, s."
    )
    webhook_backoff_s: float = Field(
        default=5.0, gt=0, description="Wait after a webhook's first failed attempt, s (doubles)."
    )
    webhook_backoff_max_s: float = Field(
        default=3600.0, gt=0, description="Longest wait between two attempts of a webhook, s."
    )
    webhook_timeout_s: float = Field(
        default=10.0, gt=0, description="How long a webhook POST may take, s."
    )
    webhook_allow_local: bool = Field(
        default=False,
        description="Send webhooks to loopback and link-local addresses too (a receiver on "
        "this host); refused by default, so that no client can make the server call itself "
        "or a cloud metadata service.",
    )

    @property
    def worker_count(self) -> int:
        """How many diagnosis worker processes to run (0: diagnose in the request thread)."""
        if self.diagnosis_workers is not None:
            return self.diagnosis_workers
        # the CPUs this process may run on (a container's cpuset), not the host's
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
        return max(1, min(cpus or 1, MAX_AUTO_WORKERS))

    @property
    def blob_dir(self) -> Path:
        """Where record samples are stored, one file per record."""
        return self.data_dir / "blobs"


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings, read from the environment once."""
    return Settings()
