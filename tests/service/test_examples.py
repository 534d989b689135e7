"""The requests of ``service/examples.py`` that the tests build on: the safe request plans
under the default checks, in clinical and in the paper's terms alike; the paper's examples
plan with ``PAPER_CORRECTION``."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient

from service.examples import SAFE_PAPER_DEFORMITY, paper_example_request, safe_request
from service.settings import Settings


@pytest.fixture
def real_client(make_client: Callable[..., TestClient], settings: Settings) -> TestClient:
    return make_client(settings, real=True)


def test_the_safe_request_plans_under_the_defaults(real_client: TestClient) -> None:
    response = real_client.post("/v1/plans", json=safe_request(patient_ref="SAFE-1"))
    assert response.status_code == 201, response.text
    plan = response.json()
    codes = {w["code"] for w in plan["warnings"]}
    assert not {c for c in codes if c.endswith("_overridden")}
    assert "bone_diameter_assumed" not in codes  # the diameter is measured
    # 15 mm of lengthening alone takes 15 days at 1 mm/day; the varus moves the cortex more
    # and the whole graduations lengthen it, but well within a clinical few weeks
    assert 15 <= plan["schedule"]["days"] <= 60
    assert plan["schedule"]["start_date"] == "2026-01-05"


def test_the_safe_request_in_the_paper_terms_is_the_same_plan(real_client: TestClient) -> None:
    # The paper's model in clinical terms: the ends 15 mm overlapping at mounting (a
    # shortened fracture, not an osteotomy's touching ends) and turning about the centre.
    body = safe_request(patient_ref="SAFE-2")
    body["measurements"]["bone_end_gap_mm"] = -15
    body["deformity"]["hinge"] = "centre"
    clinical = real_client.post("/v1/plans", json=body)
    paper = real_client.post("/v1/plans", json=safe_request(patient_ref="SAFE-2", paper_terms=True))
    assert clinical.status_code == paper.status_code == 201, (clinical.text, paper.text)
    echoed = clinical.json()["paper_measurements"]
    for name, value in SAFE_PAPER_DEFORMITY.items():
        assert echoed[name] == pytest.approx(value, abs=1e-9), name
    a, b = clinical.json(), paper.json()
    assert len(a["steps"]) == len(b["steps"])
    for x, y in zip(a["steps"], b["steps"], strict=True):
        assert x["strut_lengths_mm"] == pytest.approx(y["strut_lengths_mm"], abs=1e-9)
        assert x["strut_readings_mm"] == y["strut_readings_mm"]


@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_paper_examples_plan_with_the_paper_correction(
    real_client: TestClient, number: int
) -> None:
    body = paper_example_request(number, patient_ref=f"PAPER-C{number}")
    response = real_client.post("/v1/plans", json=body)
    assert response.status_code == 201, response.text
    codes = {w["code"] for w in response.json()["warnings"]}
    assert "rate_limit_overridden" in codes
