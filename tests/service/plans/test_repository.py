"""The plan repository and the engine under it: exact round trips, newest-first keyset pages,
and concurrent writers that neither lose a plan nor meet "database is locked"."""

from __future__ import annotations

import threading
import uuid
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
import sqlalchemy as sa
from pydantic import ValidationError
from sqlalchemy import event
from sqlalchemy.engine import Engine

from service.db.engine import SQLITE_BEGIN_OPTION, SQLITE_BUSY_TIMEOUT_MS, Database, create_engine
from service.plans.repository import PlanKey, PlanRepository
from service.schemas import PlanContent
from service.schemas.plan_variants import plan_request
from service.settings import Settings
from tests.service.fakes import FakePlanner, example_request
from tests.service.stored import insert_document, plan_count, stored_document


@pytest.fixture
def database(database_url: str) -> Iterator[Database]:
    db = Database.connect(database_url, pool_size=10)
    yield db
    db.dispose()


def document(patient_ref: str, created_at: datetime | None = None, **extra: Any) -> dict[str, Any]:
    return {
        "id": str(uuid.uuid4()),
        "created_at": (created_at or datetime.now(UTC)).isoformat(),
        "patient_ref": patient_ref,
        "parent_id": None,
        "revision": 1,
        "software_version": "test",
        "request": example_request(patient_ref=patient_ref),
        **extra,
    }


def test_a_document_reads_back_exactly(database: Database, patient_ref: str) -> None:
    floats = [0.1 + 0.2, 1 / 3, 2.0**-1074, 1.7976931348623157e308, -0.0, 123456789.123456789]
    stored = document(patient_ref, floats=floats, text="ünïcødé ✓", nested={"b": 1, "a": [None]})
    with database.sessions() as session:
        text = insert_document(session, stored)
        assert stored_document(session, stored["id"]) == stored
        assert PlanRepository(session).get_json(stored["id"]) == text
        assert list(stored_document(session, stored["id"]) or {}) == list(stored)  # key order
        assert PlanRepository(session).get_json(str(uuid.uuid4())) is None


def test_nan_never_reaches_the_store(patient_ref: str) -> None:
    """The store takes a :class:`PlanContent`, which cannot hold NaN or infinity."""
    request = plan_request(example_request(patient_ref=patient_ref))
    for bad in (float("nan"), float("inf")):
        content = FakePlanner().plan_document(request, settings=Settings())
        content["steps"][0]["jacobian_condition_number"] = bad
        with pytest.raises(ValidationError, match="finite"):
            PlanContent.model_validate({**content, "request": request})


def test_listing_is_newest_first_with_ties_broken_by_id(
    database: Database, patient_ref: str
) -> None:
    t0 = datetime(2026, 1, 1, tzinfo=UTC)
    times = [t0, t0 + timedelta(microseconds=1), t0 + timedelta(days=1), t0, t0]
    docs = [document(patient_ref, created_at=t) for t in times]
    with database.sessions() as session:
        repository = PlanRepository(session)
        for doc in docs:
            insert_document(session, doc)
        expected = sorted(
            docs, key=lambda d: (datetime.fromisoformat(d["created_at"]), d["id"]), reverse=True
        )
        seen: list[str] = []
        after: PlanKey | None = None
        while True:
            rows, after = repository.list(patient_ref, limit=2, after=after)
            seen.extend(row.id for row in rows)
            if after is None:
                break
        assert seen == [d["id"] for d in expected]
        rows, _ = repository.list(patient_ref, limit=10)
        assert rows[0].created_at == t0 + timedelta(days=1)
        assert rows[0].created_at.tzinfo is not None


def test_naive_datetimes_are_refused(database: Database, patient_ref: str) -> None:
    with database.sessions() as session, pytest.raises(sa.exc.StatementError, match="naive"):
        insert_document(
            session,
            document(patient_ref, created_at=datetime(2026, 1, 1)),  # noqa: DTZ001
        )


