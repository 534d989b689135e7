"""``Idempotency-Key`` on plan creation: replays, reuse, in-flight requests, races, failures,
and the key, the plan and the audit entry committed together."""

from __future__ import annotations

import json
import threading
import uuid
from collections.abc import Callable, Iterator
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from gsfixator_core.errors import ImpossibleTriangleError
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.db.engine import Database
from service.db.models import IdempotencyRow
from service.plans import idempotency
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer
from tests.service.fakes import FakePlanner, example_request

JSON = {"content-type": "application/json"}


def post(client: TestClient, body: bytes | str, key: str | None, **headers: str) -> Any:
    extra = {} if key is None else {idempotency.HEADER: key}
    return client.post("/v1/plans", content=body, headers={**JSON, **extra, **headers})


@pytest.fixture
def database(database_url: str) -> Iterator[Database]:
    db = Database.connect(database_url, pool_size=4)
    yield db
    db.dispose()


def plan_count(database: Database, patient_ref: str) -> int:
    with database.engine.connect() as connection:
        return int(
            connection.scalar(
                sa.text("SELECT count(*) FROM plans WHERE patient_ref = :p"), {"p": patient_ref}
            )
            or 0
        )


def test_same_key_and_body_answer_the_same_plan_byte_for_byte(
    client: TestClient, fake_planner: FakePlanner, database: Database, patient_ref: str
) -> None:
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    first = post(client, body, key)
    again = post(client, body, key)
    assert first.status_code == again.status_code == 201, again.text
    assert again.content == first.content
    assert again.headers["location"] == first.headers["location"]
    assert again.headers["idempotent-replayed"] == "true"
    assert "idempotent-replayed" not in first.headers
    assert len(fake_planner.calls) == 1  # computed once
    assert plan_count(database, patient_ref) == 1
    # without the key, the same body is a new plan
    assert post(client, body, None).json()["id"] != first.json()["id"]


def test_same_key_with_another_body_or_path_is_422(client: TestClient, patient_ref: str) -> None:
    key = str(uuid.uuid4())
    first = post(client, json.dumps(example_request(patient_ref=patient_ref)), key)
    assert first.status_code == 201
    spaced = json.dumps(
        example_request(patient_ref=patient_ref), indent=2
    )  # same JSON, other bytes
    for response in (
        post(client, json.dumps(example_request(patient_ref=patient_ref + "-2")), key),
        post(client, spaced, key),
        client.post(
            f"/v1/plans/{first.json()['id']}/revisions",
            content=json.dumps(example_request(patient_ref=patient_ref)),
            headers={**JSON, idempotency.HEADER: key},
        ),
    ):
        assert response.status_code == 422, response.text
        problem = response.json()
        assert problem["code"] == "idempotency_key_reused"
        assert problem["errors"][0]["parameter"] == idempotency.HEADER


class GatedPlanner(FakePlanner):
    """Waits at ``gate`` inside the computation (so a request stays in flight)."""

    def __init__(self) -> None:
        super().__init__()
        self.entered = threading.Event()
        self.gate = threading.Event()

    def plan_document(self, request: Any, *, settings: Settings, parent: Any = None) -> Any:
        self.entered.set()
        assert self.gate.wait(30), "the test never opened the gate"
        return super().plan_document(request, settings=settings, parent=parent)


def test_a_request_still_in_flight_is_409_then_the_plan_is_replayed(
    make_client: Callable[..., TestClient], settings: Settings, patient_ref: str
) -> None:
    planner = GatedPlanner()
    # two threads: one request held inside the planner, the other answered meanwhile
    client = make_client(settings.model_copy(update={"threads": 2}), planner=planner)
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    answers: list[Any] = []
    first = threading.Thread(target=lambda: answers.append(post(client, body, key)))
    first.start()
    try:
        assert planner.entered.wait(30)
        busy = post(client, body, key)
        assert busy.status_code == 409, busy.text
        assert busy.json()["code"] == "idempotency_key_in_flight"
        assert busy.headers["retry-after"] == "1"
    finally:
        planner.gate.set()
        first.join(30)
    assert answers[0].status_code == 201
    replay = post(client, body, key)
    assert (replay.status_code, replay.content) == (201, answers[0].content)


def test_a_failed_request_releases_its_key(
    make_client: Callable[..., TestClient], settings: Settings, patient_ref: str
) -> None:
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    failing = make_client(settings, planner=FakePlanner(ImpossibleTriangleError("no")))
    assert post(failing, body, key).status_code == 422
    crashing = make_client(settings, planner=FakePlanner(RuntimeError("boom")))
    assert post(crashing, body, key).status_code == 500
    working = make_client(settings)
    assert post(working, body, key).status_code == 201


