"""The radiograph pages without a browser: who may open them, the CSRF token every post needs,
an upload and a measurement answered as the API answers them, and "Plan from these" filling
the planning form."""

from __future__ import annotations

import base64
import html
import json
import re
from collections.abc import Callable

from fastapi.testclient import TestClient

from tests.service.conftest import KeyMaker
from tests.service.radiographs.test_radiographs_api import measure_body, png_bytes
from tests.web.conftest import csrf_of, signed_in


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


def test_plan_from_these_fills_the_planning_form(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    token = csrf_of(client.get("/app/radiographs/new").text)
    request = {
        "patient_ref": patient_ref,
        "deformity": {
            "side": "left",
            "bone": "tibia",
            "a1_angle_deg": 12.5,
            "coronal_angulation": {"deg": 7.25, "type": "valgus"},
        },
        "measurements": {"b_mm": 118.5, "q_x_mm": -3.2, "q_y_mm": 4.1},
        "frame": {"proximal_ring_sides_mm": [1, 2, 3]},  # not something the landmarks give
    }
    answer = client.post(
        "/app/radiographs/plan", data={"request": json.dumps(request), "csrf_token": token}
    )
    assert answer.status_code == 200, answer.text
    page = html.unescape(answer.text)

    def value_of(name: str) -> str | None:
        match = re.search(rf'name="{re.escape(name)}" value="([^"]*)"', page)
        return None if match is None else match.group(1)

    assert value_of("/patient_ref") == patient_ref
    assert value_of("/deformity/a1_angle_deg") == "12.5"
    assert value_of("/deformity/coronal_angulation/deg") == "7.25"
    assert value_of("/measurements/b_mm") == "118.5"
    assert value_of("/measurements/q_x_mm") == "-3.2"
    assert value_of("/frame/proximal_ring_sides_mm/0") in (None, "")
    assert 'action="/app/plans/new"' in answer.text
