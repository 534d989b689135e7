"""Landmark sets through the API: the landmarks placed on a stored AP and lateral radiograph,
stored insert-only with what they gave, read back, and named by a plan and its revision.

The landmarks are those of tests/core/test_landmarks.py's drawn limb; the values a set holds
are compared with what ``POST /v1/radiographs/measure`` answers for the same landmarks.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient
from sqlalchemy.exc import DBAPIError

from service.auth.canonical import sha256_hex
from service.db.engine import Database
from service.examples import safe_request
from service.settings import Settings
from tests.core.test_landmarks import clinical_limb, with_distal_ring
from tests.service.conftest import KeyMaker, bearer
from tests.service.radiographs.test_radiographs_api import measure_body, png_bytes, upload

#: Not the other radiograph tests' image size: an upload's audit entry is found by its hash.
IMAGE_SIZE_PX = (600, 400)


@pytest.fixture
def database(database_url: str) -> Iterator[Database]:
    db = Database.connect(database_url, pool_size=2)
    yield db
    db.dispose()


def placed(
    client: TestClient, patient_ref: str, *, lateral_patient: str | None = None, **headers: str
) -> dict[str, Any]:
    """A landmarks body whose views name two radiographs stored for ``patient_ref``."""
    body: dict[str, Any] = copy.deepcopy(
        measure_body(with_distal_ring(clinical_limb(20.0, 120.0), 90.0, 4.0, 20.0))
    )
    for view, patient in (("ap", patient_ref), ("lateral", lateral_patient or patient_ref)):
        stored = upload(client, png_bytes(*IMAGE_SIZE_PX), patient, view=view, **headers)
        assert stored.status_code == 201, stored.text  # type: ignore[attr-defined]
        body[view]["radiograph_id"] = stored.json()["id"]  # type: ignore[attr-defined]
    return body


def test_a_landmark_set_is_stored_with_what_it_gave_and_read_back(
    client: TestClient, patient_ref: str
) -> None:
    body = placed(client, patient_ref)
    answer = client.post("/v1/radiographs/landmarks", json=body)
    assert answer.status_code == 201, answer.text
    stored = answer.json()
    assert answer.headers["Location"] == f"/v1/radiographs/landmarks/{stored['id']}"
    assert stored["patient_ref"] == patient_ref
    # every point and calibration as posted, both radiographs named
    assert stored["landmarks"] == body
    measured = client.post("/v1/radiographs/measure", json=body).json()
    assert stored["measured"] == measured
    parts = stored["plan_request"]
    assert parts["radiograph_landmarks_id"] == stored["id"]
    assert parts["patient_ref"] == patient_ref and parts["mounting_case"] == 1
    assert parts["deformity"] == measured["deformity"]
    paper = measured["paper_measurements"]
    for name in ("b_mm", "q_x_mm", "q_y_mm", "c_L_mm", "r_x_mm", "r_y_mm", "delta_0_deg"):
        assert parts["measurements"][name] == pytest.approx(paper[name], abs=0.005)
    assert parts["measurements"]["bone_end_gap_mm"] == measured["bone_end_gap_mm"]

    again = client.get(f"/v1/radiographs/landmarks/{stored['id']}")
    assert again.status_code == 200 and again.json() == stored
    missing = client.get("/v1/radiographs/landmarks/00000000-0000-4000-8000-000000000000")
    assert missing.status_code == 404
    assert missing.json()["code"] == "radiograph_landmarks_not_found"


def test_a_set_names_both_radiographs_of_their_views_and_of_one_patient(
    client: TestClient, patient_ref: str
) -> None:
    body = placed(client, patient_ref)
    without = copy.deepcopy(body)
    del without["ap"]["radiograph_id"]
    answer = client.post("/v1/radiographs/landmarks", json=without)
    assert answer.status_code == 422
    assert answer.json()["errors"][0]["pointer"] == "/ap/radiograph_id"
    swapped = copy.deepcopy(body)
    swapped["ap"]["radiograph_id"] = body["lateral"]["radiograph_id"]
    answer = client.post("/v1/radiographs/landmarks", json=swapped)
    assert answer.status_code == 422 and answer.json()["code"] == "wrong_view"
    mixed = placed(client, patient_ref, lateral_patient=patient_ref + "-other")
    answer = client.post("/v1/radiographs/landmarks", json=mixed)
    assert answer.status_code == 422 and answer.json()["code"] == "patient_mismatch"
    assert answer.json()["errors"][0]["pointer"] == "/lateral/radiograph_id"


def test_landmark_sets_are_insert_only_and_audited(
    client: TestClient, patient_ref: str, database: Database
) -> None:
    answer = client.post("/v1/radiographs/landmarks", json=placed(client, patient_ref))
    stored = answer.json()
    with database.sessions() as session:
        entry = session.execute(
            sa.text("SELECT action, status FROM audit_log WHERE document_sha256 = :sha"),
            {"sha": sha256_hex(answer.text)},
        ).one()
    assert tuple(entry) == ("radiograph_landmarks.create", 201)
    for statement in (
        "UPDATE radiograph_landmarks SET patient_ref = 'x' WHERE id = :id",
        "DELETE FROM radiograph_landmarks WHERE id = :id",
    ):
        with pytest.raises(DBAPIError, match="insert-only"), database.engine.begin() as c:
            c.execute(sa.text(statement), {"id": stored["id"]})


def test_a_plan_and_its_revision_name_the_set(
    make_client: Callable[..., TestClient], settings: Settings, patient_ref: str
) -> None:
    client = make_client(settings, real=True)
    stored = client.post("/v1/radiographs/landmarks", json=placed(client, patient_ref)).json()
    request = safe_request(patient_ref=patient_ref, uncertainty_trials=0)
    parts = stored["plan_request"]
    request.update({k: v for k, v in parts.items() if k != "measurements"})
    request["measurements"] = {**parts["measurements"], "bone_diameter_mm": 30}
    planned = client.post("/v1/plans", json=request)
    assert planned.status_code == 201, planned.text
    plan = planned.json()
    assert plan["request"]["radiograph_landmarks_id"] == stored["id"]
    assert client.get(f"/v1/plans/{plan['id']}").json()["request"] == plan["request"]
    # A revision naming the set (planned by the stand-in: the drawn limb is not what the
    # parent's struts hold at its end, which the real planning refuses)
    fake = make_client(settings)
    revised = fake.post(f"/v1/plans/{plan['id']}/revisions", json=request)
    assert revised.status_code == 201, revised.text
    assert revised.json()["request"]["radiograph_landmarks_id"] == stored["id"]

    unknown = {**request, "radiograph_landmarks_id": "00000000-0000-4000-8000-000000000000"}
    answer = client.post("/v1/plans", json=unknown)
    assert answer.status_code == 422, answer.text
    assert answer.json()["code"] == "radiograph_landmarks_not_found"
    assert answer.json()["errors"][0]["pointer"] == "/radiograph_landmarks_id"
    other = {**request, "patient_ref": patient_ref + "-other"}
    answer = client.post("/v1/plans", json=other)
    assert answer.status_code == 422 and answer.json()["code"] == "patient_mismatch"


def test_another_owners_set_is_not_there(
    make_client: Callable[..., TestClient],
    auth_settings: Settings,
    make_key: KeyMaker,
    patient_ref: str,
) -> None:
    client = make_client(auth_settings)
    mine, other, clinician = (
        make_key("integration"),
        make_key("integration"),
        make_key("clinician"),
    )
    body = placed(client, patient_ref, **bearer(mine))
    # the other owner cannot see the radiographs, so cannot store landmarks on them
    refused = client.post("/v1/radiographs/landmarks", json=body, headers=bearer(other))
    assert refused.status_code == 404
    stored = client.post("/v1/radiographs/landmarks", json=body, headers=bearer(mine))
    assert stored.status_code == 201, stored.text
    path = f"/v1/radiographs/landmarks/{stored.json()['id']}"
    assert client.get(path, headers=bearer(mine)).status_code == 200
    assert client.get(path, headers=bearer(clinician)).status_code == 200
    assert client.get(path, headers=bearer(other)).status_code == 404
    assert client.get(path).status_code == 401
    request = safe_request(patient_ref=patient_ref)
    request["radiograph_landmarks_id"] = stored.json()["id"]
    answer = client.post("/v1/plans", json=request, headers=bearer(other))
    assert answer.status_code == 422, answer.text
    assert answer.json()["code"] == "radiograph_landmarks_not_found"
