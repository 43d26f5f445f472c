"""The OpenAPI document describes every field of a diagnosis wherever one is returned,
and shows users' text, not developers' notes."""

from __future__ import annotations

from typing import Any

from service.diagnoses.schemas import DiagnosisRead


def _resolve(schema: dict[str, Any], components: dict[str, Any]) -> dict[str, Any]:
    """``schema`` with a ``$ref`` (alone or in an ``anyOf`` with null) followed."""
    for option in schema.get("anyOf", [schema]):
        if "$ref" in option:
            return components[option["$ref"].rsplit("/", 1)[-1]]
    return schema


def _diagnosis_schemas(document: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every response schema, or property of one, that holds a diagnosis, by where it is."""
    components = document["components"]["schemas"]
    found = {}
    for path, item in document["paths"].items():
        for method, operation in item.items():
            for status, response in operation.get("responses", {}).items():
                content = response.get("content", {}).get("application/json")
                if content is None:
                    continue
                top = _resolve(content["schema"], components)
                candidates = {"": top}
                for name, prop in top.get("properties", {}).items():
                    candidates[name] = _resolve(prop, components)
                    if "items" in prop:
                        element = _resolve(prop["items"], components)
                        candidates[f"{name}[]"] = element
                        for sub, sub_prop in element.get("properties", {}).items():
                            candidates[f"{name}[].{sub}"] = _resolve(sub_prop, components)
                for where, schema in candidates.items():
                    if schema.get("title") == "DiagnosisRead":
                        found[f"{method.upper()} {path} {status} {where}".strip()] = schema
    return found


def test_every_route_returning_a_diagnosis_describes_all_its_fields(client) -> None:
    found = _diagnosis_schemas(client.app.openapi())
    expected = {
        "GET /v1/records/{record_id}/diagnosis 200",
        "POST /v1/records/{record_id}/diagnoses 201",
        "POST /v1/records 201 diagnosis",
        "GET /v1/records/{record_id} 200 diagnosis",
        "GET /v1/records 200 items[].diagnosis",
        "GET /v1/diagnoses 200 items[]",
        "POST /v1/simulations 201 diagnosis",
    }
    assert expected <= set(found), sorted(found)
    for where, schema in found.items():
        assert set(schema["properties"]) == set(DiagnosisRead.model_fields), where
        undescribed = [n for n, p in schema["properties"].items() if not p.get("description")]
        assert undescribed == [], where


def test_the_api_description_is_for_users(client) -> None:
    description = client.app.openapi()["info"]["description"]
    assert description.startswith("Condition monitoring of rolling-element bearings.")
    assert "Imports flow" not in description and "``" not in description
