"""The OpenAPI description of the problem+json error answers (RFC 9457).

Every ``/v1`` operation lists them, so the schema tells clients the truth: FastAPI's own
``HTTPValidationError`` 422 is replaced, since service/errors.py renders every error,
validation errors included, as a problem.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from service.errors import PROBLEM_JSON


class ProblemDetail(BaseModel):
    """One validation error of a 422."""

    loc: list[str | int] = Field(description="Where: body, query, path, header, form, ...")
    msg: str = Field(description="What is wrong.")
    type: str = Field(description="Machine-readable kind of error.")


class Problem(BaseModel):
    """An error answer (RFC 9457 problem details)."""

    type: str = Field(default="about:blank", description="Problem type URI.")
    title: str = Field(description="Short summary of the status.")
    status: int = Field(description="The HTTP status code.")
    detail: str = Field(description="What is wrong with this request, precisely.")
    instance: str | None = Field(default=None, description="The path of the request.")
    errors: list[ProblemDetail] | None = Field(
        default=None, description="Validation errors, one per field (422)."
    )


_DESCRIPTIONS = {
    400: "Malformed request (e.g. a body that does not match its Content-Length).",
    401: "Missing or invalid API key (`Authorization: Bearer <key>`).",
    403: "The API key is read-only.",
    404: "No such object in your organization.",
    409: "Conflict with an existing object (e.g. a duplicate name).",
    413: "Body or sample count over the configured limit.",
    415: "Unsupported content type.",
    422: "Invalid parameters, body or samples (the detail says which).",
    503: "The worker process running the diagnosis died; retry (Retry-After).",
    507: "The samples could not be stored (disk full or failing); nothing was recorded.",
}


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` entries for ``statuses`` (see :func:`as_problem_json`)."""
    return {status: {"description": _DESCRIPTIONS[status], "model": Problem} for status in statuses}


def as_problem_json(schema: dict[str, Any]) -> dict[str, Any]:
    """Move the error answers of an OpenAPI document under ``application/problem+json``.

    FastAPI puts a response model under the route's media type; ours are problems.
    """
    for operations in schema.get("paths", {}).values():
        for operation in operations.values():
            for status, response in operation.get("responses", {}).items():
                content = response.get("content", {})
                if str(status).startswith(("4", "5")) and "application/json" in content:
                    content[PROBLEM_JSON] = content.pop("application/json")
    components = schema.get("components", {}).get("schemas", {})
    text = str(schema.get("paths", {}))
    for unused in ("HTTPValidationError", "ValidationError"):
        if unused in components and f"/{unused}'" not in text:
            del components[unused]
    return schema
