"""The audit chain: what is recorded, that concurrent appenders never fork it, that the database
refuses to change it, that ``gsfixator audit verify`` finds a change made behind the service's
back (triggers dropped), and ``GET /v1/audit``."""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import subprocess
import sys
import threading
import uuid
from collections.abc import Callable, Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.exc import DBAPIError

from service.audit import service as audit
from service.audit import verification
from service.auth.canonical import canonical_request, sha256_hex
from service.db import migrate
from service.db.engine import Database
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer, key_maker
from tests.service.fakes import example_request

_TRIGGERS_SQLITE = {
    "audit_log": ("audit_log_insert_only_update", "audit_log_insert_only_delete"),
    "plans": ("plans_insert_only_update", "plans_insert_only_delete"),
    "audit_chain_head": ("audit_chain_head_advances", "audit_chain_head_no_delete"),
}


@pytest.fixture
def fresh(empty_database_url: str) -> Iterator[Database]:
    """A migrated database of this test alone (its chain starts empty)."""
    migrate.upgrade(empty_database_url)
    database = Database.connect(empty_database_url, pool_size=10)
    yield database
    database.dispose()


@pytest.fixture
def fresh_client(
    fresh: Database, empty_database_url: str, make_client: Callable[..., TestClient], tmp_path: Path
) -> TestClient:
    """A client (auth off) of the app on :func:`fresh`."""
    return make_client(Settings(database_url=empty_database_url, data_dir=tmp_path, auth="off"))


#: The origin of an entry appended outside any request or command (no key, nothing asked).
NO_ORIGIN = audit.Origin(api_key_id=None, request_id=None, request_sha256=sha256_hex(b""))


def entries(database: Database) -> list[dict[str, Any]]:
    with database.sessions() as session:
        page, _ = audit.page(session, after=0, limit=10_000)
    return page


def verify(database: Database) -> verification.Verification:
    with database.sessions() as session:
        return verification.verify(session)


def drop_triggers(database: Database, *tables: str) -> None:
    """What someone with the database's credentials can do: switch the guards off."""
    with database.engine.begin() as connection:
        for table in tables:
            if connection.dialect.name == "postgresql":
                connection.exec_driver_sql(f"ALTER TABLE {table} DISABLE TRIGGER USER")
            else:
                for name in _TRIGGERS_SQLITE[table]:
                    connection.exec_driver_sql(f"DROP TRIGGER {name}")


def make_plans(client: TestClient, n: int = 3) -> list[dict[str, Any]]:
    plans = []
    for _ in range(n):
        response = client.post("/v1/plans", json=example_request())
        assert response.status_code == 201, response.text
        plans.append(response.json())
        assert client.get(response.headers["location"]).status_code == 200
    return plans


# --- what is recorded -------------------------------------------------------------------------


def test_creations_reads_listings_and_refusals_are_recorded(
    fresh: Database,
    empty_database_url: str,
    make_client: Callable[..., TestClient],
    tmp_path: Path,
) -> None:
    make, close = key_maker(empty_database_url)
    try:
        integration, clinician = make("integration"), make("clinician")
        client = make_client(
            Settings(database_url=empty_database_url, data_dir=tmp_path, auth="on")
        )
        integration_id, clinician_id = integration.split("_")[1], clinician.split("_")[1]
        created = client.post("/v1/plans", json=example_request(), headers=bearer(integration))
        plan_id = created.json()["id"]
        client.get(f"/v1/plans/{plan_id}", headers=bearer(clinician))
        client.get("/v1/plans", params={"patient_ref": "MRN-0042"}, headers=bearer(clinician))
        client.get(f"/v1/plans/{plan_id}")  # 401
        client.post("/v1/plans", json=example_request(), headers=bearer(clinician))  # 403
        client.post(  # 422
            "/v1/plans", json=example_request(mounting_case=2), headers=bearer(integration)
        )
    finally:
        close()
    seen = [
        (e["action"], e["status"], e["api_key_id"], e["plan_id"], e["subject_key_id"])
        for e in entries(fresh)
    ]
    assert seen == [
        ("key.create", None, None, None, integration_id),
        ("key.create", None, None, None, clinician_id),
        ("plan.create", 201, integration_id, plan_id, None),
        ("plan.read", 200, clinician_id, plan_id, None),
        ("plan.list", 200, clinician_id, None, None),
        ("plan.read", 401, None, plan_id, None),
        ("plan.create", 403, clinician_id, None, None),
        ("plan.create", 422, integration_id, None, None),
    ]
    stored = entries(fresh)
    assert stored[2]["document_sha256"] == sha256_hex(created.content)
    assert stored[3]["document_sha256"] == stored[2]["document_sha256"]
    assert all(e["software_version"] and len(e["request_sha256"]) == 64 for e in stored)
    assert "MRN-0042" not in json.dumps(stored, default=str)  # hashed, never stored as text
    assert verify(fresh) == verification.Verification(entries=8, plans=1)


