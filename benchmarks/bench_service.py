"""The REST service end to end on loopback (issue 5's benchmark).

Run ``python benchmarks/bench_service.py``. It starts ``bearing-cm serve`` (uvicorn, one
worker, SQLite in a temporary directory), creates a key with ``bearing-cm keys create``,
warms the server (the first diagnosis builds the signature library), then measures:

* ingest + diagnose throughput: 10 s of ``POST /v1/records`` with 12 kHz float32 records
  of 10 s (480 kB raw bodies), from 4 client threads; target >= 20 records/s;
* ``GET /v1/records/{id}/diagnosis`` latency p50/p99 with 100 concurrent requests (from 4
  client processes: one asyncio client is too slow to load the server);
* peak memory of the server and its diagnosis workers while a 60 s, 48 kHz float32
  record (11.5 MB) is uploaded and diagnosed; target <= 250 MiB (the idle figure is
  printed beside it).

Memory is given two ways, summed over the server process and all its children: RSS and
PSS (``/proc/<pid>/smaps_rollup``). The workers are forked from the server and share its
pages copy-on-write: a summed RSS counts each shared page once per process, PSS splits it
between the processes that map it, so the PSS sum is the memory the machine spends (what
a container limit counts). The target is judged on the PSS sum.

Before the server starts, one diagnosis of such a record is timed in this process (CPU
time, signatures cached): the baseline. The throughput is also given as a share of what
the machine's CPUs could diagnose at that rate, which does not depend on how fast the
machine is today.

It prints the figures and one PASS/FAIL line per target, and always exits 0. The machine's
load average is printed too: figures are only meaningful when nothing else runs.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import httpx
import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests" / "reliability"))

from bcm_live import BEARING, LiveServer, running_server  # noqa: E402

MIB = 1024 * 1024
THROUGHPUT_TARGET = 20.0  # records/s
MEMORY_TARGET_MB = 250.0


def _record(rng: np.random.Generator, *, fs_hz: float, duration_s: float) -> bytes:
    """A bearing-like record: shaft line, impulses at the BPFI of the 6205, noise."""
    n = int(fs_hz * duration_s)
    t = np.arange(n) / fs_hz
    signal = 0.2 * np.sin(2 * np.pi * 29.95 * t) + rng.normal(0.0, 0.5, n)
    impulses = np.zeros(n)
    impulses[(np.arange(0, duration_s, 1 / 162.2) * fs_hz).astype(int)] = 3.0
    ring = np.exp(-np.arange(200) / 20.0) * np.sin(2 * np.pi * 3000 * np.arange(200) / fs_hz)
    signal += np.convolve(impulses, ring)[:n]
    return signal.astype("<f4").tobytes()


def _processes(server: LiveServer) -> list[int]:
    import psutil

    proc = psutil.Process(server.pid)
    return [server.pid, *(child.pid for child in proc.children(recursive=True))]


def _pss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/smaps_rollup") as f:
        for line in f:
            if line.startswith("Pss:"):
                return int(line.split()[1]) * 1024
    return 0


def _rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory(server: LiveServer) -> tuple[int, int, int]:
    """(summed RSS, summed PSS, number of processes) of the server and its children."""
    rss = pss = n = 0
    for pid in _processes(server):
        try:
            rss, pss, n = rss + _rss_bytes(pid), pss + _pss_bytes(pid), n + 1
        except OSError:  # a worker that just exited
            continue
    return rss, pss, n


def _mib(memory_: tuple[int, int, int]) -> str:
    rss, pss, n = memory_
    return f"RSS {rss / MIB:.0f} MiB / PSS {pss / MIB:.0f} MiB ({n} processes)"


class PeakMemory:
    """The peak summed RSS and PSS of a live server and its children, every 10 ms."""

    def __init__(self, server: LiveServer) -> None:
        self.server = server
        self.rss, self.pss, _ = memory(server)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            try:
                rss, pss, _ = memory(self.server)
            except psutil.Error:
                continue
            self.rss, self.pss = max(self.rss, rss), max(self.pss, pss)
            time.sleep(0.01)

    def __enter__(self) -> PeakMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def _post(client: httpx.Client, key: str, body: bytes, fs_hz: float) -> httpx.Response:
    return client.post(
        "/v1/records",
        params={"bearing": BEARING, "fs_hz": fs_hz, "rpm": 1797},
        content=body,
        headers={"Authorization": f"Bearer {key}", "Content-Type": "application/octet-stream"},
        timeout=300,
    )


def _percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def measure_throughput(
    server: LiveServer, key: str, *, seconds: float, threads: int
) -> tuple[int, int, float, list[str], list[float]]:
    """(records stored, errors, elapsed, ids, latencies) of a fixed-length upload run."""
    bodies = [_record(np.random.default_rng(i), fs_hz=12_000, duration_s=10.0) for i in range(8)]
    ids: list[str] = []
    latencies: list[float] = []
    errors = [0]
    lock = threading.Lock()
    stop_at = time.monotonic() + seconds

    def worker(n: int) -> None:
        with httpx.Client(base_url=server.url) as client:
            i = n
            while time.monotonic() < stop_at:
                started = time.monotonic()
                try:
                    answer = _post(client, key, bodies[i % len(bodies)], 12_000)
                except httpx.HTTPError:
                    answer = None
                with lock:
                    if answer is not None and answer.status_code == 201:
                        ids.append(answer.json()["id"])
                        latencies.append(time.monotonic() - started)
                    else:
                        errors[0] += 1
                i += threads

    started = time.monotonic()
    pool = [threading.Thread(target=worker, args=(n,)) for n in range(threads)]
    for thread in pool:
        thread.start()
    for thread in pool:
        thread.join()
    return len(ids), errors[0], time.monotonic() - started, ids, latencies


async def _get_latencies(
    url: str, key: str, ids: list[str], *, concurrency: int, total: int
) -> tuple[list[float], Counter[str]]:
    latencies: list[float] = []
    errors: Counter[str] = Counter()
    queue: asyncio.Queue[str] = asyncio.Queue()
    for i in range(total):
        queue.put_nowait(ids[i % len(ids)])
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(
        base_url=url, headers={"Authorization": f"Bearer {key}"}, limits=limits, timeout=120
    ) as client:

        async def worker() -> None:
            while not queue.empty():
                record_id = queue.get_nowait()
                started = time.monotonic()
                try:
                    answer = await client.get(f"/v1/records/{record_id}/diagnosis")
                except httpx.HTTPError as exc:
                    errors[type(exc).__name__] += 1
                    continue
                if answer.status_code == 200:
                    latencies.append(time.monotonic() - started)
                else:
                    errors[str(answer.status_code)] += 1

        await asyncio.gather(*(worker() for _ in range(concurrency)))
    return latencies, errors


# Client processes the 100 concurrent GETs come from. One asyncio client with 100
# connections is itself the bottleneck: its requests queue in the client (measured: p99
# 5.1 s and 110 req/s from one process, while a second client's requests took 6 ms at
# the same time; from 4 processes: p99 657 ms, 186 req/s, p50 at the Little's-law value
# of 100 in flight).
GET_CLIENT_PROCESSES = 4


def _get_part(args: tuple[str, str, list[str], int, int]) -> tuple[list[float], Counter[str]]:
    url, key, ids, concurrency, total = args
    return asyncio.run(_get_latencies(url, key, ids, concurrency=concurrency, total=total))


def get_latencies_from_processes(
    url: str, key: str, ids: list[str], *, concurrency: int, total: int, processes: int
) -> tuple[list[float], Counter[str]]:
    """``_get_latencies`` split over ``processes`` client processes (forked)."""
    import multiprocessing

    share = [(url, key, ids, concurrency // processes, total // processes)] * processes
    with multiprocessing.get_context("fork").Pool(processes) as pool:
        parts = pool.map(_get_part, share)
    latencies = [x for lat, _ in parts for x in lat]
    errors: Counter[str] = sum((err for _, err in parts), Counter())
    return latencies, errors


def diagnosis_baseline(body: bytes) -> float:
    """CPU seconds of one diagnosis of ``body`` in this process, signatures cached.

    The unit of the service's work, measured in the same run: the throughput the
    service could reach if the machine's CPUs did nothing but diagnoses is
    ``cpus / baseline``, whatever the machine's speed today.
    """
    from model.bearing import get_bearing
    from model.diagnosis import diagnose

    samples = np.frombuffer(body, dtype="<f4")
    geometry = get_bearing(BEARING)
    diagnose(
        samples, fs_hz=12_000, geometry=geometry, shaft_speed_hz=1797 / 60.0
    )  # builds the signatures
    times = []
    for _ in range(5):
        started = time.process_time()
        diagnose(samples, fs_hz=12_000, geometry=geometry, shaft_speed_hz=1797 / 60.0)
        times.append(time.process_time() - started)
    return float(np.median(times))


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="throughput run length")
    parser.add_argument("--threads", type=int, default=4, help="uploading client threads")
    parser.add_argument("--gets", type=int, default=2000, help="GET diagnosis requests")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="BCM_DIAGNOSIS_WORKERS of the server (default: its own, one per CPU; 0: threads)",
    )
    args = parser.parse_args(argv)
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    env = {} if args.workers is None else {"BCM_DIAGNOSIS_WORKERS": str(args.workers)}
    print(f"diagnosis workers: {env.get('BCM_DIAGNOSIS_WORKERS', 'default')}")
    cpus = os.cpu_count() or 1
    baseline_s = diagnosis_baseline(
        _record(np.random.default_rng(0), fs_hz=12_000, duration_s=10.0)
    )
    ceiling = cpus / baseline_s
    print(
        f"baseline: one diagnosis of a 10 s 12 kHz record in this process takes "
        f"{baseline_s * 1e3:.0f} ms CPU: at most {ceiling:.1f} records/s on {cpus} CPUs"
    )
    with running_server("sqlite", env=env) as server:
        key = server.create_key("bench", "write")
        idle = memory(server)
        print(f"idle: {_mib(idle)}")
        with httpx.Client(base_url=server.url) as client:
            started = time.monotonic()
            warm = [_record(np.random.default_rng(99), fs_hz=12_000, duration_s=10.0)] * 3
            for body in warm:
                assert _post(client, key, body, 12_000).status_code == 201
            print(
                f"warm-up: 3 uploads in {time.monotonic() - started:.1f} s; {_mib(memory(server))}"
            )

        stored, errors, elapsed, ids, post_lat = measure_throughput(
            server, key, seconds=args.seconds, threads=args.threads
        )
        rate = stored / elapsed
        print(
            f"ingest + diagnose: {stored} records of 10 s at 12 kHz in {elapsed:.1f} s "
            f"= {rate:.1f} records/s ({args.threads} clients), {errors} errors; POST "
            f"p50 {_percentile(post_lat, 50) * 1e3:.0f} ms, "
            f"p99 {_percentile(post_lat, 99) * 1e3:.0f} ms; {_mib(memory(server))}"
        )

        started = time.monotonic()
        latencies, get_errors = get_latencies_from_processes(
            server.url,
            key,
            ids or ["none"],
            concurrency=100,
            total=args.gets,
            processes=GET_CLIENT_PROCESSES,
        )
        get_wall = time.monotonic() - started
        p50, p99 = _percentile(latencies, 50), _percentile(latencies, 99)
        print(
            f"GET diagnosis, 100 concurrent ({GET_CLIENT_PROCESSES} client processes): "
            f"{len(latencies)} ok, errors {dict(get_errors)}; "
            f"p50 {p50 * 1e3:.0f} ms, p99 {p99 * 1e3:.0f} ms, "
            f"{len(latencies) / get_wall:.0f} req/s"
        )

        big = _record(np.random.default_rng(7), fs_hz=48_000, duration_s=60.0)
        before = memory(server)
        with PeakMemory(server) as peak, httpx.Client(base_url=server.url) as client:
            started = time.monotonic()
            answer = _post(client, key, big, 48_000)
            upload_s = time.monotonic() - started
        peak_mb = peak.pss / MIB
        print(
            f"60 s 48 kHz record ({len(big) / MIB:.1f} MiB): {answer.status_code} "
            f"{answer.json().get('diagnosis_status')} in {upload_s:.1f} s; server and workers: "
            f"idle {_mib(idle)}; before {_mib(before)}; peak RSS sum {peak.rss / MIB:.0f} MiB "
            f"(+{(peak.rss - before[0]) / MIB:.0f}), peak PSS sum {peak.pss / MIB:.0f} MiB "
            f"(+{(peak.pss - before[1]) / MIB:.0f})"
        )

    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(
        f"{_verdict(rate >= THROUGHPUT_TARGET and errors == 0)} ingest + diagnose "
        f"{rate:.1f} records/s (target >= {THROUGHPUT_TARGET:.0f}, ratio "
        f"{rate / THROUGHPUT_TARGET:.2f}; {rate / ceiling:.2f} of the {ceiling:.1f} records/s "
        "that the CPUs could diagnose)"
    )
    print(
        f"{_verdict(not get_errors)} GET diagnosis at 100 concurrent: p50 {p50 * 1e3:.0f} ms, "
        f"p99 {p99 * 1e3:.0f} ms, {sum(get_errors.values())} errors"
    )
    print(
        f"{_verdict(peak_mb <= MEMORY_TARGET_MB and answer.status_code == 201)} peak memory "
        f"(PSS summed over the server and its workers; the RSS sum counts shared pages once "
        f"per process: {peak.rss / MIB:.0f} MiB) {peak_mb:.0f} MiB during the 60 s 48 kHz "
        f"upload (target <= {MEMORY_TARGET_MB:.0f}, ratio {peak_mb / MEMORY_TARGET_MB:.2f})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
