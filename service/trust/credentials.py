"""Credentials first: the API key of a request is checked before its body is read.

:class:`CredentialsMiddleware` (pure ASGI) sits outside the body checks: for a request to an
API route that needs a key (every route but the public ones and the pages, which have their
sessions), it answers **401** without reading, parsing or hashing the body when the request
has no key (``Authorization: Bearer <key>``), or a key that is unknown, wrong or revoked; a
key's lookup is one indexed query, run in a worker thread. So a megabyte with no key costs
what an empty request does, and the event loop goes on serving others meanwhile.

Bad keys are limited per client address (``GSFIXATOR_AUTH_FAILURES_PER_MINUTE``): past the
limit, a request with a key is answered **429** (with ``Retry-After``) before the key is even
looked up. Every refusal is recorded in the audit log, aggregated per client address
(:mod:`service.trust.refusals`). A valid key is left in ``scope["state"]``
(:data:`~service.auth.dependencies.AUTHENTICATED_KEY`) for
:func:`service.auth.dependencies.require_roles`, which checks its role.
"""

from __future__ import annotations

from typing import Any, Final
from urllib.parse import parse_qsl

import anyio
import anyio.to_thread
from fastapi.routing import APIRoute
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from service.auth.canonical import canonical_request
from service.auth.dependencies import (
    ACTION_ATTRIBUTE,
    AUTHENTICATED_KEY,
    PUBLIC_PATHS,
    ROLES_ATTRIBUTE,
    unauthenticated_problem,
)
from service.auth.limits import WindowCounter
from service.auth.principal import Origin
from service.db.engine import Database
from service.keys import service as keys
from service.problems import HTTPProblem, send_problem
from service.route_index import RouteIndex
from service.settings import Settings
from service.threads import side_limiter
from service.trust.refusals import RefusalTally, client_address, record_refusal

__all__ = ["SESSION_ATTRIBUTE", "CredentialsMiddleware", "too_many_problem"]

#: Attribute a page's dependency carries: its route is signed in with a session (checked by
#: :mod:`service.web.access`), not with a key.
SESSION_ATTRIBUTE: Final = "gsfixator_session"


def _key_action(route: Any) -> str | None:
    """The audit action of an API route that needs a key (``None``: it needs none here)."""
    declared = getattr(route, "original_route", route)
    if not isinstance(declared, APIRoute) or declared.path in PUBLIC_PATHS:
        return None
    stack = list(declared.dependant.dependencies)
    while stack:
        dependency = stack.pop()
        if getattr(dependency.call, SESSION_ATTRIBUTE, False):
            return None
        if getattr(dependency.call, ROLES_ATTRIBUTE, None) is not None:
            action = getattr(dependency.call, ACTION_ATTRIBUTE, None)
            return str(action) if action else f"http.{declared.name}"
        stack.extend(dependency.dependencies)
    return f"http.{declared.name}"  # declares no role: a key, then 403 (deny_undeclared)


def too_many_problem(what: str, retry_after_s: int) -> HTTPProblem:
    """The 429 of a limit reached (``what`` says which, in a sentence)."""
    return HTTPProblem(
        429,
        "too_many_requests",
        f"{what} Retry in {retry_after_s} s.",
        title="Too many requests",
        headers={"Retry-After": str(retry_after_s)},
        values={"retry_after_s": retry_after_s},
    )


class CredentialsMiddleware:
    """Refuse a request without a valid API key before anything reads its body."""

    def __init__(
        self, app: ASGIApp, *, settings: Settings, failures: WindowCounter, tally: RefusalTally
    ) -> None:
        self.app = app
        self.settings = settings
        self.failures = failures
        self.tally = tally
        self._index: RouteIndex[str | None] = RouteIndex(_key_action, None)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or self.settings.auth == "off":
            await self.app(scope, receive, send)
            return
        action, params = self._index.find(scope)
        if action is None:
            await self.app(scope, receive, send)
            return
        state = scope.setdefault("state", {})
        client = client_address(scope.get("client"))
        scheme, _, text = (Headers(scope=scope).get("authorization") or "").partition(" ")
        text = text.strip()
        if scheme.lower() != "bearer" or not text:
            refusal = unauthenticated_problem(
                "The request has no API key: send Authorization: Bearer <key>.", invalid=False
            )
            await self._refuse(scope, send, refusal, client, action, params, key_id=None)
            return
        if self.failures.reached(client):
            refusal = too_many_problem(
                f"Too many invalid API keys from this address (at most "
                f"{self.failures.limit} a minute).",
                self.failures.retry_after_s(),
            )
            await self._refuse(scope, send, refusal, client, action, params, key_id=None)
            return
        database: Database = scope["app"].state.database
        record, matches = await anyio.to_thread.run_sync(
            keys.authenticate_in, database, text, limiter=side_limiter(scope["app"])
        )
        if record is not None:
            # a real key was named (its secret may be wrong): say which in the logs and audit
            state["key_id"] = record.id
        detail = None
        if record is None or not matches:
            detail = "The API key is not valid."
        elif record.revoked_at is not None:
            detail = "The API key was revoked."
        if detail is not None:
            self.failures.add(client)
            refusal = unauthenticated_problem(detail, invalid=True)
            key_id = None if record is None else record.id
            await self._refuse(scope, send, refusal, client, action, params, key_id=key_id)
            return
        state[AUTHENTICATED_KEY] = record
        await self.app(scope, receive, send)

    async def _refuse(
        self,
        scope: Scope,
        send: Send,
        refusal: HTTPProblem,
        client: str,
        action: str,
        params: dict[str, str],
        *,
        key_id: str | None,
    ) -> None:
        state = scope.get("state", {})
        plan_id = params.get("plan_id")
        origin = Origin(
            key_id,
            state.get("request_id"),
            # the body is neither read nor hashed: the request as far as its headers
            canonical_request(
                scope["method"],
                scope["path"],
                _query(scope),
                b"",
                key=scope["app"].state.request_hash_key,
            ),
            client_request_id=state.get("client_request_id"),
        )
        await anyio.to_thread.run_sync(
            lambda: record_refusal(
                scope["app"].state.database,
                self.tally,
                client,
                origin,
                action=action,
                status=int(refusal.body["status"]),
                plan_id=plan_id if plan_id is None or len(plan_id) <= 64 else None,
            ),
            limiter=side_limiter(scope["app"]),
        )
        await send_problem(scope, send, refusal.body, refusal.headers)


def _query(scope: Scope) -> list[tuple[str, str]]:
    raw = scope.get("query_string", b"").decode("latin-1")
    return parse_qsl(raw, keep_blank_values=True)