_KEY = b"k" * 32


def test_the_request_hash_is_a_keyed_hash_of_the_canonical_request() -> None:
    body = {"b": [1, 2.5, "ü"], "a": {"y": None, "x": True}}
    compact = json.dumps(body, separators=(",", ":")).encode()
    spaced = json.dumps(body, indent=4, sort_keys=True).encode()
    digest = canonical_request("post", "/v1/plans", [("z", "1"), ("a", "2")], compact, key=_KEY)
    assert digest == canonical_request(
        "POST", "/v1/plans", [("a", "2"), ("z", "1")], spaced, key=_KEY
    )
    canonical = (
        '{"body":{"a":{"x":true,"y":null},"b":[1,2.5,"ü"]},"method":"POST",'
        '"path":"/v1/plans","query":[["a","2"],["z","1"]]}'
    ).encode()
    # RFC 2104 HMAC-SHA256 of the canonical JSON, computed here by the standard library
    assert digest == hmac.new(_KEY, canonical, hashlib.sha256).hexdigest()
    # without the key, hashing the canonical form of a guess confirms nothing
    assert digest != sha256_hex(canonical)
    assert digest != canonical_request(
        "POST", "/v1/plans", [("a", "2"), ("z", "1")], compact, key=b"another key" * 3
    )
    assert digest != canonical_request("POST", "/v1/plans", [], compact, key=_KEY)
    # a body parsed already is hashed as the same document
    assert digest == canonical_request(
        "POST", "/v1/plans", [("a", "2"), ("z", "1")], compact, key=_KEY, document=body
    )
    # a body that is not JSON is hashed as bytes, not dropped
    nan = canonical_request("GET", "/x", [], b"NaN", key=_KEY)
    assert nan != canonical_request("GET", "/x", [], b"", key=_KEY)
    assert nan != canonical_request("GET", "/x", [], b"Infinity", key=_KEY)


def test_each_hash_covers_its_entry_and_the_one_before(fresh: Database) -> None:
    with fresh.sessions() as session:
        for i in range(3):
            audit.record(session, NO_ORIGIN, action=f"test.{i}", status=200)
    chain = entries(fresh)
    assert [e["seq"] for e in chain] == [1, 2, 3]
    assert chain[0]["prev_hash"] == audit.GENESIS
    for before, after in zip(chain, chain[1:], strict=False):
        assert after["prev_hash"] == before["hash"]
    for entry in chain:
        assert audit.entry_hash(entry) == entry["hash"]
        assert audit.entry_hash({**entry, "action": "other"}) != entry["hash"]
        assert audit.entry_hash({**entry, "prev_hash": "1" * 64}) != entry["hash"]


# --- concurrency ------------------------------------------------------------------------------


