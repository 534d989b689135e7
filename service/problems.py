"""RFC 9457 problem details: the ONLY place where HTTP errors are shaped.

Every error the service answers is ``application/problem+json``::

    {"type": "https://gsfixator.example/problems/validation", "title": "...", "status": 422,
     "detail": "...", "instance": "/v1/plans", "request_id": "...",
     "errors": [{"pointer": "/measurements/b_mm", "detail": "...", "code": "..."}]}

``errors[].pointer`` is an RFC 6901 JSON Pointer into the request body; an error in a query
or path parameter names it in ``errors[].parameter`` instead. The body builders
(:func:`validation_problem`, :func:`fixator_problem`, ...) are plain functions so the command
line prints the very bodies the API sends.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from http import HTTPStatus
from typing import Any, Final

from fastapi import FastAPI, Request
from fastapi import routing as fastapi_routing
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import exc as sa_exc
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import Send

from gsfixator_core import Measurements
from gsfixator_core.errors import FixatorError, InvalidInputError, PlanRefusedError

PROBLEM_JSON: Final = "application/problem+json"
PROBLEM_BASE: Final = "https://gsfixator.example/problems/"
REQUEST_ID_HEADER: Final = "X-Request-ID"

logger = logging.getLogger("service.problems")


class FieldProblem(BaseModel):
    """One invalid input."""

    model_config = ConfigDict(extra="forbid")

    pointer: str | None = Field(
        None, description="RFC 6901 JSON Pointer into the request body ('' = the whole body)."
    )
    parameter: str | None = Field(None, description="The query or path parameter, if not body.")
    expression: str | None = Field(
        None,
        description=(
            "Where in a FHIR Bundle (FHIRPath, e.g. Bundle.entry[3].resource.valueQuantity.unit), "
            "for a request sent as application/fhir+json."
        ),
    )
    detail: str = Field(..., description="What is wrong with it.")
    code: str = Field(..., description="Machine-readable kind (pydantic's or the core's).")


class Problem(BaseModel):
    """An RFC 9457 problem details object (media type application/problem+json)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(..., description="URI of the kind of problem.")
    title: str = Field(..., description="Short summary of the kind of problem.")
    status: int = Field(..., description="The HTTP status code.")
    detail: str = Field(..., description="What happened in this occurrence.")
    instance: str | None = Field(None, description="The request path of this occurrence.")
    request_id: str | None = Field(None, description="The X-Request-ID of the request.")
    code: str | None = Field(None, description="Machine-readable kind of a domain error.")
    errors: list[FieldProblem] | None = Field(None, description="The invalid inputs, if any.")
    values: dict[str, float | str | list[str]] | None = Field(
        None,
        description=(
            "The values behind the problem: the numbers of a domain error (unit in each key), "
            "or, for a 403, the key's `role` and the `allowed_roles` (a list) of the operation."
        ),
    )


