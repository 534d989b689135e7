"""Fixtures of the page tests: the service tests' databases and keys, clients signed in with
a session, and (for the browser tests) a live server and the system's Chromium.

The PostgreSQL/SQLite switch and the ``CI=true`` rule are the service tests' own
(``tests/service/conftest.py``): the fixtures are imported from there.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.audit import service as audit
from service.db.engine import Database
from service.keys import service as keys
from service.settings import Settings
from tests.service import conftest as service_fixtures
from tests.service.conftest import KeyMaker
from tests.web.live import LiveServer, chromium_or_skip, launch

# The service tests' fixtures, for this directory too (a conftest's fixtures reach only its own).
development_auth = service_fixtures.development_auth
postgres_url = service_fixtures.postgres_url
backend = service_fixtures.backend
database_url = service_fixtures.database_url
empty_database_url = service_fixtures.empty_database_url
settings = service_fixtures.settings
fake_planner = service_fixtures.fake_planner
make_client = service_fixtures.make_client
make_key = service_fixtures.make_key
auth_settings = service_fixtures.auth_settings
patient_ref = service_fixtures.patient_ref

_TOKEN = re.compile(r'name="csrf_token" value="([^"]+)"')


def csrf_of(html: str) -> str:
    """The CSRF token of the first form of a page."""
    match = _TOKEN.search(html)
    assert match is not None, "the page has no form with a CSRF token"
    return match.group(1)


def signed_in(client: TestClient, key: str) -> TestClient:
    """``client`` signed in with ``key`` (its cookie jar holds the session)."""
    page = client.get("/app/")
    answer = client.post(
        "/app/sign-in",
        data={"csrf_token": csrf_of(page.text), "api_key": key},
        follow_redirects=False,
    )
    assert answer.status_code == 303, answer.text
    return client


def revoke(database_url: str, key: str) -> None:
    """Revoke ``key`` as ``gsfixator keys revoke`` does."""
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            origin = audit.Origin.of_command({"command": "test revoke"})
            keys.revoke(session, keys.key_id_of(key) or "", origin=origin)
    finally:
        database.dispose()


@pytest.fixture
def page_client(
    make_client: Callable[..., TestClient], auth_settings: Settings
) -> Callable[..., TestClient]:
    """``page_client(real=False, settings=None)``: a new client (its own cookies) of the app
    with keys required."""

    def make(*, real: bool = False, settings: Settings | None = None) -> TestClient:
        return make_client(settings or auth_settings, real=real)

    return make


@pytest.fixture(scope="module")
def chromium() -> str:
    """The system Chromium (skips, or fails with CI=true, without it)."""
    return chromium_or_skip()


@pytest.fixture(scope="module")
def live(
    database_url: str, tmp_path_factory: pytest.TempPathFactory, chromium: str
) -> Iterator[LiveServer]:
    """The app with keys required and the real planner, on a loopback port."""
    settings = Settings(
        database_url=database_url,
        data_dir=tmp_path_factory.mktemp("live"),
        auth="on",
        cookie_secure=False,  # the live server is plain HTTP on a loopback port
    )
    server = LiveServer(create_app(settings))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser(chromium: str) -> Iterator[Any]:
    """Headless Chromium, shared by a module's tests."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        instance = launch(playwright, chromium)
        yield instance
        instance.close()


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    """A fresh browser context (no cookies) and page, laptop-sized."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    tab = context.new_page()
    tab.set_default_timeout(20_000)
    yield tab
    context.close()


@pytest.fixture(scope="module")
def module_keys(database_url: str) -> Iterator[KeyMaker]:
    """Make keys on the shared database for a module's tests."""
    from tests.service.conftest import key_maker

    make, close = key_maker(database_url)
    yield make
    close()
