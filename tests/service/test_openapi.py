"""OpenAPI documents every route's failures as problem+json and every input with its unit."""

from __future__ import annotations

import re
from typing import Any

from fastapi.testclient import TestClient

from service.problems import PROBLEM_JSON
from service.schemas import Frame, Measurements, PlanRequest


def operations(client: TestClient) -> list[tuple[str, str, dict[str, Any]]]:
    spec = client.get("/openapi.json").json()
    return [
        (path, method, operation)
        for path, item in spec["paths"].items()
        for method, operation in item.items()
    ]


def test_every_route_has_a_summary_a_success_model_and_problem_failures(
    client: TestClient,
) -> None:
    found = operations(client)
    assert {path for path, _, _ in found} >= {
        "/livez",
        "/readyz",
        "/v1/plans",
        "/v1/plans/{plan_id}",
        "/v1/plans/{plan_id}/revisions",
        "/v1/kinematics/forward",
        "/v1/kinematics/inverse",
    }
    for path, method, operation in found:
        where = f"{method.upper()} {path}"
        assert operation.get("summary"), where
        responses = operation["responses"]
        success = [code for code in responses if code.startswith("2")]
        assert len(success) == 1, where
        content = responses[success[0]]["content"]
        if path.endswith((".pdf", ".csv", ".html", ".png")):  # one non-JSON format a route
            assert "application/json" not in content, where
            assert all(c["schema"]["type"] == "string" for c in content.values()), where
        else:
            assert "$ref" in content["application/json"]["schema"], where
        failures = [code for code in responses if code[0] in "45"]
        assert failures, where
        for code in failures:
            content = responses[code]["content"]
            assert list(content) == [PROBLEM_JSON], (where, code)
            assert content[PROBLEM_JSON]["schema"]["$ref"].endswith("/Problem"), (where, code)
        if operation.get("requestBody") or operation.get("parameters"):
            assert "422" in responses, where
        if "{plan_id}" in path:
            assert "404" in responses, where


def test_docs_page_is_served(client: TestClient) -> None:
    response = client.get("/docs")
    assert response.status_code == 200
    assert "swagger" in response.text.lower()


def test_every_input_field_is_described_with_its_unit() -> None:
    for model in (Measurements, Frame):
        for name, field in model.model_fields.items():
            description = field.description or ""
            if name in ("proximal_ring", "distal_ring"):
                # a ring by catalogue name and hole labels: no quantity, so no unit
                assert "catalogue" in description, name
                continue
            unit = re.search(r"_(mm|deg)$", name)
            assert unit, name
            assert f", {unit.group(1)}" in description or f" {unit.group(1)}," in description, (
                name,
                description,
            )
    for name, field in PlanRequest.model_fields.items():
        assert field.description, name


def test_measurement_descriptions_cite_the_paper_symbol_and_equations() -> None:
    for name, field in Measurements.model_fields.items():
        description = field.description or ""
        if name in ("bone_diameter_mm", "bone_end_gap_mm"):  # not in the paper's model
            assert "(not in the paper)" in description, description
            continue
        symbol = name.rsplit("_", 1)[0].replace("_prox", "'")
        symbol = {"beta_L'": "beta'_L", "beta_AP'": "beta'_AP"}.get(symbol, symbol)
        assert description.startswith(symbol + ":"), (name, description)
        assert re.search(r"eqs? \d+", description), (name, description)
