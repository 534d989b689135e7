"""Who is asking: API keys (``Authorization: Bearer <key>``) and roles, as FastAPI dependencies.

Each route names the roles it admits (a role set of :mod:`service.roles`)::

    principal: Annotated[Principal, Depends(require_roles(*READ_SCHEDULES, action="schedule.read"))]

The key itself is checked first, before the body is read, parsed or hashed, by
:class:`service.trust.credentials.CredentialsMiddleware`: a request without a key, or with an
unknown or revoked one, is answered 401 (problem+json, ``WWW-Authenticate: Bearer``) there, at
the cost of one key lookup whatever the body. The dependency then answers 403 to a key whose
role is not admitted, and otherwise returns the :class:`~service.auth.principal.Principal`; it
runs before the request's parameters are validated, so nobody learns anything of the API's
checks without a key. Whatever the outcome, it leaves in ``request.state`` what the audit log
and the access log need (:class:`AuditContext`, ``key_id``); :func:`request_origin` turns it
into the plain values an audit entry takes.

With ``GSFIXATOR_AUTH=off`` (development only; production refuses it) every request is
served as :data:`~service.auth.principal.DEVELOPMENT`, which has every role and owns nothing.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable, Coroutine, Iterable, Iterator
from dataclasses import dataclass
from typing import Annotated, Any, Final

import anyio.to_thread
from fastapi import Depends, Request
from fastapi.routing import APIRoute, RouteContext, iter_route_contexts
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.routing import BaseRoute

from service.auth.canonical import NOT_PARSED, canonical_request
from service.auth.principal import DEVELOPMENT, KeyRecord, Origin, Principal
from service.body_checks import PARSE_IN_THREAD_BYTES, PARSED_BODY
from service.deps import RawBodyDep, SettingsDep
from service.problems import HTTPProblem
from service.roles import Role
from service.settings import Settings

__all__ = [
    "ACTION_ATTRIBUTE",
    "AUTHENTICATED_KEY",
    "PUBLIC_PATHS",
    "ROLES_ATTRIBUTE",
    "AuditContext",
    "api_routes",
    "bearer_scheme",
    "body_digest",
    "declared_roles",
    "deny_undeclared",
    "document_roles",
    "request_digest",
    "request_hash_key",
    "request_origin",
    "require_roles",
    "unauthenticated_problem",
]

#: The OpenAPI security scheme (``components.securitySchemes.bearerAuth``).
bearer_scheme: Final = HTTPBearer(
    scheme_name="bearerAuth",
    bearerFormat="gsfx_<id>_<secret>",
    description=(
        "An API key made by `gsfixator keys create --role ROLE --name NAME`, sent as "
        "`Authorization: Bearer <key>`. Roles: integration (create plans and revisions; read, "
        "list by patient and read the schedules of its own plans), clinician (read, list and "
        "read the schedules of every plan), auditor (the audit log), admin (keys)."
    ),
    auto_error=False,
)
#: Attribute of a :func:`require_roles` dependency naming its roles (read by the OpenAPI hook).
ROLES_ATTRIBUTE: Final = "gsfixator_roles"
#: Attribute of a :func:`require_roles` dependency naming its audit action (``None``: the
#: route's name), read by the credentials middleware to record a refusal under it.
ACTION_ATTRIBUTE: Final = "gsfixator_action"
#: Key of ``scope["state"]`` holding the :class:`~service.keys.service.KeyRecord` of the key the
#: credentials middleware found valid.
AUTHENTICATED_KEY: Final = "api_key"


@dataclass(slots=True)
class AuditContext:
    """What the authentication dependency learnt of a request, kept in ``request.state.audit``
    so that whatever answers it (a route, or a problem handler) can record it."""

    action: str
    request_sha256: str
    key_id: str | None = None
    plan_id: str | None = None


def request_hash_key(settings: Settings) -> bytes:
    """The key of the audit log's request hashes: ``GSFIXATOR_AUDIT_SECRET``, or (unset) a
    random key for this process, whose hashes no one can ever check against a request."""
    if settings.audit_secret is not None:
        return settings.audit_secret.get_secret_value().encode("utf-8")
    return secrets.token_bytes(32)


def request_digest(request: Request, body: bytes = b"") -> str:
    """The audit hash of ``request`` with ``body`` (empty: a request refused before its body
    was read), keyed with the application's :func:`request_hash_key`; the body's document is
    taken as the JSON body check parsed it, when it did."""
    return canonical_request(
        request.method,
        request.url.path,
        request.query_params.multi_items(),
        body,
        key=request.app.state.request_hash_key,
        document=request.scope.get("state", {}).get(PARSED_BODY, NOT_PARSED),
    )


async def body_digest(request: Request, body: bytes) -> str:
    """:func:`request_digest` of ``request`` with ``body``, hashed in a worker thread when the
    body is over :data:`~service.body_checks.PARSE_IN_THREAD_BYTES` (the event loop, which
    serves every other request meanwhile, hashes only small ones)."""
    if len(body) > PARSE_IN_THREAD_BYTES:
        return await anyio.to_thread.run_sync(request_digest, request, body)
    return request_digest(request, body)


def request_origin(request: Request, principal: Principal | None = None) -> Origin:
    """The audit origin of an HTTP request: the caller's key id, the request ids (the server's
    and the client's), and the canonical request hash the authentication dependency took (with
    the body it read)."""
    context: AuditContext | None = getattr(request.state, "audit", None)
    digest = context.request_sha256 if context is not None else request_digest(request)
    key_id = principal.key_id if principal is not None else None
    if key_id is None and context is not None:
        key_id = context.key_id
    return Origin(
        key_id,
        getattr(request.state, "request_id", None),
        digest,
        client_request_id=getattr(request.state, "client_request_id", None),
    )


def unauthenticated_problem(detail: str, *, invalid: bool) -> HTTPProblem:
    """The 401 of a request without a valid key (``invalid``: a key was sent, but is unknown,
    wrong or revoked), with its ``WWW-Authenticate`` challenge."""
    challenge = 'Bearer realm="gsfixator"' + (', error="invalid_token"' if invalid else "")
    return HTTPProblem(
        401,
        "unauthenticated",
        detail,
        title="API key missing or not valid",
        headers={"WWW-Authenticate": challenge},
    )


def _forbidden(role: Role, allowed: frozenset[Role]) -> HTTPProblem:
    names = sorted(allowed)
    return HTTPProblem(
        403,
        "forbidden",
        f"An API key of role {role} may not do this; it needs one of: {', '.join(names)}.",
        title="Role not allowed",
        values={"role": role, "allowed_roles": list(names)},
    )


def _path_plan_id(request: Request) -> str | None:
    plan_id = request.path_params.get("plan_id")
    return plan_id if isinstance(plan_id, str) and len(plan_id) <= 64 else None


def require_roles(
    *roles: Role, action: str | None = None
) -> Callable[..., Coroutine[Any, Any, Principal]]:
    """A dependency admitting API keys of ``roles``; it returns the :class:`Principal`.

    ``action`` names the request in the audit log when it is refused (default:
    ``http.<route name>``); the route records its own success with the same name.
    """
    if not roles:
        raise ValueError("require_roles needs at least one role")
    allowed: frozenset[Role] = frozenset(roles)

    # async: a plain def would cost every request a hop to the thread pool (and a wait for
    # its token behind the plans being computed) for a hash of a few microseconds; a large
    # body's hash still goes to a thread. The key was found by the credentials middleware.
    async def authenticated(
        request: Request,
        raw_body: RawBodyDep,
        settings: SettingsDep,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer_scheme)],
    ) -> Principal:
        route = request.scope.get("route")
        context = AuditContext(
            action=action or f"http.{getattr(route, 'name', 'unknown')}",
            request_sha256=await body_digest(request, raw_body),
            plan_id=_path_plan_id(request),
        )
        request.state.audit = context
        if settings.auth == "off":
            request.state.key_id = None
            return DEVELOPMENT
        record: KeyRecord | None = request.scope.get("state", {}).get(AUTHENTICATED_KEY)
        if record is None or credentials is None:  # cannot be: the middleware answered 401
            raise unauthenticated_problem("The API key is not valid.", invalid=True)
        context.key_id = record.id
        request.state.key_id = record.id
        if record.role not in allowed:
            raise _forbidden(record.role, allowed)
        return Principal(
            key_id=record.id, name=record.name, role=record.role, owner_id=record.owner_id
        )

    setattr(authenticated, ROLES_ATTRIBUTE, tuple(sorted(allowed)))
    setattr(authenticated, ACTION_ATTRIBUTE, action)
    authenticated.__name__ = f"require_{'_or_'.join(sorted(allowed))}"
    return authenticated


#: Paths open to every caller (the docs are not API routes: no dependency runs for them).
PUBLIC_PATHS: Final = frozenset({"/livez", "/readyz"})


def declared_roles(route: Any) -> tuple[str, ...] | None:
    """The roles an API route admits (its :func:`require_roles` dependency), ``None`` if it
    declares none. ``route`` is an ``APIRoute`` or a ``fastapi.routing.RouteContext``."""
    dependant = getattr(route, "dependant", None)
    stack = list(dependant.dependencies) if dependant is not None else []
    while stack:
        dependency = stack.pop()
        roles = getattr(dependency.call, ROLES_ATTRIBUTE, None)
        if roles is not None:
            return tuple(roles)
        stack.extend(dependency.dependencies)
    return None


def api_routes(routes: Iterable[BaseRoute]) -> Iterator[RouteContext]:
    """Every API route of an application (``app.routes``), included routers flattened."""
    for context in iter_route_contexts(list(routes)):
        if isinstance(context.original_route, APIRoute):
            yield context


async def deny_undeclared(request: Request, settings: SettingsDep) -> None:
    """App-wide dependency: a route that neither is public nor declares its roles admits no
    key at all (401 without one, 403 with one), so a route added without
    :func:`require_roles` is closed, not open."""
    route = request.scope.get("route")
    if (
        settings.auth == "off"
        or not isinstance(route, APIRoute)
        or route.path in PUBLIC_PATHS
        or declared_roles(route) is not None
    ):
        return
    request.state.audit = AuditContext(
        action=f"http.{route.name}",
        request_sha256=request_digest(request, await request.body()),
        plan_id=_path_plan_id(request),
    )
    if not request.headers.get("authorization"):
        raise unauthenticated_problem(
            "The request has no API key: send Authorization: Bearer <key>.", invalid=False
        )
    raise HTTPProblem(
        403,
        "forbidden",
        "This operation declares no role that may use it, so no API key may.",
        title="Role not allowed",
    )


def document_roles(openapi: dict[str, Any], routes: Iterable[BaseRoute]) -> dict[str, Any]:
    """Name each operation's roles in the OpenAPI document (``x-roles`` and its description)."""
    paths = openapi.get("paths", {})
    for route in api_routes(routes):
        if route.path_format not in paths or route.path in PUBLIC_PATHS:
            continue
        roles = declared_roles(route) or ()
        for method in route.methods or ():
            operation = paths[route.path_format].get(method.lower())
            if operation is None:
                continue
            # a route declaring no role still needs a key (deny_undeclared): 401/403 apply
            operation.setdefault("security", [{bearer_scheme.scheme_name: []}])
            operation["x-roles"] = list(roles)
            text = operation.get("description", "").rstrip()
            note = f"Roles: {', '.join(roles) or 'none (no API key may use it yet)'}."
            operation["description"] = f"{text}\n\n{note}" if text else note
    return openapi
