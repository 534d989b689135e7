"""The problems as the OpenAPI document describes them: the responses of each status, and the
security, media-type and step-limit problems written into the document."""

from __future__ import annotations

from typing import Any, Final

from service.problems.document import PROBLEM_JSON, Problem

_DESCRIPTIONS: Final = {
    400: (
        "The body is not JSON: not UTF-8, not valid JSON, a key twice in one object, nested "
        "more than 32 deep, or an integer of more than 4300 digits (the code says which)."
    ),
    401: (
        "No API key, or an unknown or revoked one (Authorization: Bearer <key>); the answer "
        "carries WWW-Authenticate: Bearer."
    ),
    403: "The API key's role may not do this.",
    404: "No such resource.",
    409: "A request with this Idempotency-Key is still being served; retry after Retry-After.",
    413: "The body is larger than GSFIXATOR_MAX_BODY_BYTES.",
    415: (
        "The body is not sent as JSON: Content-Type must be application/json or an "
        "application/*+json type (Accept-Post names them)."
    ),
    422: (
        "Invalid input (the errors name each field), a correction the model refuses, or an "
        "Idempotency-Key already used for another request."
    ),
    429: (
        "Too many plans asked with this API key this minute (GSFIXATOR_PLANS_PER_MINUTE), or "
        "too many invalid keys from this address; retry after Retry-After."
    ),
    500: "Unexpected failure (logged with the request id).",
    503: "The database is unreachable, overloaded or not migrated; retry after Retry-After.",
}


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` of a route: each status documented as a :class:`Problem`."""
    return {status: {"model": Problem, "description": _DESCRIPTIONS[status]} for status in statuses}


def document_security_problems(openapi: dict[str, Any]) -> dict[str, Any]:
    """Give every operation that needs a key (``security``) its 401 and 403 problems, and its
    429 (an address that sent too many invalid keys is refused before its key is read)."""
    for path_item in openapi.get("paths", {}).values():
        for operation in path_item.values():
            if not operation.get("security"):
                continue
            responses = operation.setdefault("responses", {})
            for status in (401, 403, 429):
                responses.setdefault(
                    str(status),
                    {
                        "description": _DESCRIPTIONS[status],
                        "content": {
                            "application/json": {"schema": {"$ref": "#/components/schemas/Problem"}}
                        },
                    },
                )
    return openapi


def document_media_type_problems(openapi: dict[str, Any]) -> dict[str, Any]:
    """Give every operation that takes a body its 415 problem (:mod:`service.body_checks`)."""
    for path_item in openapi.get("paths", {}).values():
        for operation in path_item.values():
            if "requestBody" not in operation:
                continue
            operation.setdefault("responses", {}).setdefault(
                "415",
                {
                    "description": _DESCRIPTIONS[415],
                    "content": {
                        "application/json": {"schema": {"$ref": "#/components/schemas/Problem"}}
                    },
                },
            )
    return openapi


def document_problem_media_type(openapi: dict[str, Any]) -> dict[str, Any]:
    """Rewrite an OpenAPI document so every 4xx/5xx body is ``application/problem+json``."""
    for path_item in openapi.get("paths", {}).values():
        for operation in path_item.values():
            for status, response in operation.get("responses", {}).items():
                content = response.get("content", {})
                if status[:1] in ("4", "5") and "application/json" in content:
                    content[PROBLEM_JSON] = content.pop("application/json")
    return openapi


def document_steps_limit(openapi: dict[str, Any], max_steps: int) -> dict[str, Any]:
    """Advertise ``correction.steps``' maximum as this service's limit (``GSFIXATOR_MAX_STEPS``),
    the bound it answers ``too_many_steps`` past, rather than the schema's hard ceiling."""
    from service.settings import STEPS_HARD_LIMIT

    for component in openapi.get("components", {}).get("schemas", {}).values():
        steps = component.get("properties", {}).get("steps", {})
        for variant in [steps, *steps.get("anyOf", [])]:
            if variant.get("type") == "integer" and variant.get("maximum") == STEPS_HARD_LIMIT:
                variant["maximum"] = max_steps
    return openapi
