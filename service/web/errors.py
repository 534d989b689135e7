"""Refused pages as pages: the sign-in form for a 401, an explanation otherwise.

Refusals are recorded in the audit log as the API's are (every 401 and 403), through the
API's own observer (:func:`service.trust.refusals.observe_problem`).
"""

from __future__ import annotations

from fastapi import Request
from fastapi.responses import HTMLResponse

from service.auth.principal import Principal
from service.sessions import service as sessions
from service.trust.refusals import observe_problem
from service.web import csrf
from service.web.access import Caller, PageRefusal, presession
from service.web.pages import PREFIX, render

__all__ = ["refused_page"]

_NOBODY = Principal(key_id=None, name="", role=None)


def refused_page(request: Request, exc: Exception) -> HTMLResponse:
    """The page of a :class:`PageRefusal` (the exception handler the pages install)."""
    assert isinstance(exc, PageRefusal)
    if exc.record:
        observe_problem(request, exc.status)
    secret, fresh = presession(request)
    caller = Caller(_NOBODY, csrf.token_for(secret), False, new_csrf_secret=fresh)
    if exc.status == 401:
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        return render(
            request,
            "sign_in.html.j2",
            caller,
            {
                "next": target if request.method == "GET" else PREFIX + "/",
                "error": exc.detail,
                "signed_out": False,
            },
            status=401,
            headers={"WWW-Authenticate": 'Cookie realm="gsfixator"'},
        )
    token = request.cookies.get(sessions.COOKIE)
    return render(
        request,
        "error.html.j2",
        caller,
        {
            "status": exc.status,
            "title": exc.title,
            "detail": exc.detail,
            "session_csrf": csrf.token_for(token) if token else None,
        },
        status=exc.status,
    )
