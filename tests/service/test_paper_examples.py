"""The paper's three examples posted as JSON return the paper's strut lengths (real planner).

Expected numbers: the paper's Section 4 as transcribed in tests/core/data/paper_tables.json
("text_results"), cm there and mm here (x 10), with the corrections of docs/paper-readings.md
("Printed numbers that are wrong", misprint 3: Example 1 L5 is 20.90, not 20.89). From the
printed inputs every cell reproduces within 0.014 cm ("The examples' round poses"), so 0.15 mm
here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.examples import PAPER_CORRECTION, PAPER_EXAMPLES, PAPER_FRAME, paper_example_request
from service.problems import PROBLEM_BASE
from service.settings import Settings

TOLERANCE_MM = 0.15
#: How far the bone ends may come closer on the way than at its ends (docs: bone_contact).
BONE_CONTACT_MM = 3.0

# The paper's 10 steps; on its 100 mm rings they plan only with the surgeon's overrides (below).
_COMMON: dict[str, Any] = {"frame": PAPER_FRAME, "correction": PAPER_CORRECTION}


def _body(number: int) -> dict[str, Any]:
    case, measurements = PAPER_EXAMPLES[number]
    return {"mounting_case": case, "measurements": dict(measurements)}


#: The paper's examples with its printed strut lengths at mounting and after correction (mm).
EXAMPLES: dict[str, tuple[dict[str, Any], list[float], list[float]]] = {
    "example1": (
        _body(1),
        [188.6, 188.2, 225.0, 225.8, 209.0, 210.9],
        [208.0, 207.6, 208.9, 208.0, 207.6, 208.9],
    ),
    "example2": (_body(2), [208.2] * 6, [211.0, 216.3, 175.8, 183.2, 219.1, 228.9]),
    "example3": (_body(3), [208.2] * 6, [196.2, 231.5, 191.4, 182.5, 217.8, 215.5]),
}


@pytest.fixture
def real_client(make_client: Callable[..., TestClient], settings: Settings) -> TestClient:
    return make_client(settings, real=True)


def close(actual: list[float], expected: list[float]) -> bool:
    return len(actual) == len(expected) and all(
        abs(a - e) <= TOLERANCE_MM for a, e in zip(actual, expected, strict=True)
    )


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_paper_example_gives_the_paper_strut_lengths(real_client: TestClient, name: str) -> None:
    body, initial, final = EXAMPLES[name]
    response = real_client.post(
        "/v1/plans", json={"patient_ref": f"PAPER-{name}", **_COMMON, **body}
    )
    assert response.status_code == 201, response.text
    plan = response.json()
    assert close(plan["initial_strut_lengths_mm"], initial), plan["initial_strut_lengths_mm"]
    assert close(plan["final_strut_lengths_mm"], final), plan["final_strut_lengths_mm"]
    steps = plan["steps"]
    assert [s["step"] for s in steps] == list(range(11))
    assert steps[0]["strut_lengths_mm"] == pytest.approx(plan["initial_strut_lengths_mm"])
    assert steps[-1]["strut_lengths_mm"] == pytest.approx(plan["final_strut_lengths_mm"])
    # docs/paper-readings.md, reading 12: the fracture opening closes at step n in every case
    assert max(abs(x) for x in steps[-1]["fracture_opening_mm"]) < TOLERANCE_MM
    assert real_client.get(response.headers["location"]).content == response.content


def test_example1_opening_at_mounting_is_the_measured_translation(real_client: TestClient) -> None:
    body, _, _ = EXAMPLES["example1"]
    plan = real_client.post("/v1/plans", json={"patient_ref": "PAPER-e1", **_COMMON, **body}).json()
    # docs/paper-readings.md, reading 12: KG1'_0 equals (e_x, e_y, e_z) in case 1
    assert close(plan["steps"][0]["fracture_opening_mm"], [-25.9, -17.0, 2.1])


def test_inverse_then_forward_returns_the_mounting_pose(real_client: TestClient) -> None:
    body, initial, _ = EXAMPLES["example1"]
    inverse = real_client.post("/v1/kinematics/inverse", json={"frame": _COMMON["frame"], **body})
    assert inverse.status_code == 200, inverse.text
    mounting = inverse.json()["initial"]
    assert close(mounting["strut_lengths_mm"], initial)
    # docs/paper-readings.md, reading 3: Example 1 mounts the ring at G1 = (-0.2, -0.2, 20) cm,
    # rot(10, 20, 60) deg
    assert close(mounting["distal_ring_center_mm"], [-2.0, -2.0, 200.0])
    forward = real_client.post(
        "/v1/kinematics/forward",
        json={
            "frame": _COMMON["frame"],
            "strut_lengths_mm": mounting["strut_lengths_mm"],
            "initial_guess": {  # near the mounting pose, not on it
                "distal_ring_center_mm": [x + 1.0 for x in mounting["distal_ring_center_mm"]],
                "rotation_deg": [a + 2.0 for a in mounting["rotation_deg"]],
            },
            "all_assembly_modes": True,
        },
    )
    assert forward.status_code == 200, forward.text
    pose = forward.json()["pose"]
    assert pose["distal_ring_center_mm"] == pytest.approx(
        mounting["distal_ring_center_mm"], abs=1e-6
    )
    assert pose["rotation_deg"] == pytest.approx(mounting["rotation_deg"], abs=1e-6)
    # docs/paper-readings.md, misprint 8: Example 1 has 8 real assembly modes
    assert len(forward.json()["assembly_modes"]) == 8


def refusal(response: Any, code: str) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    body: dict[str, Any] = response.json()
    assert body["type"] == PROBLEM_BASE + code, body
    return body


@pytest.mark.parametrize("number", [1, 2, 3])
def test_the_paper_examples_in_ten_steps_are_refused_for_their_speed(
    real_client: TestClient, number: int
) -> None:
    """Safe by default: the paper's 10 steps move a point faster than 1 mm/day, which refuses
    the plan even though the steps were given."""
    body = paper_example_request(number, patient_ref=f"PAPER-{number}", correction={"steps": 10})
    problem = refusal(real_client.post("/v1/plans", json=body), "rate_limit_exceeded")
    assert [e["pointer"] for e in problem["errors"]] == ["/correction/steps"]
    assert problem["values"]["limit_mm_per_day"] == 1.0
    assert problem["values"]["speed_mm_per_day"] > 1.0


def test_example1_at_the_chosen_pace_is_refused_for_its_bone_ends(real_client: TestClient) -> None:
    """Without steps the service finds a pace the printed readings keep (docs/pace.md); the
    paper's path then still presses a 30 mm bone's ends into each other on the way."""
    body = paper_example_request(1, patient_ref="PAPER-pace", correction={})
    problem = refusal(real_client.post("/v1/plans", json=body), "bone_contact")
    assert problem["values"]["worse_than_ends_mm"] > BONE_CONTACT_MM


def test_example1_plans_only_when_the_surgeon_overrides_the_rate_and_the_bone_contact(
    real_client: TestClient,
) -> None:
    def post(overrides: list[str]) -> Any:
        correction = {"steps": 10, "overrides": overrides}
        body = paper_example_request(1, patient_ref="PAPER-override", correction=correction)
        return real_client.post("/v1/plans", json=body)

    rate = refusal(post([]), "rate_limit_exceeded")
    # with the speed overridden, the 10 steps still press the bone ends into each other
    contact = refusal(post(["rate_limit"]), "bone_contact")
    assert contact["values"]["worse_than_ends_mm"] > BONE_CONTACT_MM
    planned = post(["rate_limit", "bone_contact"])
    assert planned.status_code == 201, planned.text
    warnings = {w["code"]: w for w in planned.json()["warnings"]}
    # the plan carries the breach of the refusal it overrides, in its words and figures, and
    # bounds what keeping the pace takes by the points' straight lines
    overridden = warnings["rate_limit_overridden"]
    breach = rate["detail"].split(" (on the readings as printed)")[0]
    assert overridden["message"].startswith(breach + " (on the readings as printed); keeping")
    refused = {k: v for k, v in rate["values"].items() if k != "fewest_days"}
    assert {k: v for k, v in overridden["values"].items() if k != "least_days"} == refused
    assert overridden["values"]["least_days"] <= rate["values"].get("fewest_days", math.inf)
    assert "bone_contact_overridden" in warnings
    assert "faster_than_rate_limit" not in warnings  # the old warning is gone
    assert planned.json()["request"]["correction"]["overrides"] == ["rate_limit", "bone_contact"]
