"""The radiograph pages without a browser: who may open them, the CSRF token every post needs,
an upload and a measurement answered as the API answers them, "Plan from these" storing the
landmarks and filling the planning form with them, and a revision reopening them."""

from __future__ import annotations

import base64
import html
import json
import re
from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient

from service.examples import safe_request
from tests.service.conftest import KeyMaker, bearer
from tests.service.radiographs.test_radiographs_api import measure_body, png_bytes, upload
from tests.web.conftest import csrf_of, signed_in

#: Not the API tests' image size: an upload's audit entry is found by its hash.
IMAGE_SIZE_PX = (600, 400)


def test_the_page_is_for_those_who_plan_in_the_pages(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    auditor = signed_in(page_client(), make_key("auditor"))
    assert auditor.get("/app/radiographs/new").status_code == 403
    clinician = signed_in(page_client(), make_key("clinician"))
    answer = clinician.get("/app/radiographs/new")
    assert answer.status_code == 200
    assert "/app/static/radiographs.js" in answer.text
    assert "connect-src 'self'" in answer.headers["content-security-policy"]


def test_an_upload_and_a_measurement_need_the_pages_token(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    token = csrf_of(client.get("/app/radiographs/new").text)
    image = base64.b64encode(png_bytes()).decode()
    fields = {"view": "ap", "patient_ref": patient_ref, "image_base64": image}
    assert client.post("/app/radiographs/upload", data=fields).status_code == 403
    stored = client.post("/app/radiographs/upload", data={**fields, "csrf_token": token})
    assert stored.status_code == 201, stored.text
    described = stored.json()
    assert described["view"] == "ap" and described["patient_ref"] == patient_ref
    shown = client.get(described["image_url"])
    assert shown.status_code == 200 and shown.headers["content-type"] == "image/png"

    landmarks = json.dumps(measure_body())
    assert client.post("/app/radiographs/measure", data={"landmarks": landmarks}).status_code == 403
    measured = client.post(
        "/app/radiographs/measure", data={"landmarks": landmarks, "csrf_token": token}
    )
    assert measured.status_code == 200, measured.text
    api = client.post("/v1/radiographs/measure", json=measure_body())
    assert api.status_code == 401  # the API needs a key; the pages measure with the session
    assert measured.json()["deformity"]["coronal_angulation"]["type"] == "varus"


def test_a_refused_landmark_answers_the_apis_problem(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    token = csrf_of(client.get("/app/radiographs/new").text)
    body = measure_body()
    body["ap"]["a1_px"] = body["ap"]["ring_centre_px"]  # type: ignore[index]
    body["lateral"]["a1_px"] = body["lateral"]["ring_centre_px"]  # type: ignore[index]
    answer = client.post(
        "/app/radiographs/measure", data={"landmarks": json.dumps(body), "csrf_token": token}
    )
    assert answer.status_code == 422
    assert answer.json()["errors"][0]["pointer"] == "/ap/a1_px"


def _value_of(page: str, name: str) -> str | None:
    match = re.search(rf'name="{re.escape(name)}" value="([^"]*)"', html.unescape(page))
    return None if match is None else match.group(1)


def test_plan_from_these_stores_the_set_and_fills_the_planning_form(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    token = csrf_of(client.get("/app/radiographs/new").text)
    body = measure_body()
    for view in ("ap", "lateral"):
        image = base64.b64encode(png_bytes(*IMAGE_SIZE_PX)).decode()
        fields = {"view": view, "patient_ref": patient_ref, "image_base64": image}
        stored = client.post("/app/radiographs/upload", data={**fields, "csrf_token": token})
        body[view]["radiograph_id"] = stored.json()["id"]  # type: ignore[index]
    landmarks = json.dumps(body)
    measured = client.post(
        "/app/radiographs/measure", data={"landmarks": landmarks, "csrf_token": token}
    ).json()
    answer = client.post(
        "/app/radiographs/plan", data={"landmarks": landmarks, "csrf_token": token}
    )
    assert answer.status_code == 200, answer.text
    page = answer.text
    assert 'action="/app/plans/new"' in page
    assert _value_of(page, "/patient_ref") == patient_ref
    d = measured["deformity"]
    shown = _value_of(page, "/deformity/coronal_angulation/deg")
    assert float(shown or "nan") == d["coronal_angulation"]["deg"]
    b_mm = float(_value_of(page, "/measurements/b_mm") or "nan")
    assert b_mm == pytest.approx(measured["paper_measurements"]["b_mm"], abs=0.005)
    set_id = _value_of(page, "/radiograph_landmarks_id")
    assert set_id is not None
    # the set is stored: the API gives it back, these very landmarks and values
    stored_set = client.get(f"/app/radiographs/new?landmarks={set_id}")
    assert stored_set.status_code == 200
    match = re.search(
        r'<script type="application/json" id="rg-reopen">(.*?)</script>', stored_set.text
    )
    assert match is not None
    reopened = json.loads(match.group(1))
    assert reopened["landmarks"] == body and reopened["patient_ref"] == patient_ref
    assert reopened["radiographs"]["ap"]["id"] == body["ap"]["radiograph_id"]  # type: ignore[index]


def test_a_revision_reopens_the_landmarks_of_its_plan(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    api = page_client()
    integration = bearer(make_key("integration"))
    body = measure_body()
    for view in ("ap", "lateral"):
        stored = upload(api, png_bytes(*IMAGE_SIZE_PX), patient_ref, view=view, **integration)
        body[view]["radiograph_id"] = stored.json()["id"]  # type: ignore[attr-defined,index]
    landmark_set = api.post("/v1/radiographs/landmarks", json=body, headers=integration).json()
    request = safe_request(patient_ref=patient_ref)
    parts = landmark_set["plan_request"]
    request.update({k: v for k, v in parts.items() if k != "measurements"})
    # the landmarks without the distal ring's: its mounting as the example has it
    request["measurements"] = {**request["measurements"], **parts["measurements"]}
    planned = api.post("/v1/plans", json=request, headers=integration)
    assert planned.status_code == 201, planned.text
    plan = planned.json()

    client = signed_in(page_client(), make_key("clinician"))
    # the plan's page links to its landmarks
    plan_page = client.get(f"/app/plans/{plan['id']}").text
    assert f'href="/app/radiographs/new?landmarks={landmark_set["id"]}"' in plan_page
    form = client.get(f"/app/plans/{plan['id']}/revise").text
    assert _value_of(form, "/radiograph_landmarks_id") == landmark_set["id"]
    link = f"/app/radiographs/new?landmarks={landmark_set['id']}&amp;revise={plan['id']}"
    assert link in form
    page = client.get(html.unescape(link))
    assert page.status_code == 200
    assert f'name="revise" value="{plan["id"]}"' in page.text
    token = csrf_of(page.text)
    # a point moved on the reopened landmarks, and planned again: the revision's form
    moved = json.loads(json.dumps(body))
    moved["ap"]["distal_end_px"][0] += 3.0
    answer = client.post(
        "/app/radiographs/plan",
        data={"landmarks": json.dumps(moved), "revise": plan["id"], "csrf_token": token},
    )
    assert answer.status_code == 200, answer.text
    assert f'action="/app/plans/{plan["id"]}/revise"' in answer.text
    new_id = _value_of(answer.text, "/radiograph_landmarks_id")
    assert new_id is not None and new_id != landmark_set["id"]
    # the parent's frame kept; the set it names still holds the landmarks first placed
    assert _value_of(answer.text, "/frame/proximal_ring_sides_mm/0") == "170"
    first = api.get(f"/v1/radiographs/landmarks/{landmark_set['id']}", headers=integration)
    assert first.json()["landmarks"] == body
