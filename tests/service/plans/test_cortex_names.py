"""The cortex points are named as a surgeon names them wherever the plan speaks of them (its
points of interest, its warnings, its refusals), when the request says the limb's side and
where A1 points; a request in the paper's measurements names them by angle from u'.

The expected names are derived by hand from docs/conventions.md: the cortex points lie every
45 deg from u' towards v'; with A1 anterior on a right limb u' is anterior and v' lateral, on
a left limb v' is medial; with A1 lateral on a right limb u' is lateral and v' posterior.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest
from fastapi.testclient import TestClient

from service.examples import safe_request
from service.settings import Settings

_RIGHT_ANTERIOR = (
    "anterior",
    "anterolateral",
    "lateral",
    "posterolateral",
    "posterior",
    "posteromedial",
    "medial",
    "anteromedial",
)
_LEFT_ANTERIOR = (
    "anterior",
    "anteromedial",
    "medial",
    "posteromedial",
    "posterior",
    "posterolateral",
    "lateral",
    "anterolateral",
)
_RIGHT_LATERAL = _RIGHT_ANTERIOR[2:] + _RIGHT_ANTERIOR[:2]


@pytest.fixture
def planner(make_client: Callable[..., TestClient], settings: Settings) -> TestClient:
    return make_client(settings, real=True)


@pytest.mark.parametrize(
    ("side", "a1", "compass"),
    [
        ("right", "anterior", _RIGHT_ANTERIOR),
        ("left", "anterior", _LEFT_ANTERIOR),
        ("right", "lateral", _RIGHT_LATERAL),
    ],
)
def test_a_clinical_plan_names_its_cortex_points_anatomically(
    planner: TestClient, patient_ref: str, side: str, a1: str, compass: tuple[str, ...]
) -> None:
    body = safe_request(patient_ref=patient_ref, uncertainty_trials=0)
    body["deformity"].update(side=side, a1_direction=a1)
    answer = planner.post("/v1/plans", json=body)
    assert answer.status_code == 201, answer.text
    names = [p["name"] for p in answer.json()["points_of_interest"]]
    assert names[1:9] == [f"the {word} cortex" for word in compass]


def test_a_refusal_names_the_cortex_anatomically(planner: TestClient, patient_ref: str) -> None:
    body = safe_request(patient_ref=patient_ref, uncertainty_trials=0, steps=3)
    answer = planner.post("/v1/plans", json=body)
    assert answer.status_code == 422, answer.text
    detail = answer.json()["detail"]
    assert "deg from u'" not in detail
    assert any(f"the {word} cortex" in detail for word in _RIGHT_ANTERIOR) or (
        "the distal fragment end" in detail
    ), detail


def test_a_paper_form_plan_names_its_cortex_points_by_angle(
    planner: TestClient, patient_ref: str
) -> None:
    body = safe_request(patient_ref=patient_ref, paper_terms=True, uncertainty_trials=0)
    answer = planner.post("/v1/plans", json=body)
    assert answer.status_code == 201, answer.text
    names = [p["name"] for p in answer.json()["points_of_interest"]]
    assert names[1:9] == [f"the cortex at {45 * k} deg from u'" for k in range(8)]
