"""The clinician's pages, ``/app/``: server-rendered (Jinja2) with a little vanilla JavaScript
shipped in the package, signed in once with a personal API key (a server-side session).

:func:`install` is the application's one hook: the routes (outside the OpenAPI), the static
files and the page of a refusal.
"""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from service.web import (
    audit_pages,
    checkup_pages,
    compare_pages,
    home_pages,
    key_pages,
    plan_pages,
    prescription_pages,
    radiograph_pages,
)
from service.web.access import PageRefusal
from service.web.errors import refused_page
from service.web.pages import PREFIX

__all__ = ["install"]


def install(app: FastAPI) -> None:
    """Add the pages to ``app``: routes, ``/app/static``, and refusals answered as pages."""
    # in this order: a fixed path (/plans/new) before the pattern it also matches
    for pages in (home_pages, plan_pages, prescription_pages, audit_pages, key_pages):
        app.include_router(pages.router)
    app.include_router(checkup_pages.router)
    app.include_router(compare_pages.router)
    app.include_router(radiograph_pages.router)
    app.mount(
        f"{PREFIX}/static", StaticFiles(packages=[("service.web", "static")]), name="web_static"
    )
    app.add_exception_handler(PageRefusal, refused_page)
