"""The audit chain of check-ups: their entries name the plan checked and hash the check-up's
report, and ``gsfixator audit verify`` still finds the chain and the plans as they should be
(while a plan read that hashed another document is still a mismatch)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from service.audit import service as audit
from service.audit import verification
from service.auth.canonical import sha256_hex
from service.db import migrate
from service.db.engine import Database
from service.examples import safe_request
from service.settings import Settings
from tests.service.audit.test_tamper import drop_triggers


@pytest.fixture
def fresh(empty_database_url: str) -> Iterator[Database]:
    """A migrated database of this test alone (its chain starts empty)."""
    migrate.upgrade(empty_database_url)
    database = Database.connect(empty_database_url, pool_size=2)
    yield database
    database.dispose()


def verify(database: Database) -> verification.Verification:
    with database.sessions() as session:
        return verification.verify(session)


def _checked_plan(
    make_client: Callable[..., TestClient], database_url: str, tmp_path: Path, patient_ref: str
) -> tuple[TestClient, dict[str, Any], Any]:
    """A client of the real planner, a plan of ``patient_ref`` and its check-up on day 12 at
    the readings prescribed (the answer of its POST)."""
    client = make_client(
        Settings(database_url=database_url, data_dir=tmp_path, auth="off"), real=True
    )
    plan = client.post(
        "/v1/plans", json=safe_request(patient_ref=patient_ref, uncertainty_trials=0)
    ).json()
    step = [s for s in plan["steps"] if s["day"] == 12][-1]
    recorded = client.post(
        f"/v1/plans/{plan['id']}/checkups",
        json={"day": 12, "strut_readings_mm": step["strut_readings_mm"]},
    )
    assert recorded.status_code == 201
    return client, plan, recorded


def test_a_checkup_and_its_listing_verify(
    fresh: Database,
    empty_database_url: str,
    make_client: Callable[..., TestClient],
    tmp_path: Path,
) -> None:
    client, plan, recorded = _checked_plan(
        make_client, empty_database_url, tmp_path, "MRN-audit-checkup"
    )
    assert client.get(f"/v1/plans/{plan['id']}").status_code == 200
    assert verify(fresh) == verification.Verification(entries=3, plans=1)
    # a plan read that hashed another document than the plan's is still found out
    with fresh.sessions() as session:
        origin = audit.Origin(api_key_id=None, request_id=None, request_sha256=sha256_hex(b""))
        audit.record(
            session,
            origin,
            action="plan.read",
            plan_id=plan["id"],
            document_sha256=sha256_hex(recorded.text),
        )
    outcome = verify(fresh)
    assert outcome.seq == 4 and outcome.problem is not None
    assert "differs from the one plan" in outcome.problem


def test_an_altered_or_removed_checkup_is_found(
    fresh: Database,
    empty_database_url: str,
    make_client: Callable[..., TestClient],
    tmp_path: Path,
) -> None:
    client, plan, recorded = _checked_plan(
        make_client, empty_database_url, tmp_path, "MRN-audit-checkup2"
    )
    checkup_id = recorded.json()["id"]
    assert verify(fresh).problem is None
    with fresh.engine.begin() as connection:
        drop_triggers(connection)
        text = connection.execute(
            sa.text("SELECT checkup_json FROM checkups WHERE id = :id"), {"id": checkup_id}
        ).scalar_one()
        # one strut's difference rewritten: the report says something the service never said
        altered = text.replace('"off_plan_struts":[]', '"off_plan_struts":[3]')
        assert altered != text
        connection.execute(
            sa.text("UPDATE checkups SET checkup_json = :t WHERE id = :id"),
            {"t": altered, "id": checkup_id},
        )
    outcome = verify(fresh)
    assert outcome.problem is not None and checkup_id in outcome.problem
    with fresh.engine.begin() as connection:
        connection.execute(sa.text("DELETE FROM checkups WHERE id = :id"), {"id": checkup_id})
    outcome = verify(fresh)
    assert outcome.problem is not None and "missing" in outcome.problem
