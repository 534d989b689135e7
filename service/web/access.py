"""Who is asking, for a page: the session cookie, the page's roles, the form's CSRF token.

Each page declares the roles it admits (a set of :mod:`service.web.roles`) with
:func:`page`, a FastAPI dependency that gives the :class:`Caller` or raises
:class:`PageRefusal`: 401 without a valid session (none, ended, expired, or its key revoked),
403 for a key of another role, and 403 for a form posted without the right CSRF token. Like
the API's :func:`service.auth.dependencies.require_roles` it leaves in ``request.state`` what
the audit log and the access log need, and it names its roles on the dependency, so that the
app-wide rule that closes routes which declare none
(:func:`service.auth.dependencies.deny_undeclared`) sees them. The session is looked up before
the body is read: a post without a valid session is refused 401 without its form being read,
parsed or hashed. The sign-in pages declare an
empty role set (:func:`visitor`): they are reached before any key is known, the key being
what their form asks for.

With ``GSFIXATOR_AUTH=off`` (development only) every page is served to
:data:`~service.auth.principal.DEVELOPMENT` without signing in; forms still carry a CSRF
token (of the pre-session cookie).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Annotated, Final
from urllib.parse import parse_qsl

from fastapi import Depends, Request

from service.auth.dependencies import ROLES_ATTRIBUTE, AuditContext, request_digest
from service.auth.principal import DEVELOPMENT, Principal
from service.deps import RawBodyDep, SessionDep, SettingsDep, get_raw_body
from service.roles import Role
from service.sessions import service as sessions
from service.sessions.service import SignedIn
from service.trust.credentials import SESSION_ATTRIBUTE
from service.web import csrf
from service.web.roles import may

__all__ = [
    "FORM_MEDIA_TYPE",
    "Caller",
    "Form",
    "FormDep",
    "PageRefusal",
    "page",
    "presession",
    "read_form",
    "visitor",
]

FORM_MEDIA_TYPE: Final = "application/x-www-form-urlencoded"
#: Most fields one form may post (the planning form has about 120).
_MAX_FIELDS: Final = 1000

Form = Mapping[str, str]
"""A posted form: each field's first value (empty for a GET)."""


class PageRefusal(Exception):
    """A page refused: answered as an HTML page of ``status`` (401 shows the sign-in form).

    ``record``: whether the refusal is appended to the audit log (401 and 403 are, as in the
    API; a 404 of a plan hidden from its caller is recorded where it is found out)."""

    def __init__(self, status: int, title: str, detail: str, *, record: bool | None = None) -> None:
        super().__init__(detail)
        self.status = status
        self.title = title
        self.detail = detail
        self.record = status in (401, 403) if record is None else record


@dataclass(frozen=True, slots=True)
class Caller:
    """The caller of a page: the principal, and what its forms need."""

    principal: Principal
    csrf_token: str
    """The token every form of the page carries."""
    signed_in: bool
    """A session of an API key (``False``: no session, or GSFIXATOR_AUTH=off)."""
    expires_at: datetime | None = None
    new_csrf_secret: str | None = None
    """A pre-session secret drawn for this answer, to be set as its cookie."""

    @property
    def role(self) -> Role | None:
        """The key's role (``None``: every role, GSFIXATOR_AUTH=off; or nobody yet)."""
        return self.principal.role

    def may(self, roles: tuple[Role, ...]) -> bool:
        """Whether this caller may use what ``roles`` admit."""
        return (self.signed_in or self.principal is DEVELOPMENT) and may(self.role, roles)


#: Nobody signed in (the sign-in page's caller).
_NOBODY: Final = Principal(key_id=None, name="", role=None)


async def read_form(request: Request) -> Form:
    """The posted ``application/x-www-form-urlencoded`` fields (first value of each name).

    Empty for a GET, and for a post that is not such a form (or not UTF-8, or holds a NUL):
    its CSRF token is then missing, so it is refused, after the session is checked (nothing
    is told of a form to a caller without a session)."""
    if request.method != "POST":
        return {}
    media_type = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media_type != FORM_MEDIA_TYPE:
        return {}
    body = await request.body()
    try:
        pairs = parse_qsl(
            body.decode("utf-8"),
            keep_blank_values=True,
            strict_parsing=False,
            max_num_fields=_MAX_FIELDS,
        )
    except (UnicodeDecodeError, ValueError):
        return {}
    form: dict[str, str] = {}
    for name, value in pairs:
        if "\x00" in name or "\x00" in value:
            return {}
        form.setdefault(name, value)
    return form


FormDep = Annotated[Form, Depends(read_form)]


def _audit_context(request: Request, action: str) -> None:
    """The audit context of a page request, its hash of the request as far as its headers
    (:func:`_hash_body` adds the body once the session is known)."""
    plan_id = request.path_params.get("plan_id")
    request.state.audit = AuditContext(
        action=action,
        request_sha256=request_digest(request),
        plan_id=plan_id if isinstance(plan_id, str) and len(plan_id) <= 64 else None,
    )
    request.state.key_id = None


def _hash_body(request: Request, raw_body: bytes) -> None:
    request.state.audit.request_sha256 = request_digest(request, raw_body)


