"""Every bad input gets its status and an RFC 9457 problem body naming the field."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from gsfixator_core.errors import (
    CorrectionCrossesSingularityError,
    ImpossibleTriangleError,
    PlanRefusedError,
)
from service.problems import PROBLEM_BASE, PROBLEM_JSON
from service.settings import Settings
from tests.service.fakes import FakePlanner, example_request

JSON = {"content-type": "application/json"}


def assert_problem(response: Any, status: int, code: str | None = None) -> dict[str, Any]:
    """The response is a problem+json of ``status`` (and type ``code``); returns the body."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM_JSON
    body: dict[str, Any] = response.json()
    assert body["status"] == status
    assert body["title"] and body["detail"]
    assert body["type"] == (PROBLEM_BASE + code if code else "about:blank")
    assert body["request_id"] == response.headers["x-request-id"]
    return body


def pointers(body: dict[str, Any]) -> list[str]:
    return [error["pointer"] for error in body["errors"]]


def post_plan(client: TestClient, body: dict[str, Any] | str | bytes) -> Any:
    content = body if isinstance(body, (str, bytes)) else json.dumps(body)
    return client.post("/v1/plans", content=content, headers=JSON)


def test_unparsable_json_is_400_and_says_where(client: TestClient) -> None:
    body = assert_problem(post_plan(client, '{"patient_ref": "MRN-1",'), 400, "invalid_json")
    assert "not valid JSON" in body["detail"]
    assert body["instance"] == "/v1/plans"


def test_unknown_top_level_field_is_named(client: TestClient) -> None:
    body = assert_problem(post_plan(client, example_request(colour="red")), 422, "validation")
    assert body["errors"] == [
        {
            "pointer": "/colour",
            "detail": "Extra inputs are not permitted",
            "code": "extra_forbidden",
        }
    ]


def test_unknown_measurement_is_named(client: TestClient) -> None:
    request = example_request()
    request["measurements"]["b_cm"] = 12
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert pointers(body) == ["/measurements/b_cm"]


@pytest.mark.parametrize(
    ("case", "missing", "extra"),
    [
        (1, "c_L_mm", {}),
        (2, "h_0_mm", {}),
        (3, "beta_L_prox_deg", {"h_0_mm": 200, "beta_AP_prox_deg": 15}),
    ],
)
def test_field_required_by_the_case_is_named(
    client: TestClient, case: int, missing: str, extra: dict[str, float]
) -> None:
    request = example_request(mounting_case=case)
    request["measurements"].update(extra)
    request["measurements"].pop(missing, None)
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert f"/measurements/{missing}" in pointers(body)
    error = body["errors"][pointers(body).index(f"/measurements/{missing}")]
    assert error["code"] == "missing_for_case"
    assert f"mounting case {case}" in error["detail"]


def test_field_a_case_does_not_use_is_refused(client: TestClient) -> None:
    request = example_request()
    request["measurements"]["h_0_mm"] = 200
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert body["errors"] == [
        {
            "pointer": "/measurements/h_0_mm",
            "detail": "h_0_mm is not used by mounting case 1; remove it",
            "code": "unused_by_case",
        }
    ]


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_nan_and_infinity_literals_are_refused_at_their_field(
    client: TestClient, literal: str
) -> None:
    text = json.dumps(example_request()).replace('"b_mm": 120', f'"b_mm": {literal}')
    assert literal in text
    body = assert_problem(post_plan(client, text), 422, "validation")
    assert body["errors"][0]["pointer"] == "/measurements/b_mm"
    assert body["errors"][0]["code"] == "finite_number"


@pytest.mark.parametrize(
    ("path", "value", "code"),
    [
        (("measurements", "b_mm"), -120, "greater_than"),
        (("measurements", "c_L_mm"), 0, "greater_than"),
        (("frame", "distal_ring_sides_mm"), [100, -1, 100], "greater_than"),
        (("measurements", "beta_L_deg"), 90, "less_than"),
        (("measurements", "beta_AP_deg"), -90, "greater_than"),
        (("measurements", "delta_0_deg"), 180.5, "less_than_equal"),
        (("measurements", "b_mm"), "120", "float_type"),
        (("correction", "steps"), 0, "greater_than_equal"),
        (("correction", "steps"), True, "int_type"),
        (("mounting_case", None), 4, "literal_error"),
    ],
)
def test_out_of_range_values_are_named(
    client: TestClient, path: tuple[str, str | None], value: object, code: str
) -> None:
    request = example_request()
    outer, inner = path
    if inner is None:
        request[outer] = value
    else:
        request[outer][inner] = value
    body = assert_problem(post_plan(client, request), 422, "validation")
    pointer = "/" + "/".join(part for part in path if part)
    matching = [e for e in body["errors"] if e["pointer"].startswith(pointer)]
    assert matching, body
    assert matching[0]["code"] == code


