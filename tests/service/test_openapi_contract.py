"""What generated clients rely on: short operation ids, the schedule's media types and its
``?format=``, the 403 problem's ``allowed_roles`` list, and descriptions free of references
to documents outside the API."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest
from fastapi.testclient import TestClient

from tests.service.fakes import example_request

OPERATION_IDS = {
    ("post", "/v1/plans"): "create_plan",
    ("get", "/v1/plans"): "list_plans",
    ("get", "/v1/plans/{plan_id}"): "get_plan",
    ("post", "/v1/plans/{plan_id}/revisions"): "create_revision",
    ("post", "/v1/plans/{plan_id}/checkups"): "create_checkup",
    ("get", "/v1/plans/{plan_id}/checkups"): "list_checkups",
    ("get", "/v1/plans/{plan_id}/schedule"): "get_schedule",
    ("get", "/v1/plans/{plan_id}/schedule.pdf"): "get_schedule_pdf",
    ("get", "/v1/plans/{plan_id}/schedule.csv"): "get_schedule_csv",
    ("get", "/v1/plans/{plan_id}/schedule.html"): "get_schedule_html",
    ("post", "/v1/kinematics/forward"): "forward_kinematics",
    ("post", "/v1/kinematics/inverse"): "inverse_kinematics",
    ("get", "/v1/audit"): "list_audit",
    ("post", "/v1/keys"): "create_key",
    ("get", "/v1/keys"): "list_keys",
    ("post", "/v1/keys/{key_id}/revoke"): "revoke_key",
    ("post", "/v1/keys/{key_id}/rotate"): "rotate_key",
    ("post", "/v1/radiographs"): "create_radiograph",
    ("post", "/v1/radiographs/measure"): "measure_landmarks",
    ("post", "/v1/radiographs/landmarks"): "create_radiograph_landmarks",
    ("get", "/v1/radiographs/landmarks/{set_id}"): "get_radiograph_landmarks",
    ("get", "/v1/radiographs/{radiograph_id}"): "get_radiograph",
    ("get", "/v1/radiographs/{radiograph_id}/image.png"): "get_radiograph_image",
    ("get", "/livez"): "livez",
    ("get", "/readyz"): "readyz",
}


def spec(client: TestClient) -> dict[str, Any]:
    document: dict[str, Any] = client.get("/openapi.json").json()
    return document


def test_every_operation_has_its_short_id(client: TestClient) -> None:
    found = {
        (method, path): operation.get("operationId")
        for path, item in spec(client)["paths"].items()
        for method, operation in item.items()
    }
    assert found == OPERATION_IDS


def test_the_schedule_declares_four_media_types_and_a_format_parameter(
    client: TestClient,
) -> None:
    operation = spec(client)["paths"]["/v1/plans/{plan_id}/schedule"]["get"]
    content = operation["responses"]["200"]["content"]
    assert content["application/json"]["schema"]["$ref"].endswith("/PlanSchedule")
    assert content["text/csv"]["schema"] == {"type": "string"}
    assert content["text/html"]["schema"] == {"type": "string"}
    assert content["application/pdf"]["schema"] == {"type": "string", "format": "binary"}
    (parameter,) = [p for p in operation["parameters"] if p["name"] == "format"]
    assert parameter["in"] == "query" and not parameter.get("required", False)
    schema = json.dumps(parameter["schema"])
    for value in ("json", "csv", "html", "pdf"):
        assert f'"{value}"' in schema


@pytest.mark.parametrize(
    ("fmt", "accept", "media_type"),
    [
        ("json", "application/pdf", "application/json"),
        ("csv", None, "text/csv"),
        ("html", "text/csv", "text/html"),
        ("pdf", "image/png", "application/pdf"),  # format wins, even over an unacceptable Accept
        (None, "text/csv", "text/csv"),
    ],
)
def test_format_wins_over_accept(
    client: TestClient, patient_ref: str, fmt: str | None, accept: str | None, media_type: str
) -> None:
    created = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    assert created.status_code == 201, created.text
    params = {} if fmt is None else {"format": fmt}
    headers = {} if accept is None else {"Accept": accept}
    response = client.get(
        f"/v1/plans/{created.json()['id']}/schedule", params=params, headers=headers
    )
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].split(";")[0] == media_type
    if fmt == "pdf":
        assert response.content.startswith(b"%PDF")


@pytest.mark.parametrize("fmt", ["csv", "html", "pdf"])
def test_each_format_has_its_own_route_with_the_same_content(
    client: TestClient, patient_ref: str, fmt: str
) -> None:
    created = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    assert created.status_code == 201, created.text
    plan_id = created.json()["id"]
    by_query = client.get(f"/v1/plans/{plan_id}/schedule", params={"format": fmt})
    fixed = client.get(f"/v1/plans/{plan_id}/schedule.{fmt}")
    assert fixed.status_code == by_query.status_code == 200, fixed.text
    assert fixed.headers["content-type"] == by_query.headers["content-type"]
    # byte for byte (the PDF's creation date is the plan's)
    assert fixed.content == by_query.content
    # A generator types a response by its first declared media type it knows: the PDF route
    # declares application/octet-stream after application/pdf, so a client gets bytes.
    content = spec(client)["paths"][f"/v1/plans/{{plan_id}}/schedule.{fmt}"]["get"]["responses"][
        "200"
    ]["content"]
    expected = {
        "csv": ["text/csv"],
        "html": ["text/html"],
        "pdf": ["application/pdf", "application/octet-stream"],
    }[fmt]
    assert list(content) == expected


def test_the_pdf_route_answers_octet_stream_when_asked(
    client: TestClient, patient_ref: str
) -> None:
    created = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    response = client.get(
        f"/v1/plans/{created.json()['id']}/schedule.pdf",
        headers={"Accept": "application/octet-stream"},
    )
    assert response.status_code == 200
    assert response.headers["content-type"] == "application/octet-stream"
    assert response.content.startswith(b"%PDF")


def test_an_unknown_format_is_a_422_problem(client: TestClient, patient_ref: str) -> None:
    created = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    response = client.get(f"/v1/plans/{created.json()['id']}/schedule", params={"format": "png"})
    assert response.status_code == 422
    assert response.json()["errors"][0]["parameter"] == "format"


def test_the_problem_schema_lets_values_hold_a_list_of_roles(client: TestClient) -> None:
    values = spec(client)["components"]["schemas"]["Problem"]["properties"]["values"]
    assert {"type": "array", "items": {"type": "string"}} in values["anyOf"][0][
        "additionalProperties"
    ]["anyOf"]


def test_descriptions_name_no_document_outside_the_api(client: TestClient) -> None:
    text = json.dumps(spec(client))
    for pattern in (r"NOTES", r"(?i:\bissue\s*#?\d)", r"(?i:\bitem\s+\d)", r"shared/"):
        assert not re.search(pattern, text), pattern
