"""The edges of a request body: media type (415), duplicate keys, numbers, nesting and bytes
(400, each with its code), one limit for ``steps``, and a 405 that names every method."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.body_checks import JSON_MEDIA_TYPES, MAX_NESTING, is_json_media_type
from service.cli import commands as cli
from service.problems import PROBLEM_BASE, PROBLEM_JSON
from service.settings import STEPS_HARD_LIMIT, Settings
from tests.service.fakes import FakePlanner, example_request

EXAMPLE = json.dumps(example_request()).encode()

#: Every operation that takes a JSON body, with a body it accepts (or refuses only as 4xx
#: after validation, never for its media type) and the path to send it to.
JSON_OPERATIONS = [
    "/v1/plans",
    "/v1/plans/7c9e6679-7425-40de-944b-e07fc1f90ae7/revisions",
    "/v1/kinematics/forward",
    "/v1/kinematics/inverse",
    "/v1/keys",
]


def assert_problem(response: Any, status: int, code: str) -> dict[str, Any]:
    assert response.status_code == status, response.text
    assert response.headers["content-type"] == PROBLEM_JSON
    body: dict[str, Any] = response.json()
    assert body["status"] == status
    assert body["code"] == code
    assert body["type"] == PROBLEM_BASE + code
    assert body["title"] and body["detail"]
    assert body["request_id"] == response.headers["x-request-id"]
    return body


def post(client: TestClient, content: bytes, content_type: str | None = "application/json") -> Any:
    headers = {} if content_type is None else {"content-type": content_type}
    return client.post("/v1/plans", content=content, headers=headers)


# --- 415 --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "content_type",
    [
        "text/plain",
        "application/x-www-form-urlencoded",  # curl -d without -H
        "multipart/form-data; boundary=x",
        "application/xml",
        "application/jsonx",
        "json",
        None,
    ],
)
def test_a_body_that_is_not_json_is_415_naming_the_type_needed(
    client: TestClient, fake_planner: FakePlanner, content_type: str | None
) -> None:
    response = post(client, EXAMPLE, content_type)
    body = assert_problem(response, 415, "unsupported_media_type")
    assert "Content-Type: application/json" in body["detail"]
    if content_type:
        assert content_type.split(";")[0] in body["detail"]
    else:
        assert "no Content-Type" in body["detail"]
    assert body["accepted_media_types"] == list(JSON_MEDIA_TYPES)
    assert response.headers["accept-post"] == ", ".join(JSON_MEDIA_TYPES)
    assert body["instance"] == "/v1/plans"
    assert fake_planner.calls == []


@pytest.mark.parametrize("path", JSON_OPERATIONS)
def test_every_operation_with_a_json_body_refuses_a_form(client: TestClient, path: str) -> None:
    response = client.post(
        path, content=b"a=1", headers={"content-type": "application/x-www-form-urlencoded"}
    )
    assert_problem(response, 415, "unsupported_media_type")


@pytest.mark.parametrize(
    "content_type",
    [
        "application/json",
        "application/json; charset=utf-8",
        "Application/JSON; Charset=UTF-8",
        'application/json;charset="utf-8"',
        "application/vnd.gsfixator.plan+json",
        # (application/fhir+json is read as a FHIR Bundle: tests/service/test_fhir_api.py)
        "application/merge-patch+json",
    ],
)
def test_json_media_types_are_accepted(client: TestClient, content_type: str) -> None:
    assert post(client, EXAMPLE, content_type).status_code == 201


def test_a_charset_other_than_utf8_is_415(client: TestClient) -> None:
    body = assert_problem(
        post(client, EXAMPLE, "application/json; charset=iso-8859-1"), 415, "unsupported_media_type"
    )
    assert "charset=iso-8859-1" in body["detail"]


def test_the_accepted_media_types_are_one_constant() -> None:
    assert JSON_MEDIA_TYPES == ("application/json", "application/*+json")
    assert is_json_media_type("application/fhir+json")
    assert not is_json_media_type("application/+json")
    assert not is_json_media_type("text/json")
    assert not is_json_media_type("application/json/x")


def test_an_empty_body_is_the_route_s_422_whatever_its_type(client: TestClient) -> None:
    response = client.post("/v1/plans", content=b"")
    assert response.status_code == 422
    assert response.json()["errors"][0]["code"] == "missing"


def test_a_body_to_a_route_that_takes_none_is_not_checked(client: TestClient) -> None:
    response = client.post(
        "/v1/keys/000000000000/revoke", content=b"x", headers={"content-type": "text/plain"}
    )
    assert response.status_code == 404  # the key, not the media type


def test_an_unknown_path_is_404_not_415(client: TestClient) -> None:
    response = client.post("/v1/nothing", content=b"x", headers={"content-type": "text/plain"})
    assert response.status_code == 404


# --- 400: duplicate keys, numbers, nesting, bytes -----------------------------------------------


def test_a_top_level_key_twice_is_400_naming_the_key_and_its_pointer(
    client: TestClient, fake_planner: FakePlanner
) -> None:
    text = EXAMPLE.decode().replace('"patient_ref": "MRN-0042"', '"patient_ref": "MRN-A"', 1)
    text = text.replace("{", '{"patient_ref": "MRN-B", ', 1)
    assert text.count('"patient_ref"') == 2
    body = assert_problem(post(client, text.encode()), 400, "duplicate_key")
    assert "'patient_ref'" in body["detail"]
    assert body["errors"] == [
        {"pointer": "/patient_ref", "detail": body["detail"], "code": "duplicate_key"}
    ]
    assert fake_planner.calls == []


def test_a_nested_key_twice_is_400_at_its_pointer(client: TestClient) -> None:
    text = EXAMPLE.decode().replace('"b_mm": 120', '"b_mm": 120, "b_mm": 121')
    body = assert_problem(post(client, text.encode()), 400, "duplicate_key")
    assert body["errors"][0]["pointer"] == "/measurements/b_mm"


def test_a_duplicate_inside_an_array_is_found_and_escaped_in_the_pointer(
    client: TestClient,
) -> None:
    text = b'{"a": [0, {"x/y~z": 1, "x/y~z": 2}]}'
    body = assert_problem(post(client, text), 400, "duplicate_key")
    assert body["errors"][0]["pointer"] == "/a/1/x~1y~0z"


def test_the_same_key_in_two_objects_is_no_duplicate(client: TestClient) -> None:
    response = post(client, b'{"a": {"k": 1}, "b": {"k": 2}, "c": [{"k": 3}, {"k": 4}]}')
    assert response.status_code == 422  # validation of the plan request, not a 400
    assert "duplicate_key" not in response.text


def test_an_integer_of_5000_digits_is_400_number_too_large(client: TestClient) -> None:
    text = EXAMPLE.decode().replace('"steps": 10', '"steps": ' + "9" * 5000)
    assert '"steps": 999' in text
    body = assert_problem(post(client, text.encode()), 400, "number_too_large")
    assert "4300 digits" in body["detail"]


@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 5000, 100_000])
def test_very_deep_nesting_is_400_nesting_too_deep(client: TestClient, depth: int) -> None:
    text = '{"patient_ref": ' + "[" * depth + "]" * depth + "}"
    body = assert_problem(post(client, text.encode()), 400, "nesting_too_deep")
    assert str(MAX_NESTING) in body["detail"]


def test_nesting_at_the_limit_passes_to_validation(client: TestClient) -> None:
    depth = MAX_NESTING - 1  # and the top-level object
    text = '{"patient_ref": ' + "[" * depth + "]" * depth + "}"
    response = post(client, text.encode())
    assert response.status_code == 422


@pytest.mark.parametrize(
    ("raw", "offset"),
    [
        (b'{"patient_ref": "\xff"}', 17),
        (b'{"patient_ref": "MRN-\xc3"}', 21),
        ("{}".encode("utf-16"), 0),
    ],
    ids=["invalid-byte", "truncated-sequence", "utf-16"],
)
def test_a_body_that_is_not_utf8_is_400_not_utf8(
    client: TestClient, raw: bytes, offset: int
) -> None:
    body = assert_problem(post(client, raw), 400, "not_utf8")
    assert f"at byte {offset}" in body["detail"]


def test_a_utf8_byte_order_mark_is_ignored(client: TestClient) -> None:
    assert post(client, b"\xef\xbb\xbf" + EXAMPLE).status_code == 201


def test_unparsable_json_keeps_its_code_and_position(client: TestClient) -> None:
    body = assert_problem(post(client, b'{"patient_ref": "MRN-1",'), 400, "invalid_json")
    assert "at character 24" in body["detail"]


@pytest.mark.parametrize(
    "raw",
    [
        b'{"a": 1, "a": 2}',
        b"[" * 2000 + b"]" * 2000,
        b'{"a": ' + b"1" * 5000 + b"}",
        b'{"a": "\xff"}',
        b'{"a": ',
    ],
)
def test_every_400_has_a_code(client: TestClient, raw: bytes) -> None:
    response = post(client, raw)
    assert response.status_code == 400
    assert response.json()["code"] in {
        "duplicate_key",
        "nesting_too_deep",
        "number_too_large",
        "not_utf8",
        "invalid_json",
    }


def test_a_body_over_the_size_limit_is_still_413_first(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_body_bytes=2048))
    response = client.post("/v1/plans", content=b"x" * 4096, headers={"content-type": "text/plain"})
    assert_problem(response, 413, "body_too_large")


# --- the command line answers the same -----------------------------------------------------------


@pytest.mark.parametrize(
    ("raw", "code"),
    [
        (b'{"patient_ref": "a", "patient_ref": "b"}', "duplicate_key"),
        (b'{"a": "\xff"}', "not_utf8"),
        (b"[" * 3000 + b"]" * 3000, "nesting_too_deep"),
        (b'{"a": ' + b"7" * 5000 + b"}", "number_too_large"),
    ],
)
def test_the_cli_refuses_the_same_bodies_with_the_same_problems(
    client: TestClient, tmp_path: Path, raw: bytes, code: str
) -> None:
    status, problem = cli.plan_from_bytes(raw, Settings(database_url="sqlite:////x/y.sqlite3"))
    api = post(client, raw).json()
    assert status == 400 == api["status"]
    assert problem["code"] == code == api["code"]
    assert problem == {k: v for k, v in api.items() if k not in ("instance", "request_id")}


# --- steps: one limit, one code ------------------------------------------------------------------


@pytest.mark.parametrize("steps", [1001, STEPS_HARD_LIMIT, STEPS_HARD_LIMIT + 1, 10**30])
def test_steps_over_the_limit_are_too_many_steps_whatever_the_amount(
    client: TestClient, steps: int
) -> None:
    body = assert_problem(
        post(client, json.dumps(example_request(correction={"steps": steps})).encode()),
        422,
        "too_many_steps",
    )
    assert body["detail"] == f"{steps} steps asked, this service gives at most 1000"
    assert body["errors"] == [
        {"pointer": "/correction/steps", "detail": body["detail"], "code": "too_many_steps"}
    ]
    assert body["values"] == {"steps": steps, "max_steps": 1000}


def test_steps_over_the_ceiling_among_other_errors_keep_their_code(client: TestClient) -> None:
    request = example_request(correction={"steps": STEPS_HARD_LIMIT + 1}, colour="red")
    body = assert_problem(post(client, json.dumps(request).encode()), 422, "validation")
    codes = {error["pointer"]: error["code"] for error in body["errors"]}
    assert codes == {"/correction/steps": "too_many_steps", "/colour": "extra_forbidden"}


def test_the_cli_says_too_many_steps_like_the_api(client: TestClient) -> None:
    raw = json.dumps(example_request(correction={"steps": STEPS_HARD_LIMIT + 1})).encode()
    status, problem = cli.plan_from_bytes(raw, Settings(database_url="sqlite:////x/y.sqlite3"))
    api = post(client, raw).json()
    assert status == 422
    assert problem == {k: v for k, v in api.items() if k not in ("instance", "request_id")}


def test_the_openapi_maximum_of_steps_is_the_service_limit(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_steps=250))
    schema = client.get("/openapi.json").json()["components"]["schemas"]["Correction"]
    integer = [v for v in schema["properties"]["steps"]["anyOf"] if v.get("type") == "integer"]
    assert integer[0]["maximum"] == 250
    body = assert_problem(
        post(client, json.dumps(example_request(correction={"steps": 251})).encode()),
        422,
        "too_many_steps",
    )
    assert body["values"] == {"steps": 251, "max_steps": 250}


# --- 405 -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "path", "allow"),
    [
        ("OPTIONS", "/v1/keys", "GET, POST"),
        ("DELETE", "/v1/keys", "GET, POST"),
        ("DELETE", "/v1/plans", "GET, POST"),
        ("PUT", "/v1/plans/7c9e6679-7425-40de-944b-e07fc1f90ae7", "GET"),
        ("GET", "/v1/kinematics/forward", "POST"),
        ("POST", "/livez", "GET"),
    ],
)
def test_a_405_allows_every_method_of_the_path(
    client: TestClient, method: str, path: str, allow: str
) -> None:
    response = client.request(method, path)
    assert response.status_code == 405
    assert response.headers["allow"] == allow
    body = response.json()
    assert response.headers["content-type"] == PROBLEM_JSON
    assert body["detail"] == f"{method} is not allowed on {path}; it allows {allow}."


def test_openapi_documents_the_415_of_every_operation_with_a_body(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    with_body = [
        (path, method, operation)
        for path, item in spec["paths"].items()
        for method, operation in item.items()
        if "requestBody" in operation
    ]
    assert {path for path, _, _ in with_body} == {
        "/v1/plans",
        "/v1/plans/{plan_id}/revisions",
        "/v1/plans/{plan_id}/checkups",
        "/v1/kinematics/forward",
        "/v1/kinematics/inverse",
        "/v1/keys",
        "/v1/radiographs",
        "/v1/radiographs/measure",
        "/v1/radiographs/landmarks",
    }
    for _, _, operation in with_body:
        content = operation["responses"]["415"]["content"]
        assert content[PROBLEM_JSON]["schema"]["$ref"].endswith("/Problem")
