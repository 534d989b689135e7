"""Tampering behind the service's back is found by ``gsfixator audit verify``.

On the database of this pass (an SQLite file, or a fresh PostgreSQL schema), the service
(keys required) stores three plans and serves some reads; then a raw SQL connection -- not the
service -- drops the triggers that refuse UPDATE and DELETE and changes a row. ``gsfixator
audit verify`` must exit 1 and name the first entry that does not match.

What the chain detects (each has a case below):

* a plan's stored document edited (a strut length, say): its creation entry hashed the
  document, so the entry is named;
* a plan's stored request edited: it no longer hashes to the plan's ``request_sha256``;
* a plan's columns changed against its document: handed to another patient (``patient_ref``,
  which the listing searches), to another key (``created_by``, which decides what an
  integration key may read: checked against the key its creation entry names), another
  ``revision``;
* a plan's stored request edited *with* ``request_sha256`` recomputed: it is no longer the
  request the (hashed) document echoes;
* a plan deleted, or a plan row inserted without a creation entry ("smuggled");
* an audit entry edited (any hashed field): its hash no longer matches; edited *with* its hash
  recomputed, the next entry's ``prev_hash`` no longer matches; an entry deleted: a gap.

What it cannot detect (:func:`test_what_the_chain_cannot_detect` shows each, so that a change
making them detectable has to revisit this list):

* a rewrite by someone who can write the database and knows the scheme: a plan edited
  together with its creation entry's ``document_sha256``, every later entry's hashes and the
  chain head recomputed. Nothing in the database is secret (the hashes are unkeyed SHA-256),
  so only an anchor outside it -- the head hash copied elsewhere now and then, or entries
  signed with a key the database never sees -- would catch that;
* the newest entries cut off, with the head moved back, when they created no plan (reads,
  refusals): the chain is shorter but consistent.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.engine import Connection, Engine, make_url

from service.app import create_app
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.db import migrate
from service.db.engine import Database
from service.keys import service as keys
from service.settings import Settings
from tests.service import procs
from tests.service.fakes import example_request

#: The triggers that refuse changes, by dialect: (name, table).
TRIGGERS = {
    "sqlite": [
        ("plans_insert_only_update", "plans"),
        ("plans_insert_only_delete", "plans"),
        ("audit_log_insert_only_update", "audit_log"),
        ("audit_log_insert_only_delete", "audit_log"),
        ("audit_chain_head_advances", "audit_chain_head"),
        ("checkups_insert_only_update", "checkups"),
        ("checkups_insert_only_delete", "checkups"),
    ],
    "postgresql": [
        ("plans_insert_only", "plans"),
        ("audit_log_insert_only", "audit_log"),
        ("audit_chain_head_advances", "audit_chain_head"),
        ("checkups_insert_only", "checkups"),
    ],
}


@dataclass
class Stored:
    """What the service stored: the database, its plans in order, and their creation entries."""

    url: str
    engine: Engine
    plan_ids: list[str]
    creation_seq: dict[str, int]
    last_seq: int
    cwd: Path

    def verify(self) -> tuple[int, str]:
        done = procs.audit_verify(self.url, cwd=self.cwd)
        return done.returncode, done.stdout + done.stderr


def drop_triggers(connection: Connection) -> None:
    dialect = connection.dialect.name
    for name, table in TRIGGERS[dialect]:
        on = f" ON {table}" if dialect == "postgresql" else ""
        connection.exec_driver_sql(f"DROP TRIGGER {name}{on}")


@pytest.fixture
def stored(empty_database_url: str, tmp_path: Path) -> Iterator[Stored]:
    url = empty_database_url
    migrate.upgrade(url)  # in-process: only `audit verify` is the command under test here
    database = Database.connect(url, pool_size=1)
    try:
        with database.sessions() as session:
            origin = audit.Origin.of_command({"command": "test_tamper"})
            integration, clinician = (
                keys.create(session, role=role, name="tamper", origin=origin).text
                for role in ("integration", "clinician")
            )
    finally:
        database.dispose()
    plan_ids = []
    with TestClient(create_app(Settings(database_url=url, auth="on"))) as client:
        for n in range(3):
            body = example_request(patient_ref=f"MRN-tamper-{n}")
            created = client.post("/v1/plans", json=body, headers=procs.bearer(integration))
            assert created.status_code == 201, created.text
            plan_ids.append(created.json()["id"])
        for plan_id in plan_ids[:2]:
            read = client.get(f"/v1/plans/{plan_id}", headers=procs.bearer(clinician))
            assert read.status_code == 200
            schedule = client.get(
                f"/v1/plans/{plan_id}/schedule", headers=procs.bearer(clinician, Accept="text/csv")
            )
            assert schedule.status_code == 200, schedule.text
        refused = client.get("/v1/audit", headers=procs.bearer(clinician))
        assert refused.status_code == 403
    engine = sa.create_engine(make_url(url))
    with engine.connect() as connection:
        creation: dict[str, int] = dict(
            connection.execute(
                sa.text(
                    "SELECT plan_id, seq FROM audit_log WHERE action = 'plan.create' "
                    "AND status = 201"
                )
            ).all()
        )
        last_seq = connection.execute(sa.text("SELECT max(seq) FROM audit_log")).scalar_one()
    result = Stored(url, engine, plan_ids, creation, int(last_seq), tmp_path)
    assert result.verify()[0] == 0
    try:
        yield result
    finally:
        engine.dispose()


def edit_document(text: str) -> str:
    """A clinically meaningful edit: step 1's first strut length half a millimetre longer."""
    document = json.loads(text)
    document["steps"][1]["strut_lengths_mm"][0] += 0.5
    return json.dumps(document, separators=(",", ":"), ensure_ascii=False)


