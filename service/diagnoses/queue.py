"""The durable diagnosis queue: every record's diagnosis is a row of ``diagnosis_jobs``.

A record and its job are committed together, so no diagnosis is lost with a process.
An upload claims its own job and diagnoses it in its request (``BCM_DIAGNOSE_ON_INGEST``);
every API process also runs a :class:`DiagnosisQueue` that claims pending jobs nobody
holds (``repository.claim_next``: ``FOR UPDATE SKIP LOCKED`` on PostgreSQL, one atomic
``UPDATE`` on SQLite), so several replicas over one database share the work, each job
once. A claim is a lease that its holder renews every third of ``BCM_DIAGNOSIS_LEASE_S``
while it works; a holder that dies (worker killed, server killed or restarted) stops
renewing, and the job is claimed again once the lease has run out. A failed attempt
(its worker died, an unexpected error) is given back to the queue; a record that cannot
be diagnosed (422) or has used up ``BCM_DIAGNOSIS_ATTEMPTS`` is ``failed``.
Cf. the SKIP LOCKED queue pattern, PostgreSQL documentation, "The Locking Clause".
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime, timedelta
from typing import Annotated

import numpy as np
from fastapi import Depends, Request
from sqlalchemy import Engine
from sqlalchemy.orm import Session

from model.signal.source import BlockSource
from service.config import Settings
from service.db import session_scope
from service.diagnoses import repository
from service.diagnoses import service as diagnoses_service
from service.diagnoses.repository import Claim
from service.errors import Unprocessable
from service.orm.diagnoses import Diagnosis
from service.orm.records import Record
from service.records import repository as records_repository
from service.workers import WorkerPool

logger = logging.getLogger("bearing_cm.queue")


def _now() -> datetime:
    return datetime.now(UTC)


def lease_until(settings: Settings) -> datetime:
    """When a claim taken now expires unless renewed."""
    return _now() + timedelta(seconds=settings.diagnosis_lease_s)


def run_claimed(
    session: Session,
    claim: Claim,
    *,
    settings: Settings,
    pool: WorkerPool | None,
    record: Record | None = None,
    samples: np.ndarray | BlockSource | None = None,
    context: diagnoses_service.RecordContext | None = None,
) -> tuple[str, Diagnosis | None, str | None]:
    """Diagnose the record of a held claim and settle its job in ``session``'s
    transaction (the caller commits); the job's status, the new diagnosis, and why the
    attempt failed (the job's ``last_error``; None when it did not)."""
    if record is None:
        record = records_repository.get_record(session, claim.organization_id, claim.record_id)
        if record is None:  # deleted meanwhile: its job went with it
            return "failed", None, None
    if claim.attempt > settings.diagnosis_attempts:
        error = f"given up: the process diagnosing it died in each of {claim.attempt - 1} attempts"
        repository.end_job(session, claim, status="failed", now=_now(), error=error)
        return "failed", None, error
    try:
        row = diagnoses_service.run_diagnosis(
            session, record, settings=settings, pool=pool, samples=samples, context=context
        )
    except Unprocessable as exc:  # this record cannot be diagnosed: no retry
        session.rollback()
        repository.end_job(session, claim, status="failed", now=_now(), error=exc.detail)
        return "failed", None, exc.detail
    except Exception as exc:
        logger.exception("diagnosis of record %s failed (attempt %d)", record.id, claim.attempt)
        session.rollback()
        error = f"{type(exc).__name__}: {exc}"
        return _give_back(session, claim, settings, error), None, error
    if not repository.end_job(session, claim, status="done", now=_now()):
        # the lease ran out and another process holds the job: its diagnosis counts
        session.rollback()
        return "pending", None, None
    return "done", row, None


def _give_back(session: Session, claim: Claim, settings: Settings, error: str) -> str:
    now = _now()
    if claim.attempt >= settings.diagnosis_attempts:
        repository.end_job(session, claim, status="failed", now=now, error=error)
        return "failed"
    # a short pause first: the failure may be the memory this very diagnosis needs
    retry_at = now + timedelta(seconds=min(settings.diagnosis_lease_s, 2.0**claim.attempt))
    repository.end_job(session, claim, status="pending", now=now, error=error, retry_at=retry_at)
    return "pending"


class DiagnosisQueue:
    """This process's share of the queue: the claims it holds, their lease renewals, and
    (with ``BCM_DIAGNOSIS_QUEUE``) pending jobs it claims and diagnoses, as many at a
    time as it has diagnosis workers."""

    def __init__(
        self, engine: Engine, settings: Callable[[], Settings], pool: WorkerPool | None
    ) -> None:
        self._engine = engine
        self._settings = settings
        self._pool = pool
        self.concurrency = max(1, settings().worker_count)
        self.worker = self._identity()
        self._held: dict[tuple[object, int], Claim] = {}
        self._busy = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._runs: ThreadPoolExecutor | None = None

    @staticmethod
    def _identity() -> str:
        return f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(3)}"

    def start(self) -> None:
        """Start renewing and claiming (after the worker pool has forked its workers)."""
        self.worker = self._identity()  # this process's, whoever built the object
        self._stop.clear()
        self._runs = ThreadPoolExecutor(self.concurrency, thread_name_prefix="bcm-queue-run")
        self._thread = threading.Thread(target=self._loop, name="bcm-queue", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop claiming; diagnoses in progress finish (an unfinished one is taken over)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._runs is not None:
            self._runs.shutdown(wait=True, cancel_futures=True)

    def hold(self, claim: Claim) -> None:
        """Renew ``claim`` until :meth:`drop`."""
        with self._lock:
            self._held[(claim.record_id, claim.attempt)] = claim

    def drop(self, claim: Claim) -> None:
        with self._lock:
            self._held.pop((claim.record_id, claim.attempt), None)

    def _loop(self) -> None:
        settings = self._settings()
        renew_every = settings.diagnosis_lease_s / 3.0
        next_renewal = time.monotonic() + renew_every
        while not self._stop.wait(min(settings.queue_poll_s, renew_every)):
            settings = self._settings()
            try:
                if time.monotonic() >= next_renewal:
                    next_renewal = time.monotonic() + renew_every
                    self._renew(settings)
                if settings.diagnosis_queue:
                    self._fill(settings)
            except Exception:  # the database away for a moment: try again next tick
                logger.exception("diagnosis queue: polling failed")

    def _renew(self, settings: Settings) -> None:
        with self._lock:
            claims = list(self._held.values())
        if not claims:
            return
        with session_scope(self._engine) as session:
            for claim in claims:
                now = _now()
                until = now + timedelta(seconds=settings.diagnosis_lease_s)
                if not repository.renew_lease(session, claim, now=now, lease_until=until):
                    logger.warning("lost the claim on record %s's diagnosis", claim.record_id)

    def _fill(self, settings: Settings) -> None:
        assert self._runs is not None
        while not self._stop.is_set():
            with self._lock:
                if self._busy >= self.concurrency:
                    return
            with session_scope(self._engine) as session:
                claim = repository.claim_next(
                    session, worker=self.worker, now=_now(), lease_until=lease_until(settings)
                )
            if claim is None:
                return
            with self._lock:
                self._busy += 1
            self.hold(claim)
            self._runs.submit(self._run, claim)

    def _run(self, claim: Claim) -> None:
        try:
            with session_scope(self._engine) as session:
                status, _, _ = run_claimed(
                    session, claim, settings=self._settings(), pool=self._pool
                )
            logger.info(
                "record %s: diagnosis %s (attempt %d)", claim.record_id, status, claim.attempt
            )
        except Exception:
            logger.exception("diagnosis queue: record %s", claim.record_id)
        finally:
            self.drop(claim)
            with self._lock:
                self._busy -= 1


def get_diagnosis_queue(request: Request) -> DiagnosisQueue | None:
    """This process's share of the diagnosis queue (it renews the claims of its uploads)."""
    queue: DiagnosisQueue | None = getattr(request.app.state, "diagnosis_queue", None)
    return queue


QueueDep = Annotated[DiagnosisQueue | None, Depends(get_diagnosis_queue)]
