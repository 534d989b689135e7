"""The exception handlers that answer every error as a problem, and :func:`install`, which puts
them on the application; :func:`send_problem` answers one from ASGI middleware."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from http import HTTPStatus
from typing import Any

import anyio
import anyio.to_thread
from fastapi import FastAPI, Request
from fastapi import routing as fastapi_routing
from fastapi.exceptions import RequestValidationError
from sqlalchemy import exc as sa_exc
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import Scope, Send

from gsfixator_core.errors import FixatorError
from service.problems.bodies import (
    fixator_problem,
    internal_problem,
    storage_unavailable_problem,
    validation_problem,
)
from service.problems.document import (
    PROBLEM_JSON,
    REQUEST_ID_HEADER,
    HTTPProblem,
    ProblemResponse,
    problem,
)
from service.threads import side_limiter

logger = logging.getLogger("service.problems")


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
    scope: Scope,
    send: Send,
    body: Mapping[str, Any],
    headers: Mapping[str, str] | None = None,
) -> None:
    """Send a problem from pure ASGI middleware (before any route ran), its ``instance`` the
    request's path and its ``request_id`` the one the request-id middleware put in the
    scope's state (none when it has not run)."""
    full = {**body, "instance": scope["path"]}
    request_id = scope.get("state", {}).get("request_id")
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


def install(app: FastAPI, observe: ProblemObserver | None = None) -> None:
    """Register the problem handlers on ``app``; ``observe`` hears of every 4xx they answer
    (the audit log records refused requests through it)."""

    def on_loop(
        handler: Callable[[Request, Exception], ProblemResponse], *, observed: bool = True
    ) -> Any:
        # async: a sync handler would be run on the routes' thread, behind every plan in
        # flight (service.threads); building a problem does no I/O, and the audit entry of a
        # 4xx is written on the side threads.
        async def handle(request: Request, exc: Exception) -> ProblemResponse:
            response = handler(request, exc)
            status = response.status_code
            if observed and observe is not None and 400 <= status < 500:
                await anyio.to_thread.run_sync(
                    observe, request, status, limiter=side_limiter(request.app)
                )
            return response

        return handle

    app.add_exception_handler(RequestValidationError, on_loop(_on_validation_error))
    app.add_exception_handler(FixatorError, on_loop(_on_fixator_error))
    app.add_exception_handler(HTTPProblem, on_loop(_on_http_problem))
    app.add_exception_handler(StarletteHTTPException, on_loop(_on_http_exception))
    app.add_exception_handler(sa_exc.DataError, on_loop(_on_data_error))
    for error in (sa_exc.OperationalError, sa_exc.InterfaceError, sa_exc.TimeoutError):
        app.add_exception_handler(error, on_loop(_on_storage_unavailable, observed=False))
    app.add_exception_handler(Exception, on_loop(_on_unexpected, observed=False))