def plan_text(connection: Connection, plan_id: str, column: str = "plan_json") -> str:
    return str(
        connection.execute(
            sa.text(f"SELECT {column} FROM plans WHERE id = :id"), {"id": plan_id}
        ).scalar_one()
    )


Tamper = Callable[[Connection, Stored], int]


def plan_document_edited(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[1]
    connection.execute(
        sa.text("UPDATE plans SET plan_json = :text WHERE id = :id"),
        {"text": edit_document(plan_text(connection, plan_id)), "id": plan_id},
    )
    return s.creation_seq[plan_id]


def plan_request_edited(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[0]
    request = json.loads(plan_text(connection, plan_id, "request_json"))
    request["measurements"]["e_x_mm"] = -20.0
    connection.execute(
        sa.text("UPDATE plans SET request_json = :text WHERE id = :id"),
        {"text": json.dumps(request), "id": plan_id},
    )
    return s.creation_seq[plan_id]


def plan_handed_to_another_patient(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[1]
    connection.execute(
        sa.text("UPDATE plans SET patient_ref = 'MRN-someone-else' WHERE id = :id"),
        {"id": plan_id},
    )
    return s.creation_seq[plan_id]


def plan_handed_to_another_key(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[0]
    connection.execute(
        sa.text("UPDATE plans SET created_by = '0123456789ab' WHERE id = :id"), {"id": plan_id}
    )
    return s.creation_seq[plan_id]


def plan_revision_changed(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[2]
    connection.execute(sa.text("UPDATE plans SET revision = 2 WHERE id = :id"), {"id": plan_id})
    return s.creation_seq[plan_id]


def plan_request_edited_with_its_hash(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[1]
    request = plan_text(connection, plan_id, "request_json").replace("-25.9", "-20.0")
    assert "-20.0" in request
    connection.execute(
        sa.text(
            "UPDATE plans SET request_json = :request, request_sha256 = :digest WHERE id = :id"
        ),
        {"request": request, "digest": sha256_hex(request), "id": plan_id},
    )
    return s.creation_seq[plan_id]


def plan_deleted(connection: Connection, s: Stored) -> int:
    plan_id = s.plan_ids[2]
    connection.execute(sa.text("DELETE FROM plans WHERE id = :id"), {"id": plan_id})
    return s.creation_seq[plan_id]


def audit_entry_edited(connection: Connection, s: Stored) -> int:
    seq = s.creation_seq[s.plan_ids[1]] + 1
    connection.execute(sa.text("UPDATE audit_log SET status = 500 WHERE seq = :seq"), {"seq": seq})
    return seq


def audit_entry_edited_with_its_hash(connection: Connection, s: Stored) -> int:
    seq = s.creation_seq[s.plan_ids[0]]
    row = connection.execute(
        sa.text("SELECT * FROM audit_log WHERE seq = :seq"), {"seq": seq}
    ).one()
    fields = dict(row._mapping)
    fields["api_key_id"] = "0123456789ab"  # blame another key
    fields["created_at"] = _aware(fields["created_at"])
    connection.execute(
        sa.text("UPDATE audit_log SET api_key_id = :key, hash = :hash WHERE seq = :seq"),
        {"key": fields["api_key_id"], "hash": audit.entry_hash(fields), "seq": seq},
    )
    return seq + 1  # its own hash matches now; the next entry's prev_hash does not


def audit_entry_deleted(connection: Connection, s: Stored) -> int:
    seq = s.creation_seq[s.plan_ids[2]] + 1
    connection.execute(sa.text("DELETE FROM audit_log WHERE seq = :seq"), {"seq": seq})
    return seq + 1  # "entry {seq} is missing (next is {seq + 1})", reported at the next one


@pytest.mark.parametrize(
    "tamper",
    [
        plan_document_edited,
        plan_request_edited,
        plan_handed_to_another_patient,
        plan_handed_to_another_key,
        plan_revision_changed,
        plan_request_edited_with_its_hash,
        plan_deleted,
        audit_entry_edited,
        audit_entry_edited_with_its_hash,
        audit_entry_deleted,
    ],
)
def test_a_change_behind_the_service_s_back_is_found(stored: Stored, tamper: Tamper) -> None:
    with stored.engine.begin() as connection:
        drop_triggers(connection)
        seq = tamper(connection, stored)
    status, output = stored.verify()
    assert status == 1, output
    assert f"the audit chain is broken at entry {seq}:" in output, output


def test_a_smuggled_plan_is_found(stored: Stored) -> None:
    """A plan row inserted with no creation entry (the triggers allow INSERT)."""
    with stored.engine.begin() as connection:
        row = connection.execute(
            sa.text("SELECT * FROM plans WHERE id = :id"), {"id": stored.plan_ids[0]}
        ).one()
        values = dict(row._mapping)
        document = json.loads(values["plan_json"])
        document["id"] = values["id"] = "00000000-0000-4000-8000-000000000000"
        values["plan_json"] = json.dumps(document, separators=(",", ":"))
        columns = ", ".join(values)
        connection.execute(
            sa.text(f"INSERT INTO plans ({columns}) VALUES (:{', :'.join(values)})"), values
        )
    status, output = stored.verify()
    assert status == 1, output
    assert "plan 00000000-0000-4000-8000-000000000000 has no creation entry" in output


def _aware(moment: Any) -> Any:
    """SQLite returns naive datetimes for timezone-aware columns (stored as UTC)."""
    from datetime import UTC, datetime

    if isinstance(moment, str):
        moment = datetime.fromisoformat(moment)
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=UTC)


def rewrite_chain_from(connection: Connection, seq: int, change: dict[int, dict[str, Any]]) -> None:
    """Recompute every hash from entry ``seq`` on (with the fields in ``change`` edited) and
    the head: what someone who knows the scheme would do."""
    rows = connection.execute(
        sa.text("SELECT * FROM audit_log WHERE seq >= :seq ORDER BY seq"), {"seq": seq}
    ).all()
    prev_hash = (
        connection.execute(
            sa.text("SELECT hash FROM audit_log WHERE seq = :seq"), {"seq": seq - 1}
        ).scalar_one_or_none()
        or audit.GENESIS
    )
    for row in rows:
        fields = dict(row._mapping)
        fields.update(change.get(int(fields["seq"]), {}))
        fields["prev_hash"] = prev_hash
        fields["created_at"] = _aware(fields["created_at"])
        fields["hash"] = audit.entry_hash(fields)
        connection.execute(
            sa.text(
                "UPDATE audit_log SET prev_hash = :prev_hash, hash = :hash, "
                "document_sha256 = :document_sha256 WHERE seq = :seq"
            ),
            fields,
        )
        prev_hash = fields["hash"]
    connection.execute(
        sa.text("UPDATE audit_chain_head SET last_hash = :hash WHERE id = 1"), {"hash": prev_hash}
    )


def test_what_the_chain_cannot_detect(stored: Stored) -> None:
    """The limits in the module docstring, each made and shown to pass ``audit verify``."""
    plan_id = stored.plan_ids[0]
    with stored.engine.begin() as connection:
        drop_triggers(connection)
        # 1. a plan edited with its creation entry, every read of it and the chain recomputed
        text = edit_document(plan_text(connection, plan_id))
        connection.execute(
            sa.text("UPDATE plans SET plan_json = :text WHERE id = :id"),
            {"text": text, "id": plan_id},
        )
        digest = sha256_hex(text)
        served = connection.execute(
            sa.text(
                "SELECT seq FROM audit_log WHERE plan_id = :id AND document_sha256 IS NOT NULL"
            ),
            {"id": plan_id},
        ).scalars()
        rewrite_chain_from(
            connection,
            stored.creation_seq[plan_id],
            {int(seq): {"document_sha256": digest} for seq in served},
        )
        # 2. the newest entry (a refused request: no plan) cut off, the head moved back
        last = stored.last_seq
        connection.execute(sa.text("DELETE FROM audit_log WHERE seq = :seq"), {"seq": last})
        previous = connection.execute(
            sa.text("SELECT hash FROM audit_log WHERE seq = :seq"), {"seq": last - 1}
        ).scalar_one()
        connection.execute(
            sa.text("UPDATE audit_chain_head SET last_seq = :seq, last_hash = :hash WHERE id = 1"),
            {"seq": last - 1, "hash": previous},
        )
    status, output = stored.verify()
    assert status == 0, output
