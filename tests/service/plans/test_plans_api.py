"""POST /v1/plans stores what it returns; GET gives it back identical; listings page newest
first; revisions chain to their parent. Planning is the fake (routes and storage only)."""

from __future__ import annotations

import hashlib
import json
import uuid
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy.orm import Session

from service import __version__
from service.db.engine import Database
from service.db.models import PlanRow
from service.plans.repository import PlanRepository
from service.settings import Settings
from tests.service.fakes import example_request

JSON = {"content-type": "application/json"}


def create(client: TestClient, request: dict[str, Any], path: str = "/v1/plans") -> Any:
    response = client.post(path, content=json.dumps(request), headers=JSON)
    assert response.status_code == 201, response.text
    return response


def test_created_plan_is_returned_with_location_and_storage_facts(
    client: TestClient, patient_ref: str
) -> None:
    before = datetime.now(UTC)
    response = create(client, example_request(patient_ref=patient_ref))
    plan = response.json()
    assert response.headers["content-type"] == "application/json"
    assert response.headers["location"] == f"/v1/plans/{plan['id']}"
    assert uuid.UUID(plan["id"]).version == 4
    created_at = datetime.fromisoformat(plan["created_at"])
    assert created_at.tzinfo is not None and before <= created_at <= datetime.now(UTC)
    assert (plan["parent_id"], plan["revision"]) == (None, 1)
    assert plan["software_version"] == __version__
    assert plan["patient_ref"] == patient_ref
    assert [step["step"] for step in plan["steps"]] == list(range(11))


def test_stored_plan_reads_back_identical(client: TestClient, patient_ref: str) -> None:
    response = create(client, example_request(patient_ref=patient_ref))
    again = client.get(response.headers["location"])
    assert again.status_code == 200
    assert again.headers["content-type"] == "application/json"
    assert again.content == response.content
    assert again.json() == response.json()
    # the awkward floats of the fake survive the database exactly
    assert response.json()["distal_fragment_length_mm"] == 80.0 + 1 / 3
    assert response.json()["final_strut_lengths_mm"][1] == 210.0 + (0.1 + 0.2)


def test_echoed_request_holds_exactly_the_fields_given(
    client: TestClient, patient_ref: str
) -> None:
    request = example_request(patient_ref=patient_ref)
    echoed = create(client, request).json()["request"]
    assert echoed == json.loads(json.dumps(request))  # ints compare equal to their floats
    assert set(echoed["measurements"]) == set(request["measurements"])
    assert set(echoed["frame"]) == {"proximal_ring_sides_mm", "distal_ring_sides_mm"}
    assert "null" not in json.dumps(echoed)


def test_request_is_stored_as_received_with_its_hash(
    client: TestClient, settings: Settings, patient_ref: str
) -> None:
    text = json.dumps(example_request(patient_ref=patient_ref), indent=3) + "\n"
    response = client.post("/v1/plans", content=text.encode(), headers=JSON)
    assert response.status_code == 201
    database = Database.connect(settings.database_url, pool_size=1)
    try:
        with Session(database.engine) as session:
            row = session.get(PlanRow, response.json()["id"])
            assert row is not None
            assert row.request_json == text
            assert row.request_sha256 == hashlib.sha256(text.encode()).hexdigest()
            assert row.plan_json.encode() == response.content
            assert row.created_at == datetime.fromisoformat(response.json()["created_at"])
    finally:
        database.dispose()


def test_listing_is_newest_first_and_pages_without_gaps_or_repeats(
    make_client: Callable[..., TestClient], database_url: str, patient_ref: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_page_size=3))
    ids = [create(client, example_request(patient_ref=patient_ref)).json()["id"] for _ in range(7)]
    create(client, example_request(patient_ref=patient_ref + "-other"))
    seen: list[str] = []
    cursor: str | None = None
    pages = 0
    while True:
        params = {"patient_ref": patient_ref, **({"cursor": cursor} if cursor else {})}
        page = client.get("/v1/plans", params=params).json()
        pages += 1
        assert len(page["items"]) <= 3
        seen.extend(item["id"] for item in page["items"])
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert pages == 3
    assert seen == ids[::-1]
    first = client.get("/v1/plans", params={"patient_ref": patient_ref, "limit": 1}).json()
    assert first["items"][0]["id"] == ids[-1]
    assert set(first["items"][0]) == {
        "id",
        "created_at",
        "parent_id",
        "revision",
        "software_version",
        "patient_ref",
    }


def test_listing_page_size_is_bounded(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_page_size=5))
    response = client.get("/v1/plans", params={"patient_ref": "x", "limit": 6})
    assert response.status_code == 422
    assert response.json()["errors"][0]["parameter"] == "limit"


def test_a_forged_cursor_is_refused(client: TestClient) -> None:
    for cursor in ("not-a-cursor", "WzEsMl0", "W10"):
        response = client.get("/v1/plans", params={"patient_ref": "x", "cursor": cursor})
        assert response.status_code == 422, cursor
        assert response.json()["errors"][0]["parameter"] == "cursor"


def test_revision_chains_to_its_parent_which_is_unchanged(
    client: TestClient, patient_ref: str
) -> None:
    parent = create(client, example_request(patient_ref=patient_ref))
    parent_id = parent.json()["id"]
    child = create(
        client, example_request(patient_ref=patient_ref), f"/v1/plans/{parent_id}/revisions"
    ).json()
    grandchild = create(
        client, example_request(patient_ref=patient_ref), f"/v1/plans/{child['id']}/revisions"
    ).json()
    assert (child["parent_id"], child["revision"]) == (parent_id, 2)
    assert (grandchild["parent_id"], grandchild["revision"]) == (child["id"], 3)
    assert client.get(f"/v1/plans/{parent_id}").content == parent.content
    listing = client.get("/v1/plans", params={"patient_ref": patient_ref}).json()["items"]
    assert [item["revision"] for item in listing] == [3, 2, 1]


def test_revision_of_an_unknown_plan_is_404(client: TestClient) -> None:
    response = client.post(
        f"/v1/plans/{uuid.uuid4()}/revisions",
        content=json.dumps(example_request()),
        headers=JSON,
    )
    assert response.status_code == 404
    assert response.json()["code"] == "plan_not_found"


def test_revision_for_another_patient_is_refused(client: TestClient, patient_ref: str) -> None:
    parent_id = create(client, example_request(patient_ref=patient_ref)).json()["id"]
    response = client.post(
        f"/v1/plans/{parent_id}/revisions",
        content=json.dumps(example_request(patient_ref=patient_ref + "-x")),
        headers=JSON,
    )
    assert response.status_code == 422
    assert response.json()["errors"][0]["pointer"] == "/patient_ref"


def test_the_stored_text_is_the_creation_response(
    client: TestClient, settings: Settings, patient_ref: str
) -> None:
    response = create(client, example_request(patient_ref=patient_ref))
    database = Database.connect(settings.database_url, pool_size=1)
    try:
        with database.sessions() as session:
            stored = PlanRepository(session).get_json(response.json()["id"])
    finally:
        database.dispose()
    assert stored == response.text