def test_concurrent_appenders_never_fork_the_chain(
    fresh: Database, empty_database_url: str
) -> None:
    """8 threads on two engines (as two processes would be) append 25 entries each."""
    other = Database.connect(empty_database_url, pool_size=4)
    errors: list[BaseException] = []
    barrier = threading.Barrier(8)

    def append(worker: int) -> None:
        try:
            database = fresh if worker % 2 else other
            barrier.wait()
            with database.sessions() as session:
                for i in range(25):
                    audit.record(session, NO_ORIGIN, action=f"w{worker}.{i}", status=200)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=append, args=(w,)) for w in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    other.dispose()
    assert errors == [], [repr(e) for e in errors]
    chain = entries(fresh)
    assert [e["seq"] for e in chain] == list(range(1, 201))
    assert len({e["prev_hash"] for e in chain}) == 200  # no two entries share a predecessor
    assert {e["action"] for e in chain} == {f"w{w}.{i}" for w in range(8) for i in range(25)}
    assert verify(fresh) == verification.Verification(entries=200, plans=0)


def test_concurrent_plan_creation_keeps_the_chain(
    fresh_client: TestClient, fresh: Database
) -> None:
    barrier = threading.Barrier(6)
    statuses: list[int] = []

    def create() -> None:
        barrier.wait()
        for _ in range(5):
            statuses.append(fresh_client.post("/v1/plans", json=example_request()).status_code)

    threads = [threading.Thread(target=create) for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(120)
    assert statuses == [201] * 30
    assert verify(fresh) == verification.Verification(entries=30, plans=30)


# --- the database refuses changes -------------------------------------------------------------


def test_triggers_refuse_update_and_delete_of_audit_entries(
    fresh: Database, empty_database_url: str, backend: str
) -> None:
    make, close = key_maker(empty_database_url)
    make("clinician")
    close()
    with fresh.sessions() as session:
        audit.record(session, NO_ORIGIN, action="test", status=200)
        audit.record(session, NO_ORIGIN, action="test", status=200)
    refused = [
        "UPDATE audit_log SET action = 'changed' WHERE seq = 1",
        "DELETE FROM audit_log WHERE seq = 3",
        "DELETE FROM audit_log",
        "DELETE FROM audit_chain_head",
        "UPDATE audit_chain_head SET last_seq = 1",
        "UPDATE audit_chain_head SET last_seq = last_seq + 1",  # to no entry
        # an entry that does not extend the head
        "INSERT INTO audit_log (seq, created_at, action, request_sha256, software_version, "
        f"prev_hash, hash) VALUES (7, '2026-01-01', 'forged', '{'0' * 64}', 'x', '{'0' * 64}', "
        f"'{'1' * 64}')",
        "UPDATE api_keys SET role = 'admin'",
        "DELETE FROM api_keys",
    ]
    for statement in refused:
        with pytest.raises(DBAPIError), fresh.engine.begin() as connection:
            connection.exec_driver_sql(statement)
    if backend == "postgresql":  # TRUNCATE skips row triggers: it has its own
        for table in ("audit_log", "plans", "api_keys", "audit_chain_head", "idempotency_keys"):
            with (
                pytest.raises(DBAPIError, match="cannot be truncated"),
                fresh.engine.begin() as connection,
            ):
                connection.exec_driver_sql(f"TRUNCATE {table} CASCADE")
    assert [e["action"] for e in entries(fresh)] == ["key.create", "test", "test"]
    assert verify(fresh).problem is None


def test_keys_can_be_revoked_once_and_never_restored(
    fresh: Database, empty_database_url: str
) -> None:
    make, close = key_maker(empty_database_url)
    key_id = make("clinician").split("_")[1]
    close()
    # a revocation that also hands the key to another owner (whose plans it would read)
    with pytest.raises(DBAPIError, match="revoked, once"), fresh.engine.begin() as connection:
        connection.execute(
            sa.text(
                "UPDATE api_keys SET revoked_at = CURRENT_TIMESTAMP, owner_id = '0123456789ab' "
                "WHERE id = :i"
            ),
            {"i": key_id},
        )
    with fresh.engine.begin() as connection:
        connection.execute(
            sa.text("UPDATE api_keys SET revoked_at = CURRENT_TIMESTAMP WHERE id = :i"),
            {"i": key_id},
        )
    with pytest.raises(DBAPIError, match="revoked, once"), fresh.engine.begin() as connection:
        connection.execute(
            sa.text("UPDATE api_keys SET revoked_at = NULL WHERE id = :i"), {"i": key_id}
        )


def test_a_completed_idempotency_key_is_final(fresh_client: TestClient, fresh: Database) -> None:
    key = str(uuid.uuid4())
    first = fresh_client.post("/v1/plans", json=example_request(), headers={"Idempotency-Key": key})
    other = fresh_client.post("/v1/plans", json=example_request()).json()["id"]
    for statement in (
        f"UPDATE idempotency_keys SET plan_id = '{other}'",
        "DELETE FROM idempotency_keys",
    ):
        with pytest.raises(DBAPIError, match="final"), fresh.engine.begin() as connection:
            connection.exec_driver_sql(statement)
    replay = fresh_client.post(
        "/v1/plans", json=example_request(), headers={"Idempotency-Key": key}
    )
    assert replay.content == first.content


# --- tampering behind the service's back ------------------------------------------------------


def test_an_edited_entry_is_named(fresh_client: TestClient, fresh: Database) -> None:
    make_plans(fresh_client)
    assert verify(fresh).problem is None
    drop_triggers(fresh, "audit_log")
    with fresh.engine.begin() as connection:
        connection.exec_driver_sql("UPDATE audit_log SET status = 200 WHERE seq = 3")
    outcome = verify(fresh)
    assert (outcome.seq, outcome.problem) == (3, "its hash does not match its content")
    assert outcome.entries == 2


def test_an_edited_entry_with_a_recomputed_hash_breaks_the_next_link(
    fresh_client: TestClient, fresh: Database
) -> None:
    make_plans(fresh_client)
    drop_triggers(fresh, "audit_log")
    forged = {**entries(fresh)[1], "action": "plan.read", "api_key_id": "somebodyelse"}
    with fresh.engine.begin() as connection:
        connection.execute(
            sa.text("UPDATE audit_log SET action = :a, api_key_id = :k, hash = :h WHERE seq = 2"),
            {"a": forged["action"], "k": forged["api_key_id"], "h": audit.entry_hash(forged)},
        )
    outcome = verify(fresh)
    assert (outcome.seq, outcome.problem) == (
        3,
        "its prev_hash is not the hash of the entry before",
    )


@pytest.mark.parametrize(
    ("seq", "message"), [(2, "entry 2 is missing"), (6, "entries were removed")]
)
def test_a_removed_entry_is_named(
    fresh_client: TestClient, fresh: Database, seq: int, message: str
) -> None:
    make_plans(fresh_client)  # 6 entries: create, read, create, read, create, read
    drop_triggers(fresh, "audit_log")
    with fresh.engine.begin() as connection:
        connection.exec_driver_sql(f"DELETE FROM audit_log WHERE seq = {seq}")
    outcome = verify(fresh)
    assert outcome.problem is not None and message in outcome.problem


def test_an_edited_plan_is_named(fresh_client: TestClient, fresh: Database) -> None:
    plans = make_plans(fresh_client)
    drop_triggers(fresh, "plans")
    target = plans[1]["id"]
    with fresh.engine.begin() as connection:
        connection.execute(
            sa.text(
                "UPDATE plans SET plan_json = replace(plan_json, '\"steps\":', '\"steps\" :') "
                "WHERE id = :i"
            ),
            {"i": target},
        )
    outcome = verify(fresh)
    assert outcome.problem == f"plan {target} differs from the document its creation entry hashed"
    assert outcome.seq == 3  # the entry that created it


@pytest.mark.parametrize("how", ["deleted", "inserted"])
def test_a_removed_or_smuggled_plan_is_named(
    fresh_client: TestClient, fresh: Database, how: str
) -> None:
    plans = make_plans(fresh_client)
    drop_triggers(fresh, "plans")
    with fresh.engine.begin() as connection:
        if how == "deleted":
            connection.execute(sa.text("DELETE FROM plans WHERE id = :i"), {"i": plans[0]["id"]})
        else:
            connection.exec_driver_sql(
                "INSERT INTO plans (id, created_at, patient_ref, parent_id, revision, request_json,"
                " plan_json, request_sha256, software_version) SELECT 'smuggled', created_at, "
                "patient_ref, NULL, 1, request_json, plan_json, request_sha256, software_version "
                f"FROM plans WHERE id = '{plans[0]['id']}'"
            )
    outcome = verify(fresh)
    expected = (
        f"plan {plans[0]['id']} it created is missing"
        if how == "deleted"
        else "plan smuggled has no creation entry in the audit log"
    )
    assert outcome.problem == expected


def run_verify(database_url: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", "audit", "verify"],
        capture_output=True,
        text=True,
        env={**os.environ, "DATABASE_URL": database_url},
        cwd=cwd,
        timeout=120,
        check=False,
    )


def test_audit_verify_command(
    fresh_client: TestClient, fresh: Database, empty_database_url: str, tmp_path: Path
) -> None:
    make_plans(fresh_client, 2)
    intact = run_verify(empty_database_url, tmp_path)
    assert intact.returncode == 0, intact.stderr
    assert "4 audit entries and 2 plans verified" in intact.stdout
    drop_triggers(fresh, "audit_log")
    with fresh.engine.begin() as connection:
        connection.exec_driver_sql("UPDATE audit_log SET api_key_id = 'someone' WHERE seq = 2")
    broken = run_verify(empty_database_url, tmp_path)
    assert broken.returncode == 1
    assert "broken at entry 2" in broken.stderr and "hash does not match" in broken.stderr


# --- GET /v1/audit ----------------------------------------------------------------------------


def test_audit_pages_through_the_chain(
    fresh: Database, empty_database_url: str, make_client: Callable[..., TestClient], tmp_path: Path
) -> None:
    with fresh.sessions() as session:
        for i in range(7):
            audit.record(session, NO_ORIGIN, action=f"test.{i}", status=200)
    make, close = key_maker(empty_database_url)
    auditor = bearer(make("auditor"))
    close()
    client = make_client(
        Settings(database_url=empty_database_url, data_dir=tmp_path, auth="on", max_page_size=3)
    )
    seen: list[dict[str, Any]] = []
    cursor: str | None = None
    while True:
        page = client.get("/v1/audit", params={"cursor": cursor} if cursor else {}, headers=auditor)
        assert page.status_code == 200, page.text
        body = page.json()
        assert len(body["items"]) <= 3
        seen.extend(body["items"])
        cursor = body["next_cursor"]
        if cursor is None:
            break
    assert [e["seq"] for e in seen] == list(range(1, 9))  # 7 + the auditor key's creation
    assert [audit.entry_hash({**e, "created_at": _when(e["created_at"])}) for e in seen] == [
        e["hash"] for e in seen
    ]
    for params in ({"limit": 4}, {"cursor": "x"}, {"cursor": "-1"}, {"limit": 0}):
        refused = client.get("/v1/audit", params=params, headers=auditor)
        assert refused.status_code == 422, params
        assert refused.json()["errors"][0]["parameter"] in ("limit", "cursor")


def _when(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def test_audit_is_for_auditors_only(
    make_client: Callable[..., TestClient], auth_settings: Settings, make_key: KeyMaker
) -> None:
    client = make_client(auth_settings)
    assert client.get("/v1/audit", headers=bearer(make_key("auditor"))).status_code == 200
    for role in ("integration", "clinician", "admin"):
        assert client.get("/v1/audit", headers=bearer(make_key(role))).status_code == 403