def test_concurrent_requests_with_one_key_make_one_plan(
    make_client: Callable[..., TestClient], settings: Settings, database: Database, patient_ref: str
) -> None:
    client = make_client(settings)
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    threads, barrier = 8, threading.Barrier(8)
    answers: list[Any] = []
    lock = threading.Lock()

    def send() -> None:
        barrier.wait()
        response = post(client, body, key)
        with lock:
            answers.append(response)

    workers = [threading.Thread(target=send) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(60)
    assert len(answers) == threads
    assert {a.status_code for a in answers} <= {201, 409}, [a.text for a in answers]
    created = [a for a in answers if a.status_code == 201]
    assert created and len({a.content for a in created}) == 1
    assert len([a for a in created if "idempotent-replayed" not in a.headers]) == 1
    assert plan_count(database, patient_ref) == 1
    final = post(client, body, key)
    assert (final.status_code, final.content) == (201, created[0].content)


def test_keys_belong_to_their_api_key(
    make_client: Callable[..., TestClient],
    auth_settings: Settings,
    make_key: KeyMaker,
    patient_ref: str,
) -> None:
    client = make_client(auth_settings)
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    a, b = make_key("integration"), make_key("integration")
    from_a = post(client, body, key, **bearer(a))
    from_b = post(client, body, key, **bearer(b))
    assert from_a.status_code == from_b.status_code == 201
    assert from_a.json()["id"] != from_b.json()["id"]  # B gets its own plan, never A's
    assert post(client, body, key, **bearer(a)).content == from_a.content


def test_an_abandoned_claim_is_taken_over(
    client: TestClient, database: Database, patient_ref: str
) -> None:
    body = json.dumps(example_request(patient_ref=patient_ref)).encode()
    key = str(uuid.uuid4())
    with database.sessions() as session, session.begin():
        session.execute(
            sa.insert(IdempotencyRow).values(
                api_key_id="",
                key=key,
                request_path="/v1/plans",
                request_sha256=sha256_hex(body),
                state="in_flight",
                plan_id=None,
                created_at=datetime.now(UTC) - idempotency.IN_FLIGHT_TIMEOUT + timedelta(seconds=5),
            )
        )
    assert post(client, body, key).status_code == 409  # not abandoned yet
    with database.sessions() as session, session.begin():
        session.execute(
            sa.update(IdempotencyRow)
            .where(IdempotencyRow.key == key)
            .values(created_at=datetime.now(UTC) - idempotency.IN_FLIGHT_TIMEOUT * 2)
        )
    taken = post(client, body, key)
    assert taken.status_code == 201, taken.text
    assert post(client, body, key).content == taken.content


def test_the_plan_the_key_and_the_audit_entry_commit_together(
    client: TestClient, database: Database, patient_ref: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """If the audit entry cannot be appended, neither the plan nor the key is stored."""
    body = json.dumps(example_request(patient_ref=patient_ref))
    key = str(uuid.uuid4())
    real_append = audit.append

    def failing_append(*args: Any, **kwargs: Any) -> int:
        if kwargs.get("action") == "plan.create":
            raise RuntimeError("audit store down")
        return real_append(*args, **kwargs)

    monkeypatch.setattr(audit, "append", failing_append)
    assert post(client, body, key).status_code == 500
    assert plan_count(database, patient_ref) == 0
    with database.engine.connect() as connection:
        rows = connection.execute(sa.select(IdempotencyRow.state).where(IdempotencyRow.key == key))
        assert rows.all() == []  # released, so the retry below may claim it
    monkeypatch.setattr(audit, "append", real_append)
    assert post(client, body, key).status_code == 201
    assert plan_count(database, patient_ref) == 1


@pytest.mark.parametrize("key", ["", "has space", "x" * 256, "naïve"])
def test_a_malformed_key_is_422_naming_the_header(client: TestClient, key: str) -> None:
    response = client.post(
        "/v1/plans",
        content=json.dumps(example_request()).encode(),
        headers={**JSON, idempotency.HEADER: key.encode("utf-8")},  # type: ignore[dict-item]
    )
    assert response.status_code == 422, response.text
    assert response.json()["errors"][0]["parameter"] == idempotency.HEADER


def test_revisions_are_idempotent_too(client: TestClient, patient_ref: str) -> None:
    parent = post(client, json.dumps(example_request(patient_ref=patient_ref)), None).json()
    path = f"/v1/plans/{parent['id']}/revisions"
    body = json.dumps(example_request(patient_ref=patient_ref))
    headers = {**JSON, idempotency.HEADER: str(uuid.uuid4())}
    first = client.post(path, content=body, headers=headers)
    again = client.post(path, content=body, headers=headers)
    assert first.status_code == again.status_code == 201
    assert again.content == first.content and again.json()["revision"] == 2
