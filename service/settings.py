"""Service settings, read from the environment (pydantic-settings).

Variables (the README's configuration table lists the same):

- ``DATABASE_URL``: SQLite or PostgreSQL URL; default ``sqlite:///<data dir>/gsfixator.sqlite3``
- ``GSFIXATOR_DATA_DIR``: where the default SQLite file lives; default ``./data``
- ``GSFIXATOR_ENV``: ``development`` (default) or ``production``
- ``GSFIXATOR_MAX_BODY_BYTES``: larger request bodies are answered 413; default 1 MiB
- ``GSFIXATOR_MAX_PAGE_SIZE``: largest ``limit`` of a listing; default 100
- ``GSFIXATOR_MAX_STEPS``: largest ``correction.steps``; default 1000
- ``GSFIXATOR_STRUT_CATALOGUE``: JSON file of the strut sizes; default the generic catalogue
- ``GSFIXATOR_RING_CATALOGUE``: JSON file of the rings and their holes; default the generic
  catalogue (refused for planning in production)
- ``GSFIXATOR_LOG_LEVEL``: critical, error, warning, info (default) or debug
- ``GSFIXATOR_DB_POOL_SIZE``: database connections per process; default 40
- ``GSFIXATOR_THREADS``: requests one process works on at once; default 1
- ``GSFIXATOR_WORKERS``: processes ``gsfixator serve`` starts; default 1
- ``GSFIXATOR_FHIR_PATIENT_SYSTEM``: the identifier system of patient references in FHIR
- ``GSFIXATOR_AUTH``: ``on`` (default: every API call needs a key) or ``off`` (development only:
  refused with ``GSFIXATOR_ENV=production``)
- ``GSFIXATOR_SESSION_HOURS``: how long a sign-in to the clinician's pages lasts; default 12
- ``GSFIXATOR_CLINIC_WEEKDAYS``: the weekdays the clinic sees patients, a JSON list; default
  ``["mon", "tue", "wed", "thu", "fri"]``
- ``GSFIXATOR_AUDIT_SECRET``: the key of the audit log's request hashes (HMAC); set it in
  production (docs/security.md)
- ``GSFIXATOR_COOKIE_SECURE``: ``false`` lets a development server on plain HTTP set cookies
  without ``Secure``
- ``GSFIXATOR_AUTH_FAILURES_PER_MINUTE``, ``GSFIXATOR_PLANS_PER_MINUTE``: the limits of
  docs/security.md
- ``GSFIXATOR_BODY_READ_TIMEOUT_S``, ``GSFIXATOR_KEEP_ALIVE_TIMEOUT_S``: slow clients
- ``GSFIXATOR_PDF_CACHE_SIZE``: rendered prescriptions kept in memory

Every value is checked when the settings are read, so a misconfigured service refuses to
start instead of failing on the first request.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, Self

from pydantic import Field, SecretStr, ValidationInfo, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError

from service.threads import SIDE_THREADS

#: Hard ceiling of ``correction.steps`` whatever the settings say (a day per step is 270 years).
STEPS_HARD_LIMIT = 100_000

Environment = Literal["development", "production"]
LogLevel = Literal["critical", "error", "warning", "info", "debug"]
AuthMode = Literal["on", "off"]
#: A weekday, as clinics and the settings name it.
Weekday = Literal["mon", "tue", "wed", "thu", "fri", "sat", "sun"]
#: The weekdays in order, Monday first (as ``date.weekday()`` numbers them, 0-6).
WEEKDAYS: tuple[Weekday, ...] = ("mon", "tue", "wed", "thu", "fri", "sat", "sun")


class Settings(BaseSettings):
    """Configuration of one service process.

    Construct with keyword arguments in tests (``Settings(database_url=...)``); the service and
    the CLI construct it from the environment (``Settings()``).
    """

    model_config = SettingsConfigDict(
        env_prefix="GSFIXATOR_",
        extra="ignore",
        frozen=True,
        populate_by_name=True,
    )

    env: Environment = Field(
        "development", description="Deployment kind: development or production."
    )
    data_dir: Path = Field(
        Path("data"), description="Directory of the default SQLite database file."
    )
    database_url: str = Field(
        "",
        validation_alias="DATABASE_URL",
        validate_default=True,
        description=(
            "SQLAlchemy URL: sqlite:///FILE or postgresql+psycopg://USER@HOST:PORT/DB. "
            "Empty means an SQLite file in data_dir."
        ),
    )
    max_body_bytes: int = Field(
        1024 * 1024, ge=1024, le=64 * 1024 * 1024, description="Largest request body, bytes."
    )
    max_radiograph_bytes: int = Field(
        64 * 1024 * 1024,
        ge=1024 * 1024,
        le=512 * 1024 * 1024,
        description="Largest radiograph upload (POST /v1/radiographs), bytes.",
    )
    max_page_size: int = Field(100, ge=1, le=1000, description="Largest page of a listing.")
    max_steps: int = Field(
        1000, ge=1, le=STEPS_HARD_LIMIT, description="Largest number of correction steps."
    )
    pace_day_factor: float = Field(
        1.5, ge=1.0, le=3.0, description="Pace rule: no single day above this x the limit."
    )
    pace_window_factor: float = Field(
        1.1,
        ge=1.0,
        le=2.0,
        description="Pace rule: no run of pace_window_days days above this x the limit on average.",
    )
    pace_structure_day_factor: float = Field(
        1.25,
        ge=1.0,
        le=3.0,
        description="Pace rule: a structure at risk with its own limit, a single day.",
    )
    pace_structure_window_factor: float = Field(
        1.0,
        ge=1.0,
        le=2.0,
        description="Pace rule: a structure at risk with its own limit, a run of days.",
    )
    pace_window_days: int = Field(
        3, ge=1, le=14, description="Pace rule: the run of days whose mean is bounded."
    )
    pace_added_days_fraction: float = Field(
        0.35,
        ge=0.0,
        le=2.0,
        description=(
            "Pace rule: days the printed readings may add, one at a time, up to "
            "1 + floor(this x the exact days)."
        ),
    )
    pace_consolidation_factor: float = Field(
        0.75,
        gt=0.0,
        le=1.0,
        description="A lengthening slower than this x its limit warns of early consolidation.",
    )
    log_level: LogLevel = Field("info", description="Log level of the service.")
    strut_catalogue: Path | None = Field(
        None,
        description=(
            "JSON file of the strut sizes available (name, min/max joint-to-joint length, "
            "scale offset, graduation, colour); default: the generic catalogue shipped in "
            "gsfixator_core/data/generic_struts.json."
        ),
    )
    clinic_weekdays: Annotated[list[Weekday], Field(min_length=1, max_length=7)] = Field(
        default_factory=lambda: list(WEEKDAYS[:5]),
        description=(
            'The weekdays the clinic sees patients, as a JSON list (e.g. \'["mon", "thu"]\'); '
            "default Monday to Friday. A request's clinic.weekdays replaces it."
        ),
    )
    ring_catalogue: Path | None = Field(
        None,
        description=(
            "JSON file of the rings frames are built from (name, joint circle diameter, the "
            "angle of each hole or tab); default: the generic catalogue shipped in "
            "gsfixator_core/data/generic_rings.json, which production refuses to plan with."
        ),
    )
    db_pool_size: int = Field(
        40,
        ge=1,
        le=200,
        description=(
            "Database connections per process (at least GSFIXATOR_THREADS + 2: the routes' "
            "threads and the two that check keys and record refusals)."
        ),
    )
    threads: int = Field(
        1,
        ge=1,
        le=200,
        description=(
            "Requests one process works on at once (the thread pool of the routes). The work "
            "is CPU-bound Python and the GIL lets one thread run at a time, so on a local "
            "database more threads only add switching (docs/performance.md has the figures); "
            "raise it when a remote database makes requests wait on the network."
        ),
    )
    max_plans_in_flight: int = Field(
        8,
        ge=1,
        le=1000,
        description=(
            "Planning requests one process holds at once (computing or waiting for its "
            "thread); beyond it a plan request is answered 503 overloaded with Retry-After at "
            "once instead of queueing. A plan waits for at most this many before it: the "
            "bound of its latency under overload (docs/performance.md)."
        ),
    )
    workers: int = Field(
        1,
        ge=1,
        le=64,
        description="Processes `gsfixator serve` starts (one per core serves the most).",
    )

    fhir_patient_system: str = Field(
        "urn:oid:2.16.840.1.113883.4.1",
        min_length=1,
        max_length=255,
        description=(
            "The identifier system of the hospital's patient references in FHIR (the system "
            "of Patient.identifier that patient_ref is a value of); set it to the hospital's."
        ),
    )
    auth: AuthMode = Field(
        "on",
        description=(
            "on: every API call but /livez, /readyz and the docs needs an API key (Authorization: "
            "Bearer). off: the API is open, for local development only (refused in production)."
        ),
    )

    session_hours: int = Field(
        12,
        ge=1,
        le=24 * 30,
        description=(
            "Hours a sign-in to the clinician's pages (/app/) lasts, from the moment of signing "
            "in; a session also ends at sign-out and as soon as its API key is revoked."
        ),
    )

    audit_secret: SecretStr | None = Field(
        None,
        min_length=32,
        description=(
            "The server's secret key of the audit log's request hashes (HMAC-SHA256, at least "
            "32 characters; e.g. `python -c 'import secrets; print(secrets.token_urlsafe(32))'`). "
            "Kept in the environment, never in the database, so that whoever holds the log "
            "cannot test guesses of what a request held. Unset: a random key per process "
            "(the hashes can then never be checked against a request): set it in production. "
            "Rotation: docs/security.md."
        ),
    )
    cookie_secure: bool = Field(
        True,
        description=(
            "Whether the pages' cookies are Secure (sent over HTTPS only) while keys are on. "
            "false only for a development server on plain HTTP (refused in production)."
        ),
    )
    auth_failures_per_minute: int = Field(
        10,
        ge=1,
        le=10_000,
        description=(
            "Failed sign-ins and invalid API keys one client address may send per minute; "
            "more are answered 429 until the minute ends."
        ),
    )
    plans_per_minute: int = Field(
        3000,
        ge=1,
        le=10_000_000,
        description=(
            "Plans and revisions (computed or previewed) one API key may ask for per minute; "
            "more are answered 429 until the minute ends (none with GSFIXATOR_AUTH=off)."
        ),
    )
    body_read_timeout_s: float = Field(
        30.0,
        gt=0,
        le=600,
        description="Seconds a client may take to send a request body; slower ones get 408.",
    )
    keep_alive_timeout_s: int = Field(
        5, ge=1, le=300, description="Seconds an idle connection is kept open between requests."
    )
    pdf_cache_size: int = Field(
        64,
        ge=0,
        le=10_000,
        description="Rendered prescriptions (PDF) kept in memory, by plan id (plans never change).",
    )

    @field_validator("log_level", "env", "auth", mode="before")
    @classmethod
    def _lower(cls, value: object) -> object:
        return value.strip().lower() if isinstance(value, str) else value

    @field_validator("database_url")
    @classmethod
    def _database_url(cls, value: str, info: ValidationInfo) -> str:
        data_dir = info.data.get("data_dir")
        if not isinstance(data_dir, Path):
            raise ValueError("cannot derive the default database: GSFIXATOR_DATA_DIR is invalid")
        return _normalise_database_url(value, data_dir)

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.env == "production" and self.log_level == "debug":
            raise ValueError(
                "GSFIXATOR_LOG_LEVEL=debug is refused in production: debug logs may carry "
                "patient data"
            )
        if self.db_pool_size < self.threads + SIDE_THREADS:
            raise ValueError(
                f"GSFIXATOR_DB_POOL_SIZE={self.db_pool_size} is less than GSFIXATOR_THREADS="
                f"{self.threads} plus the {SIDE_THREADS} threads that check keys and record "
                "refusals: requests would wait for a database connection"
            )
        if self.env == "production" and self.auth == "off":
            raise ValueError(
                "GSFIXATOR_AUTH=off is refused in production: it opens the API to anyone who can "
                "reach it; create API keys with `gsfixator keys create` instead"
            )
        if self.env == "production" and not self.cookie_secure:
            raise ValueError(
                "GSFIXATOR_COOKIE_SECURE=false is refused in production: the session cookie "
                "would be sent over plain HTTP"
            )
        if self.strut_catalogue is not None:
            check_catalogue_file(self.strut_catalogue)
        if self.ring_catalogue is not None:
            check_ring_catalogue_file(self.ring_catalogue)
        return self

    @property
    def secure_cookies(self) -> bool:
        """Whether the pages' cookies are Secure: whenever keys are on, unless a development
        server on plain HTTP opted out (``GSFIXATOR_COOKIE_SECURE=false``)."""
        return self.cookie_secure and (self.auth == "on" or self.env == "production")

    @property
    def is_sqlite(self) -> bool:
        """Whether the database is an SQLite file."""
        return self.database_url.startswith("sqlite")


def check_production_catalogue(settings: Settings) -> None:
    """Refuse to serve production plans on the shipped, illustrative strut catalogue."""
    if settings.env == "production" and settings.strut_catalogue is None:
        raise ValueError(
            "GSFIXATOR_ENV=production needs GSFIXATOR_STRUT_CATALOGUE: the shipped generic "
            "strut catalogue is illustrative; name the JSON file of the struts the hospital "
            "uses (docs/operations.md, 'The strut catalogue')"
        )


def check_catalogue_file(path: Path) -> None:
    """Refuse a strut catalogue file that cannot be read, is not JSON, breaks the catalogue's
    JSON Schema (``gsfixator_core/data/strut_catalogue.schema.json``) or that the core refuses,
    naming the file and the reason."""
    from gsfixator_core import StrutCatalogue

    _check_json_file(
        path,
        "GSFIXATOR_STRUT_CATALOGUE",
        "strut_catalogue.schema.json",
        StrutCatalogue.from_mapping,
    )


def check_ring_catalogue_file(path: Path) -> None:
    """Refuse a ring catalogue file as :func:`check_catalogue_file` refuses a strut catalogue
    (its JSON Schema ``gsfixator_core/data/ring_catalogue.schema.json``)."""
    from gsfixator_core.inputs.rings import RingCatalogue

    _check_json_file(
        path, "GSFIXATOR_RING_CATALOGUE", "ring_catalogue.schema.json", RingCatalogue.from_mapping
    )


def _check_json_file(
    path: Path, variable: str, schema_name: str, load: Callable[[Any], object]
) -> None:
    """Refuse a catalogue file that cannot be read, is not JSON, breaks its JSON Schema
    (``schema_name`` beside the generic catalogues) or that ``load`` (the core) refuses."""
    import json

    import jsonschema_rs

    from gsfixator_core.errors import FixatorError

    where = f"{variable}={path}"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{where} cannot be read: {exc.strerror}") from None
    except ValueError as exc:
        raise ValueError(f"{where} is not JSON: {exc}") from None
    schema = json.loads(
        (resources.files("gsfixator_core") / "data" / schema_name).read_text("utf-8")
    )
    problems = [
        f"{'/'.join(str(p) for p in e.instance_path) or '(top)'}: {e.message}"
        for e in jsonschema_rs.validator_for(schema).iter_errors(data)
    ]
    if problems:
        raise ValueError(f"{where} breaks the catalogue format: " + "; ".join(problems[:5]))
    try:
        load(data)
    except FixatorError as exc:
        raise ValueError(f"{where}: {exc.reason}") from None


def _normalise_database_url(raw: str, data_dir: Path) -> str:
    """Return the database URL to use, or raise ``ValueError`` naming what is wrong.

    ``postgres://`` and ``postgresql://`` are read as psycopg 3 (the only PostgreSQL driver
    installed); an empty value means ``<data_dir>/gsfixator.sqlite3``.
    """
    if not raw.strip():
        path = (data_dir / "gsfixator.sqlite3").resolve()
        return URL.create("sqlite+pysqlite", database=str(path)).render_as_string()
    try:
        url = make_url(raw.strip())
    except ArgumentError as exc:
        raise ValueError(f"DATABASE_URL is not a database URL: {exc}") from None
    backend, _, driver = url.drivername.partition("+")
    if backend in ("postgres", "postgresql"):
        if url.drivername not in ("postgres", "postgresql", "postgresql+psycopg"):
            raise ValueError(
                f"DATABASE_URL driver {url.drivername!r} is not supported; "
                "use postgresql+psycopg://"
            )
        url = url.set(drivername="postgresql+psycopg")
    elif backend == "sqlite":
        if driver not in ("", "pysqlite"):
            raise ValueError(
                f"DATABASE_URL driver {url.drivername!r} is not supported; use sqlite://"
            )
        if not url.database or url.database == ":memory:" or url.query.get("mode") == "memory":
            raise ValueError(
                "DATABASE_URL names an in-memory SQLite database: every connection would see "
                "its own empty database; give a file path"
            )
    else:
        raise ValueError(
            f"DATABASE_URL backend {backend!r} is not supported; use sqlite or postgresql"
        )
    return url.render_as_string(hide_password=False)
