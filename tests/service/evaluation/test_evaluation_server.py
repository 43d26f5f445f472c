"""``--server``: the same results over HTTP as in this process, and a server killed in the
middle of a run neither loses nor duplicates a record."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from bcm_eval_server import Server
from bcm_eval_synthetic import RECORDS, write_dataset

from service.cli import main
from service.evaluation import Evaluation, evaluate_dataset
from service.evaluation.runner import prediction_key

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    live = Server(tmp_path_factory.mktemp("server"))
    live.start()
    yield live
    live.kill()


def _keys(evaluation: Evaluation) -> list[tuple]:
    return [prediction_key(r) for r in evaluation.records]


def test_server_gives_the_in_process_results(
    server: Server, synthetic_dir: Path, in_process: Evaluation
) -> None:
    key = server.create_key("eval-same")
    over_http = evaluate_dataset(
        synthetic_dir, server=server.url, api_key=key, model_matching=False
    )
    assert over_http.errors == ()
    assert _keys(over_http) == _keys(in_process)
    assert len({r.record_id for r in over_http.records}) == len(RECORDS)
    # Each record carries the stored diagnosis' quality check as the API gives it.
    for r in over_http.records:
        stored = httpx.get(
            f"{server.url}/v1/records/{r.record_id}/diagnosis",
            headers={"Authorization": f"Bearer {key}"},
        ).json()
        assert r.to_dict().get("quality") == stored.get("quality")
    # A second run finds every record stored already: the same answers, nothing new stored.
    again = evaluate_dataset(synthetic_dir, server=server.url, api_key=key, model_matching=False)
    assert _keys(again) == _keys(in_process)
    assert [r.record_id for r in again.records] == [r.record_id for r in over_http.records]
    assert len(server.records(key)) == len(RECORDS)


def test_server_with_model_matching_gives_the_in_process_results(
    server: Server, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rows = tuple(r for r in RECORDS if r[0] in ("inner_a.npz", "outer_a.npz"))
    root = write_dataset(tmp_path / "two", rows=rows)
    local = evaluate_dataset(root)
    key = server.create_key("eval-matching")
    assert main(["evaluate", str(root), "--server", server.url, "--api-key", key]) == 0
    over_http = evaluate_dataset(root, server=server.url, api_key=key)
    assert over_http.errors == () and local.errors == ()
    assert _keys(over_http) == _keys(local)
    assert over_http.run["model_matching"] is True
    assert "records scored: 2" in capsys.readouterr().out


def test_run_survives_a_killed_server_without_storing_twice(server: Server, tmp_path: Path) -> None:
    # 12 distinct records: enough that the kill lands in the middle of the run.
    rows = tuple(
        (f"{label}_{i}.npz", label, size, 100 + i)
        for i, (_, label, size, _) in enumerate(RECORDS * 2)
    )
    root = write_dataset(tmp_path / "many", rows=rows)
    key = server.create_key("eval-kill")
    outcome: dict[str, Evaluation] = {}

    def run() -> None:
        outcome["evaluation"] = evaluate_dataset(
            root, server=server.url, api_key=key, concurrency=2
        )

    worker = threading.Thread(target=run)
    worker.start()
    deadline = time.monotonic() + 120
    while len(server.records(key)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    stored_before = len(server.records(key))
    assert 2 <= stored_before < len(rows), "the kill must land in the middle of the run"
    server.kill()
    time.sleep(0.5)
    server.start()
    worker.join(timeout=300)
    assert not worker.is_alive()
    evaluation = outcome["evaluation"]
    assert evaluation.errors == ()
    assert evaluation.n_records == len(rows)
    assert all(r.predicted == r.label for r in evaluation.records)
    stored = server.records(key)
    assert len(stored) == len(rows)
    assert len({r["samples_sha256"] for r in stored}) == len(rows)
    assert {r.record_id for r in evaluation.records} == {r["id"] for r in stored}
