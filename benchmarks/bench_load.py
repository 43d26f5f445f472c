"""A bounded load run on loopback: mixed reads and writes against a live server.

Run ``python benchmarks/bench_load.py [--seconds 120] [--clients 16]``. It starts
``bearing-cm serve`` (SQLite in a temporary directory), seeds a few records, then for a
fixed time runs ``--clients`` concurrent clients, each looping over a mix of requests:
uploads of 2 s, 12 kHz records (1 in 10), and reads of a record, its diagnosis, its
samples, its envelope spectrum, the record and diagnosis listings and /health.

It prints the throughput, the p50/p95/p99 latency overall and per operation, and every
error: an answer other than the expected status, a timeout or a broken connection.
PASS means 0 errors. It always exits 0 (``main()`` returns the figures for the slow
test in tests/reliability that asserts on them).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests" / "reliability"))

from bcm_live import BEARING, running_server  # noqa: E402

FS_HZ = 12_000


@dataclass
class LoadResult:
    """What a load run measured."""

    seconds: float
    requests: int
    errors: Counter[str] = field(default_factory=Counter)
    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))

    @property
    def throughput(self) -> float:
        return self.requests / self.seconds

    def percentile(self, q: float, op: str | None = None) -> float:
        values = self.latencies[op] if op else [v for vs in self.latencies.values() for v in vs]
        return float(np.percentile(values, q)) if values else float("nan")


def _body(seed: int, duration_s: float = 2.0) -> bytes:
    rng = np.random.default_rng(seed)
    n = int(FS_HZ * duration_s)
    t = np.arange(n) / FS_HZ
    return (0.2 * np.sin(2 * np.pi * 29.95 * t) + rng.normal(0, 0.5, n)).astype("<f4").tobytes()


_READS = (
    ("GET record", "/v1/records/{id}", 3),
    ("GET diagnosis", "/v1/records/{id}/diagnosis", 3),
    ("GET samples", "/v1/records/{id}/samples", 1),
    ("GET envelope-spectrum", "/v1/records/{id}/envelope-spectrum", 1),
    ("GET records", "/v1/records?limit=20", 1),
    ("GET diagnoses", "/v1/diagnoses?limit=20", 1),
    ("GET health", "/health", 1),
)


async def _client_loop(
    client: httpx.AsyncClient,
    key: str,
    ids: list[str],
    bodies: list[bytes],
    stop_at: float,
    result: LoadResult,
    rng: random.Random,
) -> None:
    names = [r[0] for r in _READS] + ["POST record"]
    weights = [r[2] for r in _READS] + [1.3]
    paths = {r[0]: r[1] for r in _READS}
    while time.monotonic() < stop_at:
        op = rng.choices(names, weights)[0]
        started = time.monotonic()
        try:
            if op == "POST record":
                answer = await client.post(
                    "/v1/records",
                    params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 1797},
                    content=rng.choice(bodies),
                    headers={"Content-Type": "application/octet-stream"},
                )
                expected = 201
                if answer.status_code == 201:
                    ids.append(answer.json()["id"])
            else:
                answer = await client.get(paths[op].format(id=rng.choice(ids)))
                expected = 200
            if answer.status_code != expected:
                result.errors[f"{op}: {answer.status_code}"] += 1
            else:
                result.latencies[op].append(time.monotonic() - started)
        except httpx.HTTPError as exc:
            result.errors[f"{op}: {type(exc).__name__}"] += 1
        result.requests += 1


async def _run(url: str, key: str, *, seconds: float, clients: int) -> LoadResult:
    bodies = [_body(seed) for seed in range(6)]
    limits = httpx.Limits(max_connections=clients, max_keepalive_connections=clients)
    async with httpx.AsyncClient(
        base_url=url, headers={"Authorization": f"Bearer {key}"}, limits=limits, timeout=120
    ) as client:
        ids: list[str] = []
        for body in bodies[:3]:  # seed: something to read (and warm the diagnosis)
            answer = await client.post(
                "/v1/records",
                params={"bearing": BEARING, "fs_hz": FS_HZ, "rpm": 1797},
                content=body,
                headers={"Content-Type": "application/octet-stream"},
                timeout=300,
            )
            assert answer.status_code == 201, answer.text
            ids.append(answer.json()["id"])
        result = LoadResult(seconds=seconds, requests=0)
        started = time.monotonic()
        stop_at = started + seconds
        await asyncio.gather(
            *(
                _client_loop(client, key, ids, bodies, stop_at, result, random.Random(n))
                for n in range(clients)
            )
        )
        result.seconds = time.monotonic() - started
    return result


def run_load(*, seconds: float = 120.0, clients: int = 16, kind: str = "sqlite") -> LoadResult:
    """Start a server, run the load for ``seconds``, return what was measured."""
    with running_server(kind) as server:
        key = server.create_key("load", "write")
        result = asyncio.run(_run(server.url, key, seconds=seconds, clients=clients))
        log = server.log_text()
    result.errors.update(
        {"server log Traceback": log.count("Traceback")} if "Traceback" in log else {}
    )
    return result


def report(result: LoadResult, clients: int) -> None:
    print(
        f"load: {result.requests} requests in {result.seconds:.1f} s from {clients} clients "
        f"= {result.throughput:.1f} req/s; latency p50 {result.percentile(50) * 1e3:.0f} ms, "
        f"p95 {result.percentile(95) * 1e3:.0f} ms, p99 {result.percentile(99) * 1e3:.0f} ms"
    )
    for op in sorted(result.latencies):
        values = result.latencies[op]
        print(
            f"  {op:24s} {len(values):6d} ok  p50 {result.percentile(50, op) * 1e3:7.0f} ms  "
            f"p99 {result.percentile(99, op) * 1e3:7.0f} ms"
        )
    total_errors = sum(result.errors.values())
    for what, n in sorted(result.errors.items()):
        print(f"  error: {n} x {what}")
    print(
        f"{'PASS' if total_errors == 0 else 'FAIL'} {total_errors} errors in "
        f"{result.requests} requests; throughput {result.throughput:.1f} req/s, "
        f"p99 {result.percentile(99) * 1e3:.0f} ms"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--database", choices=("sqlite", "postgresql"), default="sqlite")
    args = parser.parse_args(argv)
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    result = run_load(seconds=args.seconds, clients=args.clients, kind=args.database)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    report(result, args.clients)
    return 0


if __name__ == "__main__":
    sys.exit(main())
