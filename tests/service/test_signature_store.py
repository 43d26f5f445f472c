"""Simulated signature libraries are kept in SQL and reused after a restart."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.conftest import _empty_tables
from tests.service.conftest import bearer, make_key
from tests.service.diagnosis_support import post_record


def _store(session):  # type: ignore[no-untyped-def]
    from service.diagnoses.repository import SignatureLibraryStore

    return SignatureLibraryStore(session, algorithm_version="test")


def test_store_round_trips_and_keeps_the_first_entry(app) -> None:
    from service.db import session_scope

    payload = {"version": "sig-x", "key": "k1", "signatures": [{"size_mm": 0.5}]}
    with session_scope(app.state.engine) as session:
        store = _store(session)
        assert store.get("k1") is None
        store.put("k1", payload)
        # a second builder of the same key (another replica) is not an error
        store.put("k1", {**payload, "signatures": []})
    with session_scope(app.state.engine) as session:
        store = _store(session)
        assert store.get("k1") == payload
        assert store.get("k2") is None
        assert store.count() == 1


def test_store_satisfies_the_model_protocol(app) -> None:
    from model.diagnosis.signatures import SignatureStore
    from service.db import session_scope

    with session_scope(app.state.engine) as session:
        assert isinstance(_store(session), SignatureStore)


def test_signature_library_survives_an_app_restart(settings, monkeypatch) -> None:
    from model.diagnosis.signatures import clear_signature_cache, signature_cache_info
    from model.diagnosis.signatures import simulate as signatures
    from service.main import create_app

    # the signature module's one call of the batched simulator per library
    calls: list[int] = []
    simulate_cases = signatures._simulate_cases

    def counting(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(len(args[2]))
        return simulate_cases(*args, **kwargs)

    monkeypatch.setattr(signatures, "_simulate_cases", counting)
    clear_signature_cache()

    first = create_app(settings)
    with TestClient(first) as client:
        headers = bearer(make_key(first))
        record = post_record(client, headers, "outer")
    first.state.engine.dispose()
    assert len(calls) == 1, "the first diagnosis simulates the library once"
    scores = record["diagnosis"]["signature_match"]
    assert scores

    # a restart: the in-memory cache is gone, the database is not
    clear_signature_cache()
    second = create_app(settings)
    try:
        with TestClient(second) as client:
            rerun = client.post(f"/v1/records/{record['id']}/diagnoses", headers=headers)
            assert rerun.status_code == 201, rerun.text
            another = post_record(client, headers, "outer", seed=5)
        assert len(calls) == 1, "the restarted app read the library from SQL"
        assert signature_cache_info()["store_hits"] == 1
        assert rerun.json()["signature_match"] == scores
        assert another["diagnosis"]["signature_match"]
    finally:
        _empty_tables(second.state.engine)
        second.state.engine.dispose()


def test_concurrent_diagnoses_simulate_a_missing_library_once(  # type: ignore[no-untyped-def]
    app, client, auth, settings, monkeypatch
):
    import threading
    import uuid

    from sqlalchemy import delete

    from model.diagnosis.signatures import clear_signature_cache
    from model.diagnosis.signatures import simulate as signatures
    from service.db import session_scope
    from service.diagnoses.service import run_diagnosis
    from service.orm.diagnoses import SignatureLibraryEntry
    from service.orm.records import Record

    record_id = uuid.UUID(post_record(client, auth, "outer")["id"])
    # neither the memory nor the database holds the library any more
    with session_scope(app.state.engine) as session:
        session.execute(delete(SignatureLibraryEntry))
    clear_signature_cache()
    calls: list[int] = []
    simulate_cases = signatures._simulate_cases

    def counting(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(1)
        return simulate_cases(*args, **kwargs)

    monkeypatch.setattr(signatures, "_simulate_cases", counting)
    start = threading.Barrier(3)
    failures: list[BaseException] = []

    def rerun() -> None:
        try:
            start.wait()
            with session_scope(app.state.engine) as session:
                record = session.get(Record, record_id)
                run_diagnosis(session, record, settings=settings, pool=None)
        except BaseException as exc:  # reported below, in the test's thread
            failures.append(exc)

    threads = [threading.Thread(target=rerun) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert failures == []
    assert len(calls) == 1
    with session_scope(app.state.engine) as session:
        assert _store(session).count() == 1
