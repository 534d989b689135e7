"""Fixtures of the service tests: a database per backend, the app, a client, the fake planner.

The backend is chosen by the environment: SQLite files in a temporary directory by default;
PostgreSQL when ``GSFIXATOR_TEST_DATABASE_URL`` names one, each database fixture getting a
fresh schema of its own (dropped afterwards) so runs never see each other's rows. An
unreachable PostgreSQL skips the tests with the reason, or fails them when ``CI=true``.

Functional tests run with ``GSFIXATOR_AUTH=off`` (development), set in the environment for
every test (so ``Settings(...)`` built in a test and the servers it starts see it too);
``tests/service/trust/test_auth.py`` and the other tests of keys and roles turn it on with
``Settings(auth="on")``.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import sqlalchemy as sa
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy.engine import make_url
from sqlalchemy.exc import OperationalError

from service.app import create_app
from service.audit import service as audit
from service.db import migrate
from service.db.engine import Database
from service.keys import service as keys
from service.plans.deps import get_planner
from service.settings import Settings
from tests.service.fakes import FakePlanner

PG_ENV = "GSFIXATOR_TEST_DATABASE_URL"


@pytest.fixture(autouse=True)
def development_auth(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test runs with GSFIXATOR_AUTH=off unless it asks for keys (``auth="on"``)."""
    monkeypatch.setenv("GSFIXATOR_AUTH", "off")
    monkeypatch.delenv("GSFIXATOR_ENV", raising=False)


@pytest.fixture(scope="session")
def postgres_url() -> str | None:
    """The PostgreSQL server to test against, or ``None`` for SQLite."""
    url = os.environ.get(PG_ENV)
    if not url:
        return None
    engine = sa.create_engine(url)
    try:
        with engine.connect() as connection:
            connection.execute(sa.text("SELECT 1"))
    except OperationalError as exc:
        reason = f"PostgreSQL named by {PG_ENV} is unreachable: {exc.orig}"
        if os.environ.get("CI") == "true":
            pytest.fail(reason)
        pytest.skip(reason)
    finally:
        engine.dispose()
    return url


@pytest.fixture(scope="session")
def backend(postgres_url: str | None) -> str:
    """``"postgresql"`` or ``"sqlite"``."""
    return "sqlite" if postgres_url is None else "postgresql"


def _fresh_database(postgres_url: str | None, directory: Path) -> Iterator[str]:
    if postgres_url is None:
        yield f"sqlite+pysqlite:///{directory / 'gsfixator-test.sqlite3'}"
        return
    schema = f"gsfx_test_{uuid.uuid4().hex[:16]}"
    admin = sa.create_engine(postgres_url)
    with admin.begin() as connection:
        connection.exec_driver_sql(f'CREATE SCHEMA "{schema}"')
    try:
        url = make_url(postgres_url).update_query_dict({"options": f"-csearch_path={schema}"})
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as connection:
            connection.exec_driver_sql(f'DROP SCHEMA "{schema}" CASCADE')
        admin.dispose()


@pytest.fixture
def empty_database_url(postgres_url: str | None, tmp_path: Path) -> Iterator[str]:
    """A database with nothing in it (never migrated), for this test only."""
    yield from _fresh_database(postgres_url, tmp_path)


@pytest.fixture(scope="session")
def database_url(
    postgres_url: str | None, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[str]:
    """A database migrated to head, shared by the session (tests use their own patients)."""
    for url in _fresh_database(postgres_url, tmp_path_factory.mktemp("db")):
        migrate.upgrade(url)
        yield url


@pytest.fixture
def settings(database_url: str, tmp_path: Path) -> Settings:
    """Settings of a test application on the migrated database (GSFIXATOR_AUTH=off)."""
    return Settings(database_url=database_url, data_dir=tmp_path, auth="off")


@pytest.fixture
def fake_planner() -> FakePlanner:
    """The stand-in for ``service.plans.service.plan_content``."""
    return FakePlanner()


@pytest.fixture
def make_client(
    fake_planner: FakePlanner,
) -> Iterator[Callable[..., TestClient]]:
    """Start clients of ``create_app(settings)``, with the fake planner unless ``real=True``."""
    clients: list[TestClient] = []

    def make(settings: Settings, *, real: bool = False, planner: object = None) -> TestClient:
        app: FastAPI = create_app(settings)
        if not real:
            chosen = planner if planner is not None else fake_planner
            app.dependency_overrides[get_planner] = lambda: chosen
        # over HTTPS, as a hospital serves it: the pages' cookies are Secure whenever keys are on
        client = TestClient(app, raise_server_exceptions=False, base_url="https://testserver")
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client: Callable[..., TestClient], settings: Settings) -> TestClient:
    """A client of the app on the migrated database, planning with the fake."""
    return make_client(settings)


@pytest.fixture
def patient_ref() -> str:
    """A patient of this test alone (the migrated database is shared)."""
    return f"MRN-{uuid.uuid4().hex[:10]}"


@pytest.fixture
def auth_settings(database_url: str, tmp_path: Path) -> Settings:
    """Settings of a test application on the migrated database, with API keys required."""
    return Settings(database_url=database_url, data_dir=tmp_path, auth="on")


KeyMaker = Callable[..., str]


def key_maker(database_url: str) -> tuple[KeyMaker, Callable[[], None]]:
    """``make(role, name="test")`` -> a new key's text, on ``database_url``; and a closer."""
    database = Database.connect(database_url, pool_size=2)

    def make(role: keys.Role, name: str = "test") -> str:
        with database.sessions() as session:
            origin = audit.Origin.of_command({"command": "test key", "role": role})
            return keys.create(session, role=role, name=name, origin=origin).text

    return make, database.dispose


@pytest.fixture
def make_key(database_url: str) -> Iterator[KeyMaker]:
    """Create API keys on the shared migrated database: ``make_key("clinician")``."""
    make, close = key_maker(database_url)
    yield make
    close()


def bearer(key: str) -> dict[str, str]:
    """The ``Authorization`` header of ``key``."""
    return {"Authorization": f"Bearer {key}"}
