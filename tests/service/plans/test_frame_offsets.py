"""A request that places the proximal ring by its frame offsets plans as the same request in
the paper's b, q_x, q_y; giving both, or offsets without the patient's anatomy, is refused at
the field.

The paper's values each request is compared with are derived by hand (docs/conventions.md,
"Frame offsets"): on a right limb with A1 anterior +x is anterior and +y lateral, and the
offsets place the ring centre from the origin K, the paper the bone from the ring centre.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from service.examples import safe_request
from service.plans.service import plan_content
from service.schemas import PlanContent, plan_request
from service.settings import Settings

TOLERANCE_MM = 1e-9


def _plan(body: dict[str, Any]) -> PlanContent:
    return plan_content(plan_request(body), Settings(), None)


def _in_offsets(body: dict[str, Any], offsets: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(body)
    for name in ("b_mm", "q_x_mm", "q_y_mm"):
        del out["measurements"][name]
    out["frame_offsets"] = offsets
    return out


def _same_plan(a: PlanContent, b: PlanContent) -> None:
    assert len(a.steps) == len(b.steps)
    for x, y in zip(a.steps, b.steps, strict=True):
        np.testing.assert_allclose(
            x.strut_lengths_mm, y.strut_lengths_mm, atol=TOLERANCE_MM, rtol=0
        )
        np.testing.assert_allclose(
            x.distal_ring_center_mm, y.distal_ring_center_mm, atol=TOLERANCE_MM, rtol=0
        )
        np.testing.assert_allclose(
            x.distal_fragment_end_mm, y.distal_fragment_end_mm, atol=TOLERANCE_MM, rtol=0
        )
        assert x.strut_readings_mm == y.strut_readings_mm
    for p, q in zip(a.points_of_interest, b.points_of_interest, strict=True):
        np.testing.assert_allclose(p.position_mm, q.position_mm, atol=TOLERANCE_MM, rtol=0)
    assert a.paper_measurements is not None and b.paper_measurements is not None
    np.testing.assert_allclose(
        list(a.paper_measurements.model_dump().values()),
        list(b.paper_measurements.model_dump().values()),
        atol=TOLERANCE_MM,
        rtol=0,
    )


#: Cases 2 and 3 on these round numbers fail the consistency and pace checks; what is compared
#: is the geometry, so the request gives the steps and overrides them.
OVERRIDES = ("measurement_mismatch", "rate_limit", "bone_contact")

OFFSETS = {
    "ap": {"mm": 5, "type": "medial"},
    "lateral": {"mm": 3, "type": "anterior"},
    "axial": {"mm": 120, "type": "proximal"},
}


@pytest.mark.parametrize("case", [1, 2])
def test_frame_offsets_plan_as_the_paper_measurements_they_mean(case: int) -> None:
    # Right tibia, A1 anterior: ring 5 mm medial of K puts the bone 5 mm lateral (+y) of the
    # ring centre, ring 3 mm anterior puts it 3 mm posterior (-x), ring 120 mm proximal is b.
    paper = safe_request(patient_ref="offsets", uncertainty_trials=0)
    paper["mounting_case"] = case
    if case == 2:
        # The opening is a consistency check only here (OVERRIDES).
        paper["measurements"]["h_0_mm"] = 220
        paper["correction"].update(steps=20, overrides=list(OVERRIDES))
    paper["measurements"].update(b_mm=120, q_x_mm=-3, q_y_mm=5)
    offsets = _in_offsets(paper, OFFSETS)
    got, expected = _plan(offsets), _plan(paper)
    _same_plan(got, expected)
    assert got.paper_mounting is not None
    assert (got.paper_mounting.b_mm, got.paper_mounting.q_x_mm, got.paper_mounting.q_y_mm) == (
        pytest.approx(120, abs=TOLERANCE_MM),
        pytest.approx(-3, abs=TOLERANCE_MM),
        pytest.approx(5, abs=TOLERANCE_MM),
    )
    assert expected.paper_mounting is None
    assert got.request.frame_offsets is not None  # echoed as given


def test_frame_offsets_in_case_3_follow_the_oblique_proximal_fragment() -> None:
    # Proximal fragment 10 deg on the AP view only: its bone frame is Ry(10) (x' = (cos 10,
    # 0, -sin 10), y' = y, z' = (sin 10, 0, cos 10)). Ring 5 mm medial, 3 mm anterior, 120 mm
    # proximal of K: K - G = 5 y' - 3 x' + 120 z', so b cos 10 = 3 sin 10 + 120 cos 10,
    # b = 120 + 3 tan 10, q_x = -3 cos 10 + 120 sin 10 - b sin 10 = -3 / cos 10, q_y = 5.
    t = math.radians(10)
    paper = safe_request(patient_ref="offsets-3", uncertainty_trials=0)
    paper["mounting_case"] = 3
    paper["measurements"].update(
        b_mm=120 + 3 * math.tan(t),
        q_x_mm=-3 / math.cos(t),
        q_y_mm=5,
        h_0_mm=220,
        beta_AP_prox_deg=10,
        beta_L_prox_deg=0,
    )
    paper["correction"].update(steps=20, overrides=list(OVERRIDES))
    _same_plan(_plan(_in_offsets(paper, OFFSETS)), _plan(paper))


def test_a_rotary_offset_turns_the_ring_for_the_deformity_too() -> None:
    # A1 said anterior, the ring turned 90 deg external: A1 points lateral. The same request
    # with A1 lateral and no rotary offset plans identically (deformity, offsets and all).
    turned = _in_offsets(
        safe_request(patient_ref="rotary", uncertainty_trials=0),
        {**OFFSETS, "rotary": {"deg": 90, "type": "external"}},
    )
    lateral = copy.deepcopy(turned)
    del lateral["frame_offsets"]["rotary"]
    lateral["deformity"]["a1_direction"] = "lateral"
    got = _plan(turned)
    _same_plan(got, _plan(lateral))
    assert got.paper_mounting is not None
    assert got.paper_mounting.a1_angle_deg == pytest.approx(90.0)


def _refusal(client: TestClient, body: dict[str, Any]) -> list[tuple[str, str]]:
    response = client.post("/v1/plans", json=body)
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith("application/problem+json")
    return [(e["pointer"], e["code"]) for e in response.json()["errors"]]


@pytest.fixture
def real_client(make_client: Callable[..., TestClient], settings: Settings) -> TestClient:
    return make_client(settings, real=True)


def test_both_forms_are_refused_at_the_measurement(real_client: TestClient) -> None:
    body = _in_offsets(safe_request(patient_ref="both"), OFFSETS)
    body["measurements"]["q_x_mm"] = 0
    assert _refusal(real_client, body) == [("/measurements/q_x_mm", "given_twice")]


def test_offsets_without_the_anatomy_are_refused(real_client: TestClient) -> None:
    body = _in_offsets(safe_request(patient_ref="no-anatomy", paper_terms=True), OFFSETS)
    assert _refusal(real_client, body) == [("/frame_offsets", "needs_deformity")]


def test_a_rotary_offset_adds_to_an_a1_angle() -> None:
    # A1 placed at 10 deg and the ring turned 5 deg internal: A1 at 5 deg.
    body = _in_offsets(
        safe_request(patient_ref="rotary-angle", uncertainty_trials=0),
        {**OFFSETS, "rotary": {"deg": 5, "type": "internal"}},
    )
    del body["deformity"]["a1_direction"]
    body["deformity"]["a1_angle_deg"] = 10
    got = _plan(body)
    assert got.paper_mounting is not None
    assert got.paper_mounting.a1_angle_deg == pytest.approx(5.0)
    same = copy.deepcopy(body)
    del same["frame_offsets"]["rotary"]
    same["deformity"]["a1_angle_deg"] = 5
    _same_plan(got, _plan(same))


def test_a_ring_distal_of_the_osteotomy_is_refused_with_the_numbers(
    real_client: TestClient,
) -> None:
    body = _in_offsets(
        safe_request(patient_ref="distal-ring"), {**OFFSETS, "axial": {"mm": 30, "type": "distal"}}
    )
    response = real_client.post("/v1/plans", json=body)
    assert response.status_code == 422, response.text
    (error,) = response.json()["errors"]
    assert error["pointer"] == "/frame_offsets/axial"
    assert "30.0 mm distal" in error["detail"]
