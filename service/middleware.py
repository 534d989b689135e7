"""Pure ASGI middleware (no ``BaseHTTPMiddleware``): request ids, the access log and the body
size limit."""

from __future__ import annotations

import logging
import re
import time
import uuid
from collections.abc import Mapping
from typing import Final

from starlette.datastructures import Headers, MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.logging import REQUEST_ID
from service.problems import REQUEST_ID_HEADER, body_too_large_problem, send_problem

access_logger = logging.getLogger("service.access")

_VALID_REQUEST_ID: Final = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")
_PROBES: Final = frozenset({"/livez", "/readyz"})


class RequestIdMiddleware:
    """Echo a well-formed ``X-Request-ID`` (or make one, a UUID4 hex) on every response.

    The id is kept in ``request.state.request_id`` for problem bodies and in
    :data:`service.logging.REQUEST_ID` for every log line written while the request is served.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = Headers(scope=scope).get(REQUEST_ID_HEADER)
        request_id = given if given and _VALID_REQUEST_ID.match(given) else uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = request_id

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                if REQUEST_ID_HEADER not in headers:
                    headers.append(REQUEST_ID_HEADER, request_id)
            await send(message)

        token = REQUEST_ID.set(request_id)
        try:
            await self.app(scope, receive, send_with_id)
        finally:
            REQUEST_ID.reset(token)


class AccessLogMiddleware:
    """One ``service.access`` line per request: method, path template, status, duration, key id.

    The path is the matched route's template (``/v1/plans/{plan_id}``), ``(unmatched)`` when no
    route matched: never the raw path nor the query, which may name a patient. The key id is
    what :func:`service.trust.auth.require_roles` left in ``scope["state"]["key_id"]``. A health
    probe's success (``/livez``, ``/readyz`` below 400) is logged at debug, not info.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        status = 500  # what the server answers if the application fails before answering

        async def send_noting_status(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, send_noting_status)
        finally:
            route = scope.get("route")
            path = getattr(route, "path", None) or "(unmatched)"
            method = str(scope.get("method", "?"))
            duration_ms = round((time.perf_counter() - started) * 1000, 1)
            key_id = scope.get("state", {}).get("key_id")
            # Health probes come every few seconds: their successes are logged at debug only.
            level = logging.DEBUG if path in _PROBES and status < 400 else logging.INFO
            access_logger.log(
                level,
                "%s %s %d %.1f ms key=%s",
                method,
                path,
                status,
                duration_ms,
                key_id or "-",
                extra={
                    "method": method,
                    "path": path,
                    "status": status,
                    "duration_ms": duration_ms,
                    "key_id": key_id,
                },
            )


class _BodyTooLarge(Exception):
    pass


class BodyLimitMiddleware:
    """Answer 413 (problem+json) to a request body over ``max_body_bytes``.

    A ``Content-Length`` over the limit is refused before anything is read; a body without one
    (chunked) or lying about it is counted as it streams in, and refused as soon as the count
    passes the limit, whatever the application was doing with it.
    """

    def __init__(
        self,
        app: ASGIApp,
        *,
        max_body_bytes: int,
        larger_bodies: Mapping[str, int] | None = None,
    ) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes
        #: Paths (exact) whose bodies have a limit of their own (image uploads), bytes.
        self.larger_bodies = dict(larger_bodies or {})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = scope.get("state", {}).get("request_id")
        limit = self.larger_bodies.get(scope["path"], self.max_body_bytes)
        declared = Headers(scope=scope).get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await send_problem(
                send,
                body_too_large_problem(limit),
                instance=scope["path"],
                request_id=request_id,
            )
            return

        received = 0
        exceeded = False
        response_started = False

        async def counting_receive() -> Message:
            nonlocal received, exceeded
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    exceeded = True
                    raise _BodyTooLarge
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal response_started
            if exceeded:
                return  # whatever the app answers to the aborted read, the answer is 413
            if message["type"] == "http.response.start":
                response_started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except _BodyTooLarge:
            pass
        if exceeded and not response_started:
            await send_problem(
                send,
                body_too_large_problem(limit),
                instance=scope["path"],
                request_id=request_id,
            )
