"""Pure ASGI middleware (no ``BaseHTTPMiddleware``): request ids, the access log, the body
size limit and the body read timeout."""

from __future__ import annotations

import logging
import re
import time
import uuid
from collections.abc import Mapping
from typing import Any, Final

import anyio
from starlette.datastructures import Headers, MutableHeaders
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.logging import CLIENT_REQUEST_ID, REQUEST_ID
from service.problems import REQUEST_ID_HEADER, body_too_large_problem, problem, send_problem

access_logger = logging.getLogger("service.access")

_VALID_REQUEST_ID: Final = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")
_PROBES: Final = frozenset({"/livez", "/readyz"})


class RequestIdMiddleware:
    """Give every request an id drawn by the server (a UUID4 hex), sent back as
    ``X-Request-ID``.

    The id is kept in ``request.state.request_id`` for problem bodies and the audit log, and in
    :data:`service.logging.REQUEST_ID` for every log line written while the request is served.
    A well-formed ``X-Request-ID`` the client sent is kept beside it
    (``request.state.client_request_id``, the audit entry's ``client_request_id``), never in
    its place: two clients may send one id, and the audit log must tell their requests apart.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        given = Headers(scope=scope).get(REQUEST_ID_HEADER)
        request_id = uuid.uuid4().hex
        state = scope.setdefault("state", {})
        state["request_id"] = request_id
        client_request_id = given if given and _VALID_REQUEST_ID.match(given) else None
        state["client_request_id"] = client_request_id

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                if REQUEST_ID_HEADER not in headers:
                    headers.append(REQUEST_ID_HEADER, request_id)
            await send(message)

        token = REQUEST_ID.set(request_id)
        client_token = CLIENT_REQUEST_ID.set(client_request_id)
        try:
            await self.app(scope, receive, send_with_id)
        finally:
            CLIENT_REQUEST_ID.reset(client_token)
            REQUEST_ID.reset(token)


class AccessLogMiddleware:
    """One ``service.access`` line per request: method, path template, status, duration, key id.

    The path is the matched route's template (``/v1/plans/{plan_id}``), ``(unmatched)`` when no
    route matched: never the raw path nor the query, which may name a patient. The key id is
    what :func:`service.auth.dependencies.require_roles` left in ``scope["state"]["key_id"]``.
    A health probe's success (``/livez``, ``/readyz`` below 400) is logged at debug, not info.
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


class BodyLimitMiddleware:
    """Answer 413 (problem+json) to a request body over ``max_body_bytes`` (or over the
    path's own limit in ``larger_bodies``).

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
        limit = self.larger_bodies.get(scope["path"], self.max_body_bytes)
        declared = Headers(scope=scope).get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > limit:
            await send_problem(scope, send, body_too_large_problem(limit))
            return

        received = 0

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise _AbortedRead(body_too_large_problem(limit))
            return message

        await _refusing_aborted_reads(self.app, scope, counting_receive, send)


class _AbortedRead(Exception):
    """A body read given up on by a middleware; ``problem`` is its answer."""

    def __init__(self, problem: dict[str, Any], headers: dict[str, str] | None = None) -> None:
        super().__init__(problem["detail"])
        self.problem = problem
        self.headers = headers or {}


async def _refusing_aborted_reads(app: ASGIApp, scope: Scope, receive: Receive, send: Send) -> None:
    """Run ``app`` reading through ``receive``, which may raise :class:`_AbortedRead`: then
    whatever the app answers to the aborted read is dropped, and the read's problem is the
    answer (unless the app had begun answering before)."""
    aborted: _AbortedRead | None = None
    response_started = False

    async def guarded_receive() -> Message:
        nonlocal aborted
        try:
            return await receive()
        except _AbortedRead as exc:
            aborted = exc
            raise

    async def guarded_send(message: Message) -> None:
        nonlocal response_started
        if aborted is not None:
            return
        if message["type"] == "http.response.start":
            response_started = True
        await send(message)

    try:
        await app(scope, guarded_receive, guarded_send)
    except _AbortedRead:
        pass
    if aborted is not None and not response_started:
        await send_problem(scope, send, aborted.problem, aborted.headers)


class BodyTimeoutMiddleware:
    """Answer 408 (problem+json) to a request whose body takes longer than ``timeout_s`` to
    arrive: uvicorn's h11 protocol has no read timeout of its own, so a client sending a byte
    a minute would hold a connection and a request slot for ever.

    Only the body's arrival is timed (from the first read of it to its last part); waiting for
    a disconnect after the body, as streaming responses do, is not.
    """

    def __init__(self, app: ASGIApp, *, timeout_s: float) -> None:
        self.app = app
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        deadline: float | None = None
        complete = False

        async def timed_receive() -> Message:
            nonlocal deadline, complete
            if complete:
                return await receive()
            if deadline is None:
                deadline = anyio.current_time() + self.timeout_s
            try:
                with anyio.fail_after(max(0.0, deadline - anyio.current_time())):
                    message = await receive()
            except TimeoutError:
                raise _AbortedRead(self._problem(), {"Connection": "close"}) from None
            if message["type"] != "http.request" or not message.get("more_body", False):
                complete = True
            return message

        await _refusing_aborted_reads(self.app, scope, timed_receive, send)

    def _problem(self) -> dict[str, Any]:
        return problem(
            408,
            code="body_timeout",
            title="The request body came too slowly",
            detail=(
                f"The request body did not arrive within {self.timeout_s:g} s; send it again, "
                "whole."
            ),
            values={"timeout_s": self.timeout_s},
        )


#: Path prefixes whose answers carry patient data (or key text): no cache may keep them.
_NO_STORE_PREFIXES: Final = ("/v1/", "/app/")
#: Except the pages' own static files (stylesheet, scripts), which are the same for everyone.
_CACHEABLE_PREFIXES: Final = ("/app/static/",)
_FRAME_ANCESTORS: Final = "frame-ancestors 'none'"


class SecurityHeadersMiddleware:
    """The headers every answer of its kind carries, whichever route (or refusal) made it:

    - ``X-Content-Type-Options: nosniff`` on every answer;
    - ``Cache-Control: private, no-store`` on every answer of ``/v1/`` and ``/app/`` (patient
      data, plans, check-ups, audit entries, key text) but the pages' static files;
    - on every HTML answer, ``X-Frame-Options: DENY`` and ``frame-ancestors 'none'`` in its
      ``Content-Security-Policy`` (added to the page's own policy), so that no other site can
      frame a page or a printable prescription to trick a click.

    A header a route set itself is kept.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = str(scope.get("path", ""))
        no_store = path.startswith(_NO_STORE_PREFIXES) and not path.startswith(_CACHEABLE_PREFIXES)

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = MutableHeaders(scope=message)
                headers.setdefault("X-Content-Type-Options", "nosniff")
                if no_store:
                    headers.setdefault("Cache-Control", "private, no-store")
                if headers.get("content-type", "").lower().startswith("text/html"):
                    headers.setdefault("X-Frame-Options", "DENY")
                    policy = headers.get("content-security-policy")
                    if policy is None:
                        headers["Content-Security-Policy"] = _FRAME_ANCESTORS
                    elif "frame-ancestors" not in policy:
                        headers["Content-Security-Policy"] = f"{policy}; {_FRAME_ANCESTORS}"
            await send(message)

        await self.app(scope, receive, send_with_headers)