def presession(request: Request) -> tuple[str, str | None]:
    """The pre-session secret of the request's cookie if the server signed it, or a new one
    (then also returned second, to be set as the cookie)."""
    key: bytes = request.app.state.request_hash_key
    secret = csrf.verified_secret(key, request.cookies.get(csrf.PRESESSION_COOKIE))
    if secret is not None:
        return secret, None
    fresh = csrf.new_secret(key)
    return fresh, fresh


def _check_csrf(request: Request, form: Form, secret: str | None) -> None:
    if request.method == "POST" and not csrf.matches(secret, form.get(csrf.FIELD)):
        raise PageRefusal(
            403,
            "Form not accepted",
            "The form did not carry this session's security token (it may be from an older "
            "sign-in, or from another site). Open the page again and resend it.",
        )


def _session_of(action: str) -> Callable[..., SignedIn | None]:
    """A dependency finding the request's session before anything reads its body: a 401
    without a valid one (``None`` with GSFIXATOR_AUTH=off)."""

    def found(request: Request, settings: SettingsDep, session: SessionDep) -> SignedIn | None:
        _audit_context(request, action)
        if settings.auth == "off":
            return None
        token = request.cookies.get(sessions.COOKIE, "")
        signed_in = sessions.find(session, token) if token else None
        if signed_in is None:
            raise PageRefusal(
                401,
                "Please sign in",
                "Sign in with your API key to open this page."
                if not token
                else "Your session has ended (signed out, expired, or its key was revoked); "
                "sign in again.",
            )
        request.state.audit.key_id = signed_in.principal.key_id
        request.state.key_id = signed_in.principal.key_id
        return signed_in

    return found


def page(*roles: Role, action: str) -> Callable[..., object]:
    """A dependency admitting signed-in keys of ``roles``; it gives the :class:`Caller`.

    ``action`` names the request in the audit log (``plan.read``, ``plan.create``, ...); a
    refusal is recorded under it, and the route records its success under it too. The
    session is checked first (:func:`_session_of`), then the body is read."""
    if not roles:
        raise ValueError("page needs at least one role")
    allowed: tuple[Role, ...] = tuple(sorted(set(roles)))
    session_of = _session_of(action)

    # A plain def, run in the thread pool (as the API's): the hash of a posted form is work.
    # Defaults, not Annotated aliases: ``session_of`` is local, which an annotation cannot name
    # (they are evaluated in the module's namespace); the order is the order they run in.
    def signed_in(
        request: Request,
        settings: SettingsDep,
        found: SignedIn | None = Depends(session_of),  # noqa: B008
        raw_body: bytes = Depends(get_raw_body),  # noqa: B008
        form: Form = Depends(read_form),  # noqa: B008
    ) -> Caller:
        _hash_body(request, raw_body)
        if found is None:  # GSFIXATOR_AUTH=off
            secret, fresh = presession(request)
            _check_csrf(request, form, secret)
            return Caller(DEVELOPMENT, csrf.token_for(secret), False, new_csrf_secret=fresh)
        principal = found.principal
        if not may(principal.role, allowed):
            raise PageRefusal(
                403,
                "Not for your role",
                f"A key of role {principal.role} may not open this page; it needs one of: "
                f"{', '.join(allowed)}.",
            )
        token = request.cookies.get(sessions.COOKIE, "")
        _check_csrf(request, form, token)
        return Caller(principal, csrf.token_for(token), True, found.expires_at)

    setattr(signed_in, ROLES_ATTRIBUTE, allowed)
    setattr(signed_in, SESSION_ATTRIBUTE, True)
    signed_in.__name__ = f"page_{'_or_'.join(allowed)}"
    return signed_in


def visitor(*, action: str) -> Callable[..., object]:
    """A dependency of the sign-in pages: the signed-in :class:`Caller` if there is one, else
    a caller that is nobody yet (``signed_in`` false), whose forms carry the pre-session
    token. A post must carry the token of its session or pre-session cookie."""

    def anyone(
        request: Request,
        settings: SettingsDep,
        session: SessionDep,
        raw_body: RawBodyDep,
        form: FormDep,
    ) -> Caller:
        _audit_context(request, action)
        _hash_body(request, raw_body)
        if settings.auth == "off":
            secret, fresh = presession(request)
            _check_csrf(request, form, secret)
            return Caller(DEVELOPMENT, csrf.token_for(secret), False, new_csrf_secret=fresh)
        token = request.cookies.get(sessions.COOKIE, "")
        found = sessions.find(session, token) if token else None
        if found is not None:
            request.state.audit.key_id = found.principal.key_id
            request.state.key_id = found.principal.key_id
            if request.method == "POST" and csrf.matches(token, form.get(csrf.FIELD)):
                return Caller(found.principal, csrf.token_for(token), True, found.expires_at)
            if request.method != "POST":
                return Caller(found.principal, csrf.token_for(token), True, found.expires_at)
        secret, fresh = presession(request)
        _check_csrf(request, form, secret)
        return Caller(_NOBODY, csrf.token_for(secret), False, new_csrf_secret=fresh)

    setattr(anyone, ROLES_ATTRIBUTE, ())
    setattr(anyone, SESSION_ATTRIBUTE, True)
    anyone.__name__ = "page_sign_in"
    return anyone
