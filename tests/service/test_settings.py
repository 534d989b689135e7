"""Settings come from the environment, with safe defaults, and refuse nonsense."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from service.settings import Settings

#: A catalogue file as a hospital names one in production (the shipped figures, as a file).
HOSPITAL_CATALOGUE = str(
    Path(__file__).resolve().parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
)

_VARIABLES = (
    "DATABASE_URL",
    "GSFIXATOR_DATA_DIR",
    "GSFIXATOR_ENV",
    "GSFIXATOR_MAX_BODY_BYTES",
    "GSFIXATOR_MAX_PAGE_SIZE",
    "GSFIXATOR_MAX_STEPS",
    "GSFIXATOR_LOG_LEVEL",
    "GSFIXATOR_DB_POOL_SIZE",
    "GSFIXATOR_AUTH",
    "GSFIXATOR_THREADS",
    "GSFIXATOR_WORKERS",
)


@pytest.fixture(autouse=True)
def clean_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for name in _VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.chdir(tmp_path)


def test_defaults(tmp_path: Path) -> None:
    settings = Settings()
    assert (
        settings.database_url == f"sqlite+pysqlite:///{tmp_path.resolve()}/data/gsfixator.sqlite3"
    )
    assert settings.env == "development"
    assert settings.max_body_bytes == 1024 * 1024
    assert (settings.max_page_size, settings.max_steps, settings.db_pool_size) == (100, 1000, 40)
    assert settings.log_level == "info"
    assert settings.auth == "on"  # keys are required unless told otherwise
    assert (settings.threads, settings.workers) == (1, 1)
    assert settings.is_sqlite


def test_environment_is_read(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("GSFIXATOR_DATA_DIR", str(tmp_path / "elsewhere"))
    monkeypatch.setenv("GSFIXATOR_ENV", "Production")
    monkeypatch.setenv("GSFIXATOR_STRUT_CATALOGUE", HOSPITAL_CATALOGUE)
    monkeypatch.setenv("GSFIXATOR_MAX_STEPS", "30")
    monkeypatch.setenv("GSFIXATOR_LOG_LEVEL", "WARNING")
    settings = Settings()
    assert settings.database_url.endswith("/elsewhere/gsfixator.sqlite3")
    assert (settings.env, settings.max_steps, settings.log_level) == ("production", 30, "warning")


@pytest.mark.parametrize(
    ("given", "used"),
    [
        ("postgresql://u@db:5432/x", "postgresql+psycopg://u@db:5432/x"),
        ("postgres://u:p%40ss@db/x", "postgresql+psycopg://u:p%40ss@db/x"),
        ("postgresql+psycopg://u@db/x", "postgresql+psycopg://u@db/x"),
        ("sqlite:////var/lib/g.sqlite3", "sqlite:////var/lib/g.sqlite3"),
    ],
)
def test_database_url_is_normalised(monkeypatch: pytest.MonkeyPatch, given: str, used: str) -> None:
    monkeypatch.setenv("DATABASE_URL", given)
    assert Settings().database_url == used
    assert not Settings().is_sqlite or used.startswith("sqlite")


@pytest.mark.parametrize(
    ("variable", "value", "complaint"),
    [
        ("DATABASE_URL", "sqlite://", "in-memory"),
        ("DATABASE_URL", "sqlite:///:memory:", "in-memory"),
        ("DATABASE_URL", "mysql://u@db/x", "not supported"),
        ("DATABASE_URL", "postgresql+psycopg2://u@db/x", "not supported"),
        ("DATABASE_URL", "not a url", "not a database URL"),
        ("GSFIXATOR_ENV", "staging", "development"),
        ("GSFIXATOR_MAX_BODY_BYTES", "0", "greater than or equal"),
        ("GSFIXATOR_MAX_PAGE_SIZE", "0", "greater than or equal"),
        ("GSFIXATOR_MAX_STEPS", "1000000", "less than or equal"),
        ("GSFIXATOR_MAX_STEPS", "many", "valid integer"),
        ("GSFIXATOR_LOG_LEVEL", "loud", "critical"),
        ("GSFIXATOR_DB_POOL_SIZE", "0", "greater than or equal"),
        ("GSFIXATOR_AUTH", "maybe", "'on' or 'off'"),
        ("GSFIXATOR_THREADS", "0", "greater than or equal"),
        ("GSFIXATOR_THREADS", "39", "less than GSFIXATOR_THREADS"),  # pool 40, side threads 2
        ("GSFIXATOR_WORKERS", "0", "greater than or equal"),
    ],
)
def test_nonsense_is_refused(
    monkeypatch: pytest.MonkeyPatch, variable: str, value: str, complaint: str
) -> None:
    monkeypatch.setenv(variable, value)
    with pytest.raises(ValidationError, match=complaint):
        Settings()


def test_debug_logs_are_refused_in_production(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GSFIXATOR_ENV", "production")
    monkeypatch.setenv("GSFIXATOR_LOG_LEVEL", "debug")
    with pytest.raises(ValidationError, match="patient data"):
        Settings()


def test_keyword_arguments_override_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GSFIXATOR_MAX_STEPS", "30")
    assert Settings(max_steps=40).max_steps == 40


@pytest.mark.parametrize("given", ["off", "OFF", " Off "])
def test_auth_off_is_refused_in_production(monkeypatch: pytest.MonkeyPatch, given: str) -> None:
    monkeypatch.setenv("GSFIXATOR_ENV", "production")
    monkeypatch.setenv("GSFIXATOR_AUTH", given)
    with pytest.raises(ValidationError, match="GSFIXATOR_AUTH=off is refused in production"):
        Settings()
    with pytest.raises(ValidationError, match="refused in production"):
        Settings(env="production", auth="off")


def test_auth_off_is_accepted_in_development(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GSFIXATOR_AUTH", "off")
    assert Settings().auth == "off"
    monkeypatch.setenv("GSFIXATOR_ENV", "production")
    monkeypatch.setenv("GSFIXATOR_AUTH", "on")
    monkeypatch.setenv("GSFIXATOR_STRUT_CATALOGUE", HOSPITAL_CATALOGUE)
    assert (Settings().env, Settings().auth) == ("production", "on")