def test_a_frame_of_two_forms_is_refused(client: TestClient) -> None:
    request = example_request()
    request["frame"]["proximal_joints_mm"] = [[1, 2, 3]] * 6
    request["frame"]["distal_joints_mm"] = [[1, 2, 3]] * 6
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert pointers(body) == ["/frame/proximal_joints_mm", "/frame/distal_joints_mm"]


def test_a_half_frame_names_the_missing_half(client: TestClient) -> None:
    request = example_request()
    del request["frame"]["distal_ring_sides_mm"]
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert pointers(body) == ["/frame/distal_ring_sides_mm"]


def test_a_joint_of_two_coordinates_is_pointed_at_by_index(client: TestClient) -> None:
    request = example_request()
    joints = [[50.0, 0.0, 0.0]] * 6
    request["frame"] = {"proximal_joints_mm": joints, "distal_joints_mm": [*joints[:5], [1, 2]]}
    body = assert_problem(post_plan(client, request), 422, "validation")
    assert pointers(body) == ["/frame/distal_joints_mm/5"]


def test_a_body_that_is_not_an_object_points_at_the_whole_document(client: TestClient) -> None:
    body = assert_problem(post_plan(client, "[1, 2]"), 422, "validation")
    assert pointers(body) == [""]


def test_more_steps_than_the_settings_allow_is_named(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_steps=20))
    body = assert_problem(
        post_plan(client, example_request(correction={"steps": 21})), 422, "too_many_steps"
    )
    assert pointers(body) == ["/correction/steps"]
    assert body["values"] == {"steps": 21, "max_steps": 20}


def test_body_over_the_limit_is_413_by_content_length(
    make_client: Callable[..., TestClient], database_url: str, fake_planner: FakePlanner
) -> None:
    client = make_client(Settings(database_url=database_url, max_body_bytes=2048))
    request = example_request(patient_ref="P" * 100)
    request["padding"] = "x" * 3000
    body = assert_problem(post_plan(client, request), 413, "body_too_large")
    assert body["values"] == {"max_body_bytes": 2048}
    assert body["instance"] == "/v1/plans"
    assert fake_planner.calls == []


def test_body_over_the_limit_is_413_when_streamed_without_length(
    make_client: Callable[..., TestClient], database_url: str, fake_planner: FakePlanner
) -> None:
    client = make_client(Settings(database_url=database_url, max_body_bytes=2048))

    def chunks() -> Any:
        yield b'{"patient_ref": "'
        for _ in range(10):
            yield b"x" * 500
        yield b'"}'

    response = client.post("/v1/plans", content=chunks(), headers=JSON)
    assert "content-length" not in {k.lower() for k in response.request.headers}
    assert_problem(response, 413, "body_too_large")
    assert fake_planner.calls == []


@pytest.mark.parametrize(("over", "status"), [(0, 201), (1, 413)])
def test_body_limit_is_exact(
    make_client: Callable[..., TestClient], database_url: str, over: int, status: int
) -> None:
    text = json.dumps(example_request()).ljust(1500)  # trailing blanks are valid JSON
    client = make_client(Settings(database_url=database_url, max_body_bytes=len(text) - over))
    assert post_plan(client, text).status_code == status


def test_unknown_plan_is_404(client: TestClient) -> None:
    body = assert_problem(
        client.get("/v1/plans/7c9e6679-7425-40de-944b-e07fc1f90ae7"), 404, "plan_not_found"
    )
    assert "7c9e6679-7425-40de-944b-e07fc1f90ae7" in body["detail"]


def test_unknown_route_is_a_404_problem(client: TestClient) -> None:
    body = assert_problem(client.get("/v2/nothing"), 404)
    assert body["instance"] == "/v2/nothing"


def test_wrong_method_is_a_405_problem_with_allow(client: TestClient) -> None:
    response = client.delete("/v1/plans/7c9e6679-7425-40de-944b-e07fc1f90ae7")
    assert_problem(response, 405)
    assert "GET" in response.headers["allow"]