class HTTPProblem(Exception):
    """Raise from a route to answer with a problem (shaped by :func:`problem`)."""

    def __init__(
        self,
        status: int,
        code: str,
        detail: str,
        *,
        title: str | None = None,
        errors: Sequence[Mapping[str, Any]] | None = None,
        values: Mapping[str, float | str | list[str] | None] | None = None,
        headers: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(detail)
        self.body = problem(
            status, code=code, title=title, detail=detail, errors=errors, values=values
        )
        self.headers = dict(headers or {})


class ProblemResponse(JSONResponse):
    """A JSON response with media type ``application/problem+json``."""

    media_type = PROBLEM_JSON


# --- bodies -----------------------------------------------------------------------------------


def problem(
    status: int,
    *,
    code: str | None = None,
    title: str | None = None,
    detail: str,
    errors: Sequence[Mapping[str, Any]] | None = None,
    values: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A problem body. ``code`` gives the type URI; without it the type is ``about:blank``."""
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + code if code else "about:blank",
        "title": title or HTTPStatus(status).phrase,
        "status": status,
        "detail": detail,
    }
    if code:
        body["code"] = code
    if errors:
        body["errors"] = [dict(error) for error in errors]
    if values:
        body["values"] = _finite_values(values)
    return body


def json_pointer(path: Iterable[str | int]) -> str:
    """RFC 6901 JSON Pointer of a path (``("measurements", "b_mm")`` -> ``/measurements/b_mm``)."""
    return "".join("/" + str(part).replace("~", "~0").replace("/", "~1") for part in path)


def field_pointer(field: str) -> str:
    """JSON Pointer of a core error's dotted field (``"frame.distal_ring_sides_mm"``)."""
    return json_pointer(field.split("."))


#: Where the request carries each quantity a core error names (``FixatorError.field``, whose
#: first dotted part is looked up here; the rest follows, e.g. ``structures_at_risk.0...``).
#: A name not listed is a path into the request already (the service's own errors).
_REQUEST_PATHS: Final[dict[str, tuple[str, ...]]] = {
    **{
        name: ("measurements", name)
        for name in (f.name for f in dataclasses.fields(Measurements))
        if name != "mounting_case"
    },
    **{
        name: ("frame", name)
        for name in (
            "proximal_ring_sides_mm",
            "distal_ring_sides_mm",
            "proximal_joints_mm",
            "distal_joints_mm",
        )
    },
    **{
        name: ("correction", name)
        for name in (
            "steps",
            "days",
            "start_date",
            "adjustments_per_day",
            "max_rate_mm_per_day",
            "trajectory",
            "structures_at_risk",
            "overrides",
            "uncertainty_trials",
        )
    },
    "uncertainty_sd": ("uncertainty", "sd"),
    "revision_start": ("parent_id",),
}


def core_pointer(field: str) -> str:
    """JSON Pointer into the request of the quantity a core error names.

    ``"beta_L_prox_deg"`` -> ``/measurements/beta_L_prox_deg``, ``"steps"`` ->
    ``/correction/steps``, ``"revision_start"`` -> ``/parent_id`` (the plan whose settings the
    revision starts from); a field that is a request path already keeps it
    (``"correction.start_date"`` -> ``/correction/start_date``).
    """
    first, *rest = field.split(".")
    return json_pointer((*_REQUEST_PATHS.get(first, (first,)), *rest))


def validation_problem(
    errors: Sequence[Mapping[str, Any]], *, max_steps: int | None = None
) -> dict[str, Any]:
    """The problem of a failed request validation: 400 for unparsable JSON, else 422.

    ``errors`` are pydantic/FastAPI error dicts whose ``loc`` starts with where the input came
    from (``"body"``, ``"query"``, ``"path"``, ``"header"``); the CLI passes ``("body", ...)``.
    ``correction.steps`` over the schema's ceiling is told as the service's own limit
    (``max_steps``, ``GSFIXATOR_MAX_STEPS``): one limit, one code, ``too_many_steps``.
    """
    over = [error for error in errors if _steps_over_limit(error)]
    if over:
        limit = max_steps if max_steps is not None else _steps_ceiling()
        if len(errors) == 1:
            return _too_many_steps(over[0].get("input"), limit)
        errors = [
            _steps_entry(error, limit) if _steps_over_limit(error) else error for error in errors
        ]
    for error in errors:
        if error.get("type") == "json_invalid":
            loc = tuple(error.get("loc", ()))
            position = loc[1] if len(loc) > 1 else None
            reason = (error.get("ctx") or {}).get("error", error.get("msg", "JSON decode error"))
            where = f" at character {position}" if isinstance(position, int) else ""
            return problem(
                400,
                code="invalid_json",
                title="The request body is not valid JSON",
                detail=f"The request body is not valid JSON: {reason}{where}.",
            )
    entries = [_field_problem(error) for error in errors]
    if len(entries) == 1:
        only = entries[0]
        where = only.get("pointer") or only.get("parameter") or "the body"
        detail = f"{where}: {only['detail']}"
    else:
        detail = f"{len(entries)} inputs are invalid; see errors."
    return problem(
        422, code="validation", title="The request is invalid", detail=detail, errors=entries
    )


_STEPS_LOC: Final = ("body", "correction", "steps")


def _steps_over_limit(error: Mapping[str, Any]) -> bool:
    return error.get("type") == "less_than_equal" and tuple(error.get("loc", ())) == _STEPS_LOC


def _steps_ceiling() -> int:
    from service.settings import STEPS_HARD_LIMIT

    return STEPS_HARD_LIMIT


class StepLimitError(InvalidInputError):
    """More correction steps than this service allows (``GSFIXATOR_MAX_STEPS``)."""

    code = "too_many_steps"


def _too_many_steps(steps: Any, limit: int) -> dict[str, Any]:
    # The very problem the planning's limits raise for steps over GSFIXATOR_MAX_STEPS.
    return fixator_problem(
        StepLimitError(
            f"{steps} steps asked, this service gives at most {limit}",
            field="correction.steps",
            values={"steps": steps, "max_steps": limit},
        )
    )


def _steps_entry(error: Mapping[str, Any], limit: int) -> dict[str, Any]:
    message = f"{error.get('input')} steps asked, this service gives at most {limit}"
    return {**error, "msg": message, "type": "too_many_steps"}


def fixator_problem(exc: FixatorError) -> dict[str, Any]:
    """The problem of a domain error of the core: 422, typed by the error's code."""
    refused = isinstance(exc, PlanRefusedError)
    kind = exc.code.replace("_", " ")
    if refused:
        title = "Plan refused" if exc.code == PlanRefusedError.code else f"Plan refused: {kind}"
    else:
        title = kind[:1].upper() + kind[1:]
    errors = None
    if exc.field:
        errors = [{"pointer": core_pointer(exc.field), "detail": exc.reason, "code": exc.code}]
    body = problem(422, code=exc.code, title=title, detail=exc.reason, errors=errors)
    body["values"] = _finite_values(exc.values)
    return body


def internal_problem() -> dict[str, Any]:
    """The problem of an unexpected failure: nothing of the internals is told."""
    return problem(
        500,
        code="internal_error",
        title="Internal server error",
        detail="The service failed unexpectedly; the failure is logged with the request id.",
    )


def storage_unavailable_problem() -> dict[str, Any]:
    """The problem of a database that cannot be reached or is overloaded (503): nothing was
    stored, the client may retry."""
    return problem(
        503,
        code="storage_unavailable",
        title="Storage unavailable",
        detail=(
            "The plan database could not be reached or did not answer in time; nothing was "
            "stored. Retry after the Retry-After delay."
        ),
    )


def body_too_large_problem(limit_bytes: int) -> dict[str, Any]:
    """The problem of a request body over the size limit (413)."""
    return problem(
        413,
        code="body_too_large",
        title="Request body too large",
        detail=f"The request body exceeds the limit of {limit_bytes} bytes.",
        values={"max_body_bytes": limit_bytes},
    )


def _field_problem(error: Mapping[str, Any]) -> dict[str, Any]:
    loc = tuple(error.get("loc", ()))
    entry: dict[str, Any]
    if loc and loc[0] in ("query", "path", "header", "cookie"):
        entry = {"parameter": ".".join(str(part) for part in loc[1:])}
    else:
        entry = {"pointer": json_pointer(loc[1:] if loc[:1] == ("body",) else loc)}
    entry["detail"] = str(error.get("msg", "invalid"))
    entry["code"] = str(error.get("type", "invalid"))
    return entry


def _finite_values(values: Mapping[str, Any]) -> dict[str, Any]:
    # JSON has no NaN: a non-finite number is told as text rather than dropped.
    return {
        key: (str(value) if isinstance(value, float) and not math.isfinite(value) else value)
        for key, value in values.items()
    }


# --- HTTP -------------------------------------------------------------------------------------


def problem_response(
    request: Request, body: Mapping[str, Any], headers: Mapping[str, str] | None = None
) -> ProblemResponse:
    """``body`` as a response to ``request`` (``instance`` and ``request_id`` filled in)."""
    full = {**body, "instance": request.url.path}
    request_id = getattr(request.state, "request_id", None)
    response_headers = dict(headers or {})
    if request_id:
        full["request_id"] = request_id
        response_headers.setdefault(REQUEST_ID_HEADER, request_id)
    return ProblemResponse(full, status_code=int(body["status"]), headers=response_headers)


async def send_problem(
    send: Send,
    body: Mapping[str, Any],
    *,
    instance: str,
    request_id: str | None,
    headers: Mapping[str, str] | None = None,
) -> None:
    """Send a problem from pure ASGI middleware (before any route ran)."""
    full = {**body, "instance": instance}
    extra = [(name.lower().encode(), value.encode()) for name, value in (headers or {}).items()]
    headers_out: list[tuple[bytes, bytes]] = [(b"content-type", PROBLEM_JSON.encode()), *extra]
    if request_id:
        full["request_id"] = request_id
        headers_out.append((REQUEST_ID_HEADER.lower().encode(), request_id.encode()))
    content = ProblemResponse(full).body
    headers_out.append((b"content-length", str(len(content)).encode()))
    await send(
        {"type": "http.response.start", "status": int(body["status"]), "headers": headers_out}
    )
    await send({"type": "http.response.body", "body": content})


def _on_validation_error(request: Request, exc: Exception) -> ProblemResponse:
    assert isinstance(exc, RequestValidationError)
    refused = getattr(request.state, "refused_body", None)
    if isinstance(refused, dict):  # a body an edge could not read (a FHIR Bundle)
        return problem_response(request, refused)
    settings = getattr(request.app.state, "settings", None)
    max_steps = getattr(settings, "max_steps", None)
    return problem_response(request, validation_problem(exc.errors(), max_steps=max_steps))


def _on_fixator_error(request: Request, exc: Exception) -> ProblemResponse:
    assert isinstance(exc, FixatorError)
    return problem_response(request, fixator_problem(exc))


def _on_http_problem(request: Request, exc: Exception) -> ProblemResponse:
    assert isinstance(exc, HTTPProblem)
    return problem_response(request, exc.body, exc.headers)


def _on_http_exception(request: Request, exc: Exception) -> ProblemResponse:
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail if isinstance(exc.detail, str) else HTTPStatus(exc.status_code).phrase
    headers = dict(exc.headers or {})
    if exc.status_code == 404 and detail == "Not Found":
        detail = f"There is nothing at {request.url.path}."
    if exc.status_code == 405:
        # Starlette names the methods of the first route of the path only.
        allowed = allowed_methods(request)
        headers["Allow"] = ", ".join(allowed)
        detail = (
            f"{request.method} is not allowed on {request.url.path}; it allows {headers['Allow']}."
        )
    return problem_response(request, problem(exc.status_code, detail=detail), headers)


def flat_routes(app: Any) -> list[Any]:
    """The application's routes in the order they are matched, included routers flattened:
    each has ``path_regex`` and ``methods`` (and ``original_route``, the route declared)."""
    iterate = getattr(fastapi_routing, "iter_route_contexts", None)
    return list(app.routes) if iterate is None else list(iterate(app.routes))


def route_path(scope: Mapping[str, Any]) -> str:
    """The path a route matches: the request's, less the ``root_path`` it is mounted at."""
    path = str(scope["path"])
    root = str(scope.get("root_path", ""))
    return path[len(root) :] if root and path.startswith(root) else path


def allowed_methods(request: Request) -> list[str]:
    """Every method of every route of the request's path (the ``Allow`` of a 405)."""
    path = route_path(request.scope)
    methods: set[str] = set()
    for route in flat_routes(request.app):
        regex = getattr(route, "path_regex", None)
        if regex is not None and regex.match(path):
            methods.update(getattr(route, "methods", None) or ())
    order = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")
    return sorted(methods, key=lambda m: (order.index(m) if m in order else len(order), m))


def _on_storage_unavailable(request: Request, exc: Exception) -> ProblemResponse:
    # Connection refused, server gone, lock or pool timeout: a fault of the moment, not a bug.
    logger.warning(
        "database unavailable: %s (request_id=%s)",
        type(exc).__name__,
        getattr(request.state, "request_id", None),
    )
    return problem_response(request, storage_unavailable_problem(), {"Retry-After": "1"})


def _on_data_error(request: Request, exc: Exception) -> ProblemResponse:
    # The database refused a value the validation let through (PostgreSQL refuses NUL bytes
    # in text): the request's fault, said without echoing the value.
    logger.warning(
        "database refused a value: %s (request_id=%s)",
        type(exc).__name__,
        getattr(request.state, "request_id", None),
    )
    return problem_response(
        request,
        problem(
            422,
            code="invalid_value",
            title="The request is invalid",
            detail="A value of the request cannot be stored or searched (e.g. a NUL character).",
        ),
    )


def _on_unexpected(request: Request, exc: Exception) -> ProblemResponse:
    request_id = getattr(request.state, "request_id", None)
    # The route's template, never the raw path: a client may put anything in a path.
    template = getattr(request.scope.get("route"), "path", None) or "(unmatched)"
    logger.error(
        "unhandled %s on %s %s (request_id=%s, client_request_id=%s)",
        type(exc).__name__,
        request.method,
        template,
        request_id,
        getattr(request.state, "client_request_id", None),
        exc_info=exc,
        extra={"request_id": request_id},
    )
    return problem_response(request, internal_problem())


ProblemObserver = Callable[[Request, int], None]
"""Told ``(request, status)`` of every 4xx problem a route (or its dependencies) answers."""


def install(app: FastAPI, observe: ProblemObserver | None = None) -> None:
    """Register the problem handlers on ``app``; ``observe`` hears of every 4xx they answer
    (the audit log records refused requests through it)."""

    def observed(handler: Callable[[Request, Exception], ProblemResponse]) -> Any:
        if observe is None:
            return handler

        def handle(request: Request, exc: Exception) -> ProblemResponse:
            response = handler(request, exc)
            observe(request, response.status_code)
            return response

        return handle

    app.add_exception_handler(RequestValidationError, observed(_on_validation_error))
    app.add_exception_handler(FixatorError, observed(_on_fixator_error))
    app.add_exception_handler(HTTPProblem, observed(_on_http_problem))
    app.add_exception_handler(StarletteHTTPException, observed(_on_http_exception))
    app.add_exception_handler(sa_exc.DataError, observed(_on_data_error))
    app.add_exception_handler(sa_exc.OperationalError, _on_storage_unavailable)
    app.add_exception_handler(sa_exc.InterfaceError, _on_storage_unavailable)
    app.add_exception_handler(sa_exc.TimeoutError, _on_storage_unavailable)
    app.add_exception_handler(Exception, _on_unexpected)


# --- OpenAPI ----------------------------------------------------------------------------------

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
