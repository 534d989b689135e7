"""Rendering a page: the Jinja2 environment (autoescaped, strict), the headers every page
carries, and the cookies a page sets.

Pages load nothing from outside: their stylesheet and scripts are the package's own
(``/app/static/``), and the Content-Security-Policy allows nothing else. Patient data is on
every page, so none may be kept by a shared cache or named to another site.
"""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Mapping
from datetime import datetime
from functools import lru_cache
from types import SimpleNamespace
from typing import Any, Final

from fastapi import Request
from fastapi.responses import HTMLResponse, RedirectResponse
from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from service import __version__
from service.render.html import svg_font_size, svg_number
from service.sessions import service as sessions
from service.settings import Settings
from service.web import csrf
from service.web.access import Caller
from service.web.roles import (
    AUDIT_PAGE,
    CHECKUP_IN_PAGES,
    KEYS_PAGE,
    PLAN_IN_PAGES,
    PRESCRIPTION_PAGES,
    SEARCH_PAGE,
)

__all__ = [
    "CONTENT_SECURITY_POLICY",
    "PREFIX",
    "SECURITY_HEADERS",
    "clear_session_cookie",
    "json_script",
    "redirect",
    "render",
    "set_session_cookie",
    "today",
]

#: Where the pages live.
PREFIX: Final = "/app"
CONTENT_SECURITY_POLICY: Final = (
    "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; connect-src 'self'; form-action 'self'; frame-ancestors 'none'; "
    "base-uri 'none'"
)
SECURITY_HEADERS: Final = {
    "Content-Security-Policy": CONTENT_SECURITY_POLICY,
    "Cache-Control": "private, no-store",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
}


def json_script(value: Any) -> Markup:
    """``value`` as JSON safe inside ``<script type="application/json">`` (no ``<``, ``>``
    or ``&`` that could end the element)."""
    text = json.dumps(value, separators=(",", ":"), allow_nan=False)
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    return Markup(text)


@lru_cache(maxsize=1)
def _environment() -> Environment:
    environment = Environment(
        loader=PackageLoader("service.web", "templates"),
        autoescape=select_autoescape(default=True, default_for_string=True),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    environment.filters["svg_number"] = svg_number
    environment.filters["svg_font_size"] = svg_font_size
    environment.filters["json_script"] = json_script
    environment.globals.update(
        prefix=PREFIX,
        version=__version__,
        csrf_field=csrf.FIELD,
        roles=SimpleNamespace(
            plan=PLAN_IN_PAGES,
            checkup=CHECKUP_IN_PAGES,
            prescription=PRESCRIPTION_PAGES,
            search=SEARCH_PAGE,
            audit=AUDIT_PAGE,
            keys=KEYS_PAGE,
        ),
    )
    return environment


def render(
    request: Request,
    template: str,
    caller: Caller,
    context: Mapping[str, Any],
    *,
    status: int = 200,
    headers: Mapping[str, str] | None = None,
) -> HTMLResponse:
    """The page ``template`` for ``caller`` (its CSRF token and role are in the context)."""
    settings: Settings = request.app.state.settings
    text = (
        _environment()
        .get_template(template)
        .render(caller=caller, csrf_token=caller.csrf_token, auth=settings.auth, **context)
    )
    response = HTMLResponse(
        text, status_code=status, headers={**SECURITY_HEADERS, **(headers or {})}
    )
    if caller.new_csrf_secret is not None:
        response.set_cookie(
            csrf.PRESESSION_COOKIE,
            caller.new_csrf_secret,
            path=PREFIX,
            httponly=True,
            samesite="strict",
            secure=settings.secure_cookies,
        )
    return response


def set_session_cookie(
    response: HTMLResponse | Any, token: str, expires_at: datetime, settings: Settings
) -> None:
    """The session cookie: HttpOnly, SameSite=Strict, Secure whenever keys are on (unless a
    plain-HTTP development server opted out: ``Settings.secure_cookies``), for the pages only,
    expiring with the session."""
    response.set_cookie(
        sessions.COOKIE,
        token,
        max_age=settings.session_hours * 3600,
        expires=expires_at,
        path=PREFIX,
        httponly=True,
        samesite="strict",
        secure=settings.secure_cookies,
    )
    response.delete_cookie(csrf.PRESESSION_COOKIE, path=PREFIX)


def clear_session_cookie(response: HTMLResponse | Any, settings: Settings) -> None:
    """Remove the session cookie (sign-out)."""
    response.delete_cookie(
        sessions.COOKIE,
        path=PREFIX,
        httponly=True,
        samesite="strict",
        secure=settings.secure_cookies,
    )


def today() -> dt.date:
    """The server's date, the "today" of every page (the day a schedule shows as current)."""
    return dt.date.today()


def redirect(location: str) -> RedirectResponse:
    """A 303 to ``location``: after a form's post, the browser fetches the page it names."""
    return RedirectResponse(location, status_code=303)
