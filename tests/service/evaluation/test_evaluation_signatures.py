"""The processes of one evaluation share each bearing's signature library."""

from __future__ import annotations

import fcntl
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from service.evaluation import Evaluation, evaluate_dataset
from service.evaluation.dataset import read_dataset
from service.evaluation.runner import RecordTask, run_task
from service.evaluation.signature_store import DirectorySignatureStore


def test_directory_store_round_trips_and_misses_unknown_keys(tmp_path: Path) -> None:
    store = DirectorySignatureStore(tmp_path / "sig")
    assert store.get("sig-2/a") is None
    store.put("sig-2/a", {"key": "sig-2/a", "signatures": [1.5]})
    assert DirectorySignatureStore(tmp_path / "sig").get("sig-2/a") == {
        "key": "sig-2/a",
        "signatures": [1.5],
    }
    assert not list((tmp_path / "sig").glob("*.tmp"))


def _try_lock(path: str) -> bool:
    with open(path, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        return True


def test_building_excludes_other_processes(tmp_path: Path) -> None:
    store = DirectorySignatureStore(tmp_path)
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(1, mp_context=context) as other:
        with store.building("sig-2/a"):
            (lock,) = tmp_path.glob("*.lock")
            assert other.submit(_try_lock, str(lock)).result() is False
        assert other.submit(_try_lock, str(lock)).result() is True


def test_default_run_uses_every_core(synthetic_dir: Path, in_process: Evaluation) -> None:
    default = evaluate_dataset(synthetic_dir, model_matching=False)
    cores = os.cpu_count() or 1
    assert default.run["executor"] == (
        "in-process" if cores == 1 else f"process pool ({cores} workers)"
    )
    assert [r.predicted for r in default.records] == [r.predicted for r in in_process.records]


def _diagnose_cold(task: RecordTask) -> tuple[str | None, dict[str, int]]:
    from model.diagnosis.signatures import clear_signature_cache, signature_cache_info

    clear_signature_cache()  # a fresh worker: nothing in memory
    result = run_task(task)
    return result.error, signature_cache_info()


@pytest.mark.slow
def test_workers_of_a_run_simulate_a_bearing_node_once(synthetic_dir: Path, tmp_path: Path) -> None:
    records = [r for r in read_dataset(synthetic_dir).records if r.label != "healthy"][:2]
    tasks = [
        RecordTask(index=i, spec=spec, model_matching=True, signature_dir=str(tmp_path))
        for i, spec in enumerate(records)
    ]
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(2, mp_context=context) as pool:
        outcomes = list(pool.map(_diagnose_cold, tasks))
    assert [error for error, _ in outcomes] == [None, None]
    assert sum(info["simulations"] for _, info in outcomes) == 1
    assert sum(info["store_hits"] for _, info in outcomes) == 1
    assert len(list(tmp_path.glob("*.json"))) == 1


@pytest.mark.slow
def test_signature_dir_keeps_the_library_for_the_next_run(
    synthetic_dir: Path, tmp_path: Path
) -> None:
    from model.diagnosis.signatures import clear_signature_cache, signature_cache_info

    def run() -> Evaluation:
        clear_signature_cache()
        return evaluate_dataset(
            synthetic_dir, workers=1, model_matching=True, limit=2, signature_dir=tmp_path
        )

    first = run()
    (node,) = tmp_path.glob("*.json")
    written = node.stat().st_mtime_ns
    second = run()
    assert signature_cache_info()["simulations"] == 0
    assert signature_cache_info()["store_hits"] == 1
    assert node.stat().st_mtime_ns == written
    assert [r.to_dict() for r in second.records] == [r.to_dict() for r in first.records]


def test_pool_takes_the_bearings_in_turn(synthetic_dir: Path) -> None:
    from dataclasses import replace

    from model.bearing import get_bearing
    from service.evaluation.executors import bearings_interleaved

    spec = read_dataset(synthetic_dir).records[0]
    other = replace(spec, geometry=get_bearing("6203-2RS JEM SKF"))
    specs = [spec, spec, spec, other, other]
    tasks = [RecordTask(index=i, spec=s) for i, s in enumerate(specs)]
    order = [t.index for t in bearings_interleaved(tasks)]
    # the first record of each bearing first, so two workers build two libraries at once
    assert order == [0, 3, 1, 4, 2]