def test_eight_concurrent_writers_lose_nothing(database: Database, patient_ref: str) -> None:
    threads, per_thread = 8, 25
    errors: list[BaseException] = []
    barrier = threading.Barrier(threads)

    def write(worker: int) -> None:
        try:
            barrier.wait()
            with database.sessions() as session:
                repository = PlanRepository(session)
                for i in range(per_thread):
                    insert_document(session, document(patient_ref, worker=worker, i=i))
                    # a read between writes: a deferred reader must not block the writers
                    repository.list(patient_ref, limit=5)
        except BaseException as exc:  # collected and reported below
            errors.append(exc)

    workers = [threading.Thread(target=write, args=(w,)) for w in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
    assert not [w for w in workers if w.is_alive()], "a writer hung"
    assert errors == [], [repr(e) for e in errors]
    with database.sessions() as session:
        assert plan_count(session, patient_ref) == threads * per_thread
        rows, _ = PlanRepository(session).list(patient_ref, limit=1000)
        stored = {
            (d["worker"], d["i"]) for d in (stored_document(session, r.id) or {} for r in rows)
        }
    assert stored == {(w, i) for w in range(threads) for i in range(per_thread)}


def _statements(engine: Engine) -> list[str]:
    seen: list[str] = []

    @event.listens_for(engine, "before_cursor_execute")
    def record(conn: Any, cursor: Any, statement: str, *args: Any) -> None:
        words = statement.split()
        seen.append(" ".join(words[:2]) if words[0].upper() == "BEGIN" else words[0].upper())

    return seen


def test_sqlite_writes_begin_immediate_and_reads_deferred(
    database: Database, backend: str, patient_ref: str
) -> None:
    if backend != "sqlite":
        pytest.skip("BEGIN IMMEDIATE is SQLite's; this run is on PostgreSQL")
    seen = _statements(database.engine)
    with database.sessions() as session:
        insert_document(session, document(patient_ref))
        PlanRepository(session).list(patient_ref, limit=1)
    assert seen[0] == "BEGIN IMMEDIATE"
    assert "INSERT" in seen
    assert seen[seen.index("INSERT") + 1 :][0] == "BEGIN DEFERRED"


def test_sqlite_connections_have_the_pragmas(database: Database, backend: str) -> None:
    if backend != "sqlite":
        pytest.skip("pragmas are SQLite's; this run is on PostgreSQL")
    with database.engine.connect() as connection:
        pragma = connection.exec_driver_sql
        assert pragma("PRAGMA journal_mode").scalar() == "wal"
        assert pragma("PRAGMA synchronous").scalar() == 2  # FULL
        assert pragma("PRAGMA foreign_keys").scalar() == 1
        assert pragma("PRAGMA busy_timeout").scalar() == SQLITE_BUSY_TIMEOUT_MS


@pytest.mark.postgres
def test_postgresql_pool_has_its_size_and_pre_ping(database_url: str, backend: str) -> None:
    if backend != "postgresql":
        pytest.skip("runs in the PostgreSQL pass (GSFIXATOR_TEST_DATABASE_URL)")
    database = Database.connect(database_url)
    try:
        assert database.engine.pool.size() == 40  # type: ignore[attr-defined]
        assert database.engine.pool._pre_ping  # type: ignore[attr-defined]
        assert database.engine.dialect.driver == "psycopg"
    finally:
        database.dispose()


def _count_then_insert_race(
    database_url: str, tmp_name: str, begin: str
) -> tuple[int, set[int], list[str]]:
    """8 threads x 30 transactions that read a count and insert it (a read-modify-write)."""
    engine = create_engine(database_url, pool_size=8)
    with engine.begin() as connection:
        connection.exec_driver_sql(f"CREATE TABLE {tmp_name} (n INTEGER)")
    errors: list[str] = []
    barrier = threading.Barrier(8)

    def work() -> None:
        barrier.wait()
        for _ in range(30):
            try:
                with engine.connect() as connection:
                    connection.execution_options(**{SQLITE_BEGIN_OPTION: begin})
                    with connection.begin():
                        n = connection.exec_driver_sql(f"SELECT count(*) FROM {tmp_name}").scalar()
                        connection.exec_driver_sql(f"INSERT INTO {tmp_name} VALUES (?)", (n,))
            except sa.exc.OperationalError as exc:
                errors.append(str(exc.orig))

    threads = [threading.Thread(target=work) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    with engine.connect() as connection:
        values = {row[0] for row in connection.exec_driver_sql(f"SELECT n FROM {tmp_name}")}
        rows = connection.exec_driver_sql(f"SELECT count(*) FROM {tmp_name}").scalar() or 0
    engine.dispose()
    return rows, values, errors


def test_sqlite_write_transactions_serialise_a_read_modify_write(
    empty_database_url: str, backend: str
) -> None:
    if backend != "sqlite":
        pytest.skip("BEGIN IMMEDIATE is SQLite's; this run is on PostgreSQL")
    rows, values, errors = _count_then_insert_race(empty_database_url, "race", "IMMEDIATE")
    assert errors == []
    assert rows == 240 and values == set(range(240))  # every count seen once: nothing lost


def test_sqlite_deferred_transactions_do_meet_the_lock_this_guards_against(
    empty_database_url: str, backend: str
) -> None:
    """Control: the race above is real. With plain BEGIN (DEFERRED) it answers "database is
    locked" (SQLITE_BUSY on the read-to-write upgrade, which busy_timeout cannot wait out)."""
    if backend != "sqlite":
        pytest.skip("BEGIN IMMEDIATE is SQLite's; this run is on PostgreSQL")
    rows, _, errors = _count_then_insert_race(empty_database_url, "race", "DEFERRED")
    assert errors and all("database is locked" in e for e in errors)
    assert rows < 240