def test_bad_query_parameter_is_named_as_parameter(client: TestClient) -> None:
    body = assert_problem(client.get("/v1/plans", params={"limit": 5}), 422, "validation")
    assert body["errors"][0]["parameter"] == "patient_ref"
    assert "pointer" not in body["errors"][0]


def test_core_error_becomes_422_typed_by_its_code(
    make_client: Callable[..., TestClient], settings: Settings
) -> None:
    error = ImpossibleTriangleError(
        "side b2 = 250 mm is longer than b1 + b3 = 200 mm",
        field="frame.distal_ring_sides_mm",
        values={"b1_mm": 100.0, "b2_mm": 250.0, "b3_mm": 100.0},
    )
    client = make_client(settings, planner=FakePlanner(error))
    body = assert_problem(post_plan(client, example_request()), 422, "impossible_triangle")
    assert body["title"] == "Impossible triangle"
    assert body["detail"] == error.reason
    assert body["values"] == {"b1_mm": 100.0, "b2_mm": 250.0, "b3_mm": 100.0}
    assert body["errors"] == [
        {
            "pointer": "/frame/distal_ring_sides_mm",
            "detail": error.reason,
            "code": "impossible_triangle",
        }
    ]


@pytest.mark.parametrize(
    ("error", "title"),
    [
        (PlanRefusedError("no safe schedule"), "Plan refused"),
        (
            CorrectionCrossesSingularityError("determinant changes sign", values={"det": -1.0}),
            "Plan refused: correction crosses singularity",
        ),
    ],
)
def test_refused_plan_is_422_titled_refused_and_nothing_is_stored(
    make_client: Callable[..., TestClient],
    settings: Settings,
    patient_ref: str,
    error: PlanRefusedError,
    title: str,
) -> None:
    client = make_client(settings, planner=FakePlanner(error))
    body = assert_problem(
        post_plan(client, example_request(patient_ref=patient_ref)), 422, error.code
    )
    assert body["title"] == title
    assert "errors" not in body  # no single input is to blame
    listing = client.get("/v1/plans", params={"patient_ref": patient_ref}).json()
    assert listing["items"] == []


def test_non_finite_values_of_a_core_error_are_told_as_text(
    make_client: Callable[..., TestClient], settings: Settings
) -> None:
    error = ImpossibleTriangleError("degenerate", values={"area_mm2": float("nan")})
    client = make_client(settings, planner=FakePlanner(error))
    response = post_plan(client, example_request())
    assert "NaN" not in response.text
    assert assert_problem(response, 422, "impossible_triangle")["values"] == {"area_mm2": "nan"}


def test_unexpected_failure_is_500_without_internals(
    make_client: Callable[..., TestClient], settings: Settings, caplog: pytest.LogCaptureFixture
) -> None:
    client = make_client(settings, planner=FakePlanner(RuntimeError("secret /etc/passwd")))
    response = client.post(
        "/v1/plans", content=json.dumps(example_request()), headers={**JSON, "X-Request-ID": "r-1"}
    )
    body = assert_problem(response, 500, "internal_error")
    assert "secret" not in response.text and "RuntimeError" not in response.text
    assert body["request_id"] == response.headers["x-request-id"] != "r-1"
    # the client's id is kept beside the server's in the log
    assert any(
        body["request_id"] in record.getMessage() and "client_request_id=r-1" in record.getMessage()
        for record in caplog.records
    )


def test_planner_output_with_nan_is_500_never_a_nan_or_null(
    make_client: Callable[..., TestClient], settings: Settings
) -> None:
    class NaNPlanner(FakePlanner):
        def plan_document(
            self, request: Any, *, settings: Settings, parent: Any = None
        ) -> dict[str, Any]:
            document = super().plan_document(request, settings=settings, parent=parent)
            document["steps"][3]["fracture_opening_mm"][0] = float("nan")
            return document

    client = make_client(settings, planner=NaNPlanner())
    response = post_plan(client, example_request())
    assert_problem(response, 500, "internal_error")
    assert "NaN" not in response.text and "null" not in response.text


def test_request_id_is_made_by_the_server(client: TestClient) -> None:
    given = client.get("/livez", headers={"X-Request-ID": "abc-123"})
    assert given.headers["x-request-id"] != "abc-123"
    assert len(given.headers["x-request-id"]) == 32
    made = client.get("/livez", headers={"X-Request-ID": "bad id with spaces"})
    assert made.headers["x-request-id"] != "bad id with spaces"
    assert len(made.headers["x-request-id"]) == 32
