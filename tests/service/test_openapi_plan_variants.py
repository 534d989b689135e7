"""The published plan request is the union of its variants, and says what the service does.

Each variant's required and allowed measurements, read from the served ``/openapi.json``, are
compared with the rule as the measurements module states it (``REQUIRED``, the six fields a
clinical deformity replaces, case 3's ``b_mm`` / ``b_L_mm``), and requests generated from each
variant's schema alone are never refused for a missing, unused or doubly given field.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from service.app import create_app
from service.examples import paper_example_request, safe_request
from service.schemas import Measurements, PlanRequest, plan_request
from service.schemas.measurements import B_ALTERNATIVES, DEFORMITY_FIELDS, OFFSET_FIELDS, REQUIRED
from service.settings import Settings

#: The operations whose body is a plan request.
PLAN_BODIES = (("/v1/plans", "post"), ("/v1/plans/{plan_id}/revisions", "post"))
#: The problem codes of a field given or left out against what the mounting case allows.
PRESENCE_CODES = frozenset(
    {
        "missing",
        "extra_forbidden",
        "missing_for_case",
        "unused_by_case",
        "given_twice",
        "ambiguous_for_case",
    }
)
REF = "#/components/schemas/"


def _document() -> dict[str, Any]:
    """The served OpenAPI document of an app that connects to nothing."""
    app = create_app(Settings(database_url="sqlite:///unused.sqlite3", auth="off"))
    with TestClient(app) as client:
        document: dict[str, Any] = client.get("/openapi.json").json()
    return document


DOCUMENT = _document()


def _resolve(schema: dict[str, Any]) -> dict[str, Any]:
    if "$ref" in schema:
        return _resolve(DOCUMENT["components"]["schemas"][schema["$ref"].removeprefix(REF)])
    return schema


def _variant_refs(schema: dict[str, Any]) -> list[str]:
    """The component names of the models a (nested) ``oneOf`` chooses among."""
    if "$ref" in schema:
        return [schema["$ref"].removeprefix(REF)]
    assert set(schema) <= {"oneOf", "title", "description"}, schema
    return [name for choice in schema["oneOf"] for name in _variant_refs(choice)]


def _body_schema(path: str, method: str) -> dict[str, Any]:
    body = DOCUMENT["paths"][path][method]["requestBody"]
    schema: dict[str, Any] = body["content"]["application/json"]["schema"]
    return schema


def _not_null(schema: dict[str, Any]) -> bool:
    return schema.get("type") != "null"


def _variant_sets(name: str) -> tuple[int, bool, bool, frozenset[str], frozenset[str]]:
    """``(mounting_case, clinical, offsets, required, allowed)`` of a variant, read from its
    schema: the measurements it requires, and those it allows with a value (not only null)."""
    variant = DOCUMENT["components"]["schemas"][name]
    case = variant["properties"]["mounting_case"]["const"]
    deformity = variant["properties"]["deformity"]
    clinical = "deformity" in variant["required"]
    assert clinical == _not_null(deformity), name  # required, or else only absent or null
    offsets = "frame_offsets" in variant["required"]
    assert offsets == _not_null(variant["properties"]["frame_offsets"]), name
    assert clinical or not offsets, name  # the offsets are read in the deformity's anatomy
    measurements = _resolve(variant["properties"]["measurements"])
    assert measurements["additionalProperties"] is False, name
    # Every measurement the service reads is named, so a null one is never refused as unknown.
    assert set(measurements["properties"]) == set(Measurements.model_fields), name
    allowed = {n for n, p in measurements["properties"].items() if _not_null(p)}
    required = frozenset(measurements.get("required", ()))
    return case, clinical, offsets, required, frozenset(allowed)


def _expected_sets() -> set[tuple[int, bool, bool, frozenset[str], frozenset[str]]]:
    """The same, from the rule: ``REQUIRED`` of the case, less the six deformity fields when the
    deformity is clinical; in case 3 one of ``b_mm`` / ``b_L_mm``; with frame offsets (and a
    clinical deformity) neither, nor ``q_x_mm``, ``q_y_mm``; ``bone_diameter_mm`` always
    allowed, ``bone_end_gap_mm`` with the clinical deformity."""
    expected = set()
    for case, names in REQUIRED.items():
        for clinical, offsets in ((False, False), (True, False), (True, True)):
            lengths = B_ALTERNATIVES if case == 3 and not offsets else (None,)
            for b_field in lengths:
                required = set(names) - (set(DEFORMITY_FIELDS) if clinical else set())
                required |= {b_field} if b_field else set()
                required -= set(OFFSET_FIELDS) if offsets else set()
                allowed = required | {"bone_diameter_mm"}
                allowed |= {"bone_end_gap_mm"} if clinical else set()
                expected.add((case, clinical, offsets, frozenset(required), frozenset(allowed)))
    return expected


VARIANTS = _variant_refs(_body_schema(*PLAN_BODIES[0]))


def test_every_plan_request_body_is_the_union_of_the_variants() -> None:
    union = _body_schema(*PLAN_BODIES[0])
    assert len(VARIANTS) == len(set(VARIANTS)) == 11
    naming_a_plan_request = {
        (path, method)
        for path, item in DOCUMENT["paths"].items()
        for method, operation in item.items()
        if "PlanRequest" in json.dumps(operation.get("requestBody", {}))
    }
    assert naming_a_plan_request == set(PLAN_BODIES)
    for path, method in PLAN_BODIES:
        assert _body_schema(path, method) == union, path
    # The wide model is no body's schema (only the request a stored plan echoes).
    assert REF + 'PlanRequest"' not in json.dumps(union)


def test_each_variant_requires_and_allows_what_the_mounting_case_table_says() -> None:
    found = [_variant_sets(name) for name in VARIANTS]
    assert len(found) == len(set(found))  # no variant twice
    assert set(found) == _expected_sets()


def test_the_variants_exclude_each_other() -> None:
    # A schema-valid body matches exactly one variant: by its case, then by whether the
    # deformity is clinical and the ring placed by frame offsets, then (case 3) by which
    # proximal length holds a value.
    keys = []
    for name in VARIANTS:
        case, clinical, offsets, required, _ = _variant_sets(name)
        keys.append((case, clinical, offsets, tuple(sorted(required & set(B_ALTERNATIVES)))))
    assert len(keys) == len(set(keys))


def _single_variant_schema(name: str) -> schemathesis.BaseSchema:
    """The served document with the plan body narrowed to one variant."""
    document = copy.deepcopy(DOCUMENT)
    content = document["paths"]["/v1/plans"]["post"]["requestBody"]["content"]
    content["application/json"]["schema"] = {"$ref": REF + name}
    return schemathesis.openapi.from_dict(document)


def _presence_errors(body: Any) -> list[dict[str, Any]]:
    """The field-presence errors the service answers to ``body`` (none when it is accepted)."""
    try:
        plan_request(body)
    except ValidationError as exc:
        return [e for e in exc.errors() if e["type"] in PRESENCE_CODES]
    return []


@pytest.mark.parametrize("name", VARIANTS)
def test_a_request_generated_from_a_variant_is_never_refused_for_a_field_it_gives(
    name: str,
) -> None:
    operation = _single_variant_schema(name)["/v1/plans"]["POST"]
    accepted: list[str] = []

    @given(case=operation.as_strategy())
    @settings(
        max_examples=40,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )
    def check(case: Any) -> None:
        assert _presence_errors(case.body) == [], case.body
        try:
            accepted.append(type(plan_request(case.body)).__name__)
        except ValidationError:
            pass  # refused for a value (a frame's geometry, a deformity's), not for a field

    check()
    # what was accepted is read as this very variant
    assert accepted and set(accepted) == {name}


def test_a_request_generated_from_the_union_is_accepted_as_its_own_variant() -> None:
    operation = schemathesis.openapi.from_dict(DOCUMENT)["/v1/plans"]["POST"]
    seen: set[str] = set()

    @given(data=st.data())
    @settings(max_examples=80, derandomize=True, database=None, deadline=None)
    def check(data: st.DataObject) -> None:
        body = data.draw(operation.as_strategy()).body
        assert _presence_errors(body) == [], body
        try:
            seen.add(type(plan_request(body)).__name__)
        except ValidationError:
            pass

    check()
    assert seen  # the union's requests are accepted, as their own variant
    assert seen <= set(VARIANTS)


def _case_rows(section: str) -> dict[int, tuple[str, str]]:
    """The rows of the mounting case table: case -> (what it also requires, its variants)."""
    rows = {}
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].isdigit():
            rows[int(cells[0])] = (cells[1], cells[2])
    return rows


def test_the_api_page_tells_what_each_mounting_case_requires() -> None:
    page = (Path(__file__).resolve().parents[2] / "docs" / "api.md").read_text()
    section = page.split("## The plan request", 1)[1].split("\n## ", 1)[0]
    every_case = set.intersection(*(set(names) for names in REQUIRED.values()))
    assert every_case <= set(re.findall(r"`(\w+)`", section.split("| `mounting_case`")[0]))
    rows = _case_rows(section)
    told = {case: set(re.findall(r"`(\w+)`", needs)) for case, (needs, _) in rows.items()}
    expected = {
        case: set(names) - every_case | (set(B_ALTERNATIVES) if case == 3 else set())
        for case, names in REQUIRED.items()
    }
    assert told == expected
    named = set()
    for case, (_, variants) in rows.items():
        for name in re.findall(r"`([.\w]+)`", variants):
            named.add(name.replace("...", f"PlanRequestCase{case}"))
    assert named == set(VARIANTS)


def _refusal(client: TestClient, body: dict[str, Any]) -> list[tuple[str, str, str]]:
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 422, response.text
    return [(e["pointer"], e["code"], e["detail"]) for e in response.json()["errors"]]


def test_refusals_name_the_field_and_never_a_variant(client: TestClient) -> None:
    case1 = paper_example_request(1, patient_ref="MRN-variants")
    empty = _refusal(client, {**case1, "measurements": {}})
    assert [p for p, _, _ in empty] == [f"/measurements/{n}" for n in REQUIRED[1]]
    assert {code for _, code, _ in empty} == {"missing_for_case"}
    assert empty[0][2] == "e_x_mm is required for mounting case 1"

    unused = _refusal(client, {**case1, "measurements": {**case1["measurements"], "h_0_mm": 5.0}})
    assert unused == [
        (
            "/measurements/h_0_mm",
            "unused_by_case",
            "h_0_mm is not used by mounting case 1; remove it",
        )
    ]
    (bad_case,) = _refusal(client, {**case1, "mounting_case": 4})
    assert bad_case[:2] == ("/mounting_case", "literal_error")

    case3 = paper_example_request(3, patient_ref="MRN-variants")
    both = {**case3["measurements"], "b_mm": 50.0, "b_L_mm": 50.0}
    assert [c for _, c, _ in _refusal(client, {**case3, "measurements": both})] == [
        "ambiguous_for_case"
    ]
    clinical = safe_request(patient_ref="MRN-variants")
    twice = {**clinical["measurements"], "e_x_mm": 0.0}
    assert _refusal(client, {**clinical, "measurements": twice})[0][:2] == (
        "/measurements/e_x_mm",
        "given_twice",
    )
    for pointer, _, _ in empty + unused + [bad_case]:
        assert not any(name in pointer for name in VARIANTS), pointer


_JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**6) | st.floats() | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


@given(data=st.data(), example=st.sampled_from([1, 2, 3, 0]))
@settings(max_examples=150, derandomize=True, database=None, deadline=None)
def test_the_variants_refuse_what_the_wide_request_refuses_with_its_errors(
    data: st.DataObject, example: int
) -> None:
    """A request is validated once, as its variant; a refusal is worded by the wide request.

    One value of a valid request (a measurement, a frame's, the correction's, the deformity's)
    is replaced by any JSON value: the variant union and :class:`PlanRequest` must agree on
    acceptance, and a refusal must carry exactly :class:`PlanRequest`'s errors."""
    body = (
        safe_request(patient_ref="MRN-once")
        if example == 0
        else paper_example_request(example, patient_ref="MRN-once")
    )
    section = data.draw(st.sampled_from([k for k, v in body.items() if isinstance(v, dict)]))
    key = data.draw(st.sampled_from(sorted(body[section]) + ["not_a_field"]))
    body[section][key] = data.draw(_JSON_VALUES)
    try:
        wide_errors = None
        PlanRequest.model_validate(body)
    except ValidationError as exc:
        wide_errors = exc.errors(include_url=False, include_context=False)
    try:
        read = plan_request(body)
    except ValidationError as exc:
        assert wide_errors is not None, body  # the union must not refuse what the service reads
        assert exc.errors(include_url=False, include_context=False) == wide_errors
    else:
        assert wide_errors is None, body  # the union must not accept what the service refuses
        assert type(read).__name__ in VARIANTS
