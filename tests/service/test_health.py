from __future__ import annotations


def test_health_answers_ok_after_database_round_trip(client) -> None:
    response = client.get("/health")
    assert response.status_code == 200
    assert response.json() == {"status": "ok", "database": "ok"}


def test_health_reports_unreachable_database(tmp_path) -> None:
    from fastapi.testclient import TestClient

    from service.config import Settings
    from service.main import create_app

    # a directory where the SQLite file should be: connecting fails
    (tmp_path / "db").mkdir()
    app = create_app(Settings(database_url=f"sqlite:///{tmp_path / 'db'}", data_dir=tmp_path))
    with TestClient(app) as client:
        response = client.get("/health")
    assert response.status_code == 503
    assert response.json()["database"] == "unreachable"


def test_unknown_route_is_problem_json(client) -> None:
    response = client.get("/no-such-route")
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("application/problem+json")
    assert response.json()["status"] == 404


def test_wrong_method_is_problem_json(client) -> None:
    response = client.post("/health")
    assert response.status_code == 405
    assert response.headers["content-type"].startswith("application/problem+json")
