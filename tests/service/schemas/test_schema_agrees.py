"""The published schema and the service agree where the schema can say it: a check-up's day or
date (one of them), the inverse kinematics request by mounting case, integral floats for
integer fields. Each body is judged twice, by the OpenAPI document's JSON schema (jsonschema-rs)
and by the service's own validation, and the two verdicts must be the same."""

from __future__ import annotations

import copy
from functools import cache
from typing import Any

import jsonschema_rs
import pytest
from pydantic import ValidationError

from service.app import create_app
from service.schemas.checkup import CheckupRequest
from service.schemas.plan_variants import inverse_request, plan_request
from service.settings import Settings
from tests.service.fakes import example_request


@cache
def _openapi() -> dict[str, Any]:
    return dict(create_app(Settings(auth="off")).openapi())


def schema_accepts(schema: dict[str, Any], body: Any) -> bool:
    """Whether ``schema`` (of the OpenAPI document, its references into it) holds ``body``."""
    rooted = {**schema, "components": _openapi()["components"]}
    return bool(jsonschema_rs.validator_for(rooted).is_valid(body))


def component(name: str) -> dict[str, Any]:
    return {"$ref": f"#/components/schemas/{name}"}


def request_body(path: str) -> dict[str, Any]:
    """The JSON schema of ``POST path``'s body."""
    operation = _openapi()["paths"][path]["post"]
    return dict(operation["requestBody"]["content"]["application/json"]["schema"])


def service_accepts(validate: Any, body: Any) -> bool:
    try:
        validate(body)
    except (ValidationError, ValueError):
        return False
    return True


READINGS = [200.0, 201.0, 202.0, 203.0, 204.0, 205.0]
CHECKUPS = [
    {"day": 3, "strut_readings_mm": READINGS},
    {"date": "2027-03-04", "strut_readings_mm": READINGS},
    {"day": 3, "date": "2027-03-04", "strut_readings_mm": READINGS},
    {"strut_readings_mm": READINGS},
    {"day": None, "date": "2027-03-04", "strut_readings_mm": READINGS},
    {"day": 3, "date": None, "strut_readings_mm": READINGS},
    {"day": None, "date": None, "strut_readings_mm": READINGS},
    {"day": 3.0, "strut_readings_mm": READINGS},
    {"day": 3.5, "strut_readings_mm": READINGS},
    {"day": True, "strut_readings_mm": READINGS},
]


@pytest.mark.parametrize("body", CHECKUPS, ids=[str(sorted(b.items())[:2]) for b in CHECKUPS])
def test_a_checkup_day_or_date_is_judged_alike(body: dict[str, Any]) -> None:
    assert schema_accepts(component("CheckupRequest"), body) == service_accepts(
        CheckupRequest.model_validate, body
    )


def test_a_checkup_takes_exactly_one_of_day_and_date() -> None:
    verdicts = [schema_accepts(component("CheckupRequest"), body) for body in CHECKUPS[:7]]
    assert verdicts == [True, True, False, False, True, True, False]


def _inverse(case: int, **measurements: Any) -> dict[str, Any]:
    plan = example_request()
    body = {"frame": plan["frame"], "mounting_case": case, "measurements": plan["measurements"]}
    body["measurements"] = {**body["measurements"], **measurements}
    return body


def _inverse_bodies() -> list[dict[str, Any]]:
    """Bodies the service accepts and refuses: each case with its measurements, case 3 with
    both or one of ``b_mm`` / ``b_L_mm``, a measurement its case needs left out, the case as
    ``1.0`` and as ``true``."""
    case_1 = _inverse(1)
    case_2 = _inverse(2, h_0_mm=200.0)
    no_h0 = copy.deepcopy(case_2)
    del no_h0["measurements"]["h_0_mm"]
    case_3_both = _inverse(3, h_0_mm=200.0, beta_L_prox_deg=1.0, beta_AP_prox_deg=2.0, b_L_mm=1.0)
    case_3_b = copy.deepcopy(case_3_both)
    del case_3_b["measurements"]["b_L_mm"]
    no_opening = copy.deepcopy(case_1)
    del no_opening["measurements"]["e_x_mm"]
    return [
        case_1,
        case_2,
        no_h0,
        case_3_both,
        case_3_b,
        no_opening,
        {**case_1, "mounting_case": 1.0},
        {**case_1, "mounting_case": True},
    ]


INVERSE = _inverse_bodies()


@pytest.mark.parametrize("k", range(len(INVERSE)))
def test_an_inverse_request_is_judged_alike_by_schema_and_service(k: int) -> None:
    body = INVERSE[k]
    assert schema_accepts(request_body("/v1/kinematics/inverse"), body) == service_accepts(
        inverse_request, body
    )


def test_the_inverse_verdicts_are_the_expected_ones() -> None:
    verdicts = [service_accepts(inverse_request, body) for body in INVERSE]
    assert verdicts == [True, True, False, False, True, False, True, False]


def test_the_inverse_request_is_published_as_one_variant_per_mounting_case() -> None:
    names = {n for n in _openapi()["components"]["schemas"] if n.startswith("InverseRequestCase")}
    assert names == {
        "InverseRequestCase1Measured",
        "InverseRequestCase2Measured",
        "InverseRequestCase3MeasuredB",
        "InverseRequestCase3MeasuredBL",
    }


def test_integral_floats_are_integers_to_the_service_as_to_the_schema() -> None:
    body = example_request()
    body["correction"] = {**body.get("correction", {}), "steps": 10.0}
    body["mounting_case"] = float(body["mounting_case"])
    request = plan_request(body)
    assert request.correction.steps == 10 and type(request.correction.steps) is int
    assert request.mounting_case == 1 and type(request.mounting_case) is int
    for bad in ({"steps": 10.5}, {"steps": True}):
        refused = example_request()
        refused["correction"] = {**refused.get("correction", {}), **bad}
        assert not service_accepts(plan_request, refused)
    assert not service_accepts(inverse_request, {**INVERSE[0], "mounting_case": True})


def test_every_bound_is_said_in_json_schema_words() -> None:
    """``minimum`` / ``maximum``, never pydantic's own ``ge`` / ``le`` that a validator wrapped
    around a bounded type would leave in the schema (and no client reads)."""

    def keys(node: Any, path: str) -> list[str]:
        if isinstance(node, dict):
            here = [f"{path}/{k}" for k in node if k in {"ge", "le", "gt", "lt"}]
            if path.endswith("/properties"):  # field names, not keywords
                here = []
            return here + [p for k, v in node.items() for p in keys(v, f"{path}/{k}")]
        if isinstance(node, list):
            return [p for i, v in enumerate(node) for p in keys(v, f"{path}/{i}")]
        return []

    assert keys(_openapi(), "") == []
