"""Database engines: SQLite (embedded default) and PostgreSQL (psycopg 3).

SQLite is set up so that concurrent requests neither answer "database is locked" nor lose a
write:

* ``journal_mode=WAL``: readers never block the writer nor each other;
* ``synchronous=FULL``: a committed plan survives a power cut;
* ``foreign_keys=ON``: ``plans.parent_id`` is enforced;
* ``busy_timeout``: a writer waits for the write lock instead of failing at once;
* SQLAlchemy's documented pysqlite recipe: pysqlite's own transaction handling is switched off
  (``isolation_level = None``) and SQLAlchemy's ``begin`` event emits ``BEGIN`` itself. A
  connection carrying the execution options :data:`WRITE` begins with ``BEGIN IMMEDIATE``,
  which takes the write lock up front: a deferred transaction that reads and then writes can
  fail with ``SQLITE_BUSY`` without waiting, an immediate one cannot.

PostgreSQL gets a pool of ``GSFIXATOR_DB_POOL_SIZE`` connections (at least
``GSFIXATOR_THREADS``, the requests a process serves at once, plus the two side threads of
:mod:`service.threads`), so a request never waits for
a connection that another thread of the same process holds idle, and
``pool_pre_ping`` so a restarted server costs no failed request.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import sqlalchemy as sa
from sqlalchemy import event
from sqlalchemy.engine import URL, Connection, Engine, make_url
from sqlalchemy.orm import Session, sessionmaker

__all__ = [
    "SQLITE_BEGIN_OPTION",
    "SQLITE_BUSY_TIMEOUT_MS",
    "WRITE",
    "Database",
    "create_engine",
    "read_connection",
    "read_transaction",
    "write_transaction",
]

#: Execution option naming how an SQLite transaction begins.
SQLITE_BEGIN_OPTION: Final = "gsfixator_sqlite_begin"
#: Execution options of a connection that will write (``BEGIN IMMEDIATE`` on SQLite).
WRITE: Final[dict[str, Any]] = {SQLITE_BEGIN_OPTION: "IMMEDIATE"}
#: How long an SQLite writer waits for the write lock, milliseconds.
SQLITE_BUSY_TIMEOUT_MS: Final = 30_000

_BEGIN_MODES: Final = frozenset({"DEFERRED", "IMMEDIATE", "EXCLUSIVE"})


@contextmanager
def write_transaction(session: Session) -> Iterator[Session]:
    """A transaction of ``session`` that will write: begun with :data:`WRITE` (``BEGIN
    IMMEDIATE`` on SQLite, so it holds the write lock from its start), committed when the
    block ends, rolled back if it raises. Every write of the service goes through here."""
    with session.begin():
        session.connection(execution_options=WRITE)
        yield session


@contextmanager
def read_transaction(session: Session) -> Iterator[Session]:
    """A transaction of ``session`` that only reads: begun deferred (plain ``BEGIN`` on SQLite,
    which takes no lock until it reads, and under WAL never waits for a writer), ended when
    the block ends. Every read of the repositories goes through here, so each sees one
    snapshot and none leaves the session holding one between calls."""
    with session.begin():
        yield session


@contextmanager
def read_connection(engine: Engine) -> Iterator[Connection]:
    """A connection of ``engine`` of its own, in a transaction that only reads (begun deferred,
    as :func:`read_transaction`'s), ended and handed back to the pool when the block ends: for
    a lookup of every request, where a :class:`Session`'s bookkeeping would cost as much as
    the query itself."""
    with engine.connect() as connection, connection.begin():
        yield connection


def create_engine(database_url: str, *, pool_size: int = 40) -> Engine:
    """Create the engine for ``database_url`` (``sqlite+pysqlite://`` or ``postgresql+psycopg://``).

    Parameters
    ----------
    database_url : str
        A URL as :class:`service.settings.Settings` normalises it.
    pool_size : int
        Connections kept per process (and the most that are ever opened).
    """
    url = make_url(database_url)
    if url.get_backend_name() == "sqlite":
        return _sqlite_engine(url, pool_size=pool_size)
    return sa.create_engine(
        url,
        pool_size=pool_size,
        max_overflow=0,
        pool_timeout=30,
        pool_pre_ping=True,
    )


def _sqlite_engine(url: URL, *, pool_size: int) -> Engine:
    if url.database:
        Path(url.database).parent.mkdir(parents=True, exist_ok=True)
    engine = sa.create_engine(
        url,
        pool_size=pool_size,
        max_overflow=0,
        pool_timeout=30,
        connect_args={"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000},
    )

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        # Take transaction control away from pysqlite (SQLAlchemy pysqlite docs, "Serializable
        # isolation / Savepoints / Transactional DDL"); _on_begin emits BEGIN instead.
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        try:
            cursor.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_MS}")
            cursor.execute("PRAGMA journal_mode = WAL")
            cursor.execute("PRAGMA synchronous = FULL")
            cursor.execute("PRAGMA foreign_keys = ON")
        finally:
            cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection: Connection) -> None:
        mode = connection.get_execution_options().get(SQLITE_BEGIN_OPTION, "DEFERRED")
        if mode not in _BEGIN_MODES:
            raise ValueError(f"{SQLITE_BEGIN_OPTION} must be one of {sorted(_BEGIN_MODES)}")
        connection.exec_driver_sql(f"BEGIN {mode}")

    return engine


@dataclass(frozen=True, slots=True)
class Database:
    """The engine and session factory of one application instance (held in ``app.state``)."""

    engine: Engine
    sessions: sessionmaker[Session]

    @classmethod
    def connect(cls, database_url: str, *, pool_size: int = 40) -> Database:
        """Create the engine and a session factory; nothing is connected until first use."""
        engine = create_engine(database_url, pool_size=pool_size)
        return cls(engine=engine, sessions=sessionmaker(engine, expire_on_commit=False))

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
