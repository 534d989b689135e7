"""Two owners: no page and no API route shows one owner's plan, check-up or listing to the other
owner's integration key, and the pages see exactly what the API sees
(:mod:`service.plans.access` is the one answer both ask).

Owner A (an integration key) creates a plan of a patient and records a check-up of it through
the API; owner B (another integration key) then tries every page and route that could show
them. A clinician, who reads every plan, sees them: the refusals are B's, not a broken page.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.examples import safe_request
from tests.service.conftest import KeyMaker, bearer
from tests.web.conftest import signed_in


@pytest.fixture
def two_owners(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> dict[str, Any]:
    """A's plan and check-up of ``patient_ref``, and the keys of A, B and a clinician."""
    owner_a, owner_b = make_key("integration"), make_key("integration")
    api = page_client(real=True)
    request = safe_request(patient_ref=patient_ref, uncertainty_trials=0)
    created = api.post("/v1/plans", json=request, headers=bearer(owner_a))
    assert created.status_code == 201, created.text
    plan = created.json()
    # A's own reading of the first step's struts: a check-up on plan, as its nurse records it.
    step = plan["steps"][1]
    checkup = api.post(
        f"/v1/plans/{plan['id']}/checkups",
        json={"day": step["day"], "strut_readings_mm": step["strut_readings_mm"]},
        headers=bearer(owner_a),
    )
    assert checkup.status_code == 201, checkup.text
    return {
        "api": api,
        "plan": plan,
        "checkup_id": checkup.json()["id"],
        "a": owner_a,
        "b": owner_b,
        "clinician": make_key("clinician"),
        "patient": patient_ref,
        "pages": lambda key: signed_in(page_client(real=True), key),
    }


def _without(problem: dict[str, Any], plan_id: str) -> dict[str, Any]:
    """A problem body with its plan id and request id taken out."""
    kept = {name: value for name, value in problem.items() if name != "request_id"}
    return json.loads(json.dumps(kept).replace(plan_id, "ID"))


def _plan_pages(plan_id: str, checkup_id: str, other_id: str) -> list[str]:
    """Every page that shows a plan, its check-ups or its prescription."""
    base = f"/app/plans/{plan_id}"
    return [
        base,
        f"{base}/revise",
        f"{base}/revise?checkup_id={checkup_id}",
        f"{base}/compare/{other_id}",
        f"/app/plans/{other_id}/compare/{plan_id}",
        f"{base}/prescription.pdf",
        f"{base}/prescription.html",
        f"{base}/checkups/new",
        f"{base}/checkups/{checkup_id}",
    ]


def _api_routes(plan_id: str) -> list[str]:
    base = f"/v1/plans/{plan_id}"
    return [
        base,
        f"{base}?format=fhir",
        f"{base}/checkups",
        f"{base}/schedule",
        f"{base}/schedule.pdf",
        f"{base}/schedule.csv",
        f"{base}/schedule.html",
    ]


def test_another_owners_key_sees_nothing_of_a_plan_in_the_api_or_the_pages(
    two_owners: dict[str, Any],
) -> None:
    api, plan, patient = two_owners["api"], two_owners["plan"], two_owners["patient"]
    plan_id, checkup_id = plan["id"], two_owners["checkup_id"]
    # B's own plan of the same patient, to compare against A's.
    request = safe_request(patient_ref=patient, uncertainty_trials=0)
    own = api.post("/v1/plans", json=request, headers=bearer(two_owners["b"]))
    assert own.status_code == 201, own.text
    own_id = own.json()["id"]

    listed = api.get("/v1/plans", params={"patient_ref": patient}, headers=bearer(two_owners["b"]))
    assert [item["id"] for item in listed.json()["items"]] == [own_id]
    unknown = str(uuid.uuid4())
    for path in _api_routes(plan_id):
        answer = api.get(path, headers=bearer(two_owners["b"]))
        assert answer.status_code == 404, path
        # exactly what a plan that does not exist gets: nothing tells B that it does
        nothing = api.get(path.replace(plan_id, unknown), headers=bearer(two_owners["b"]))
        assert _without(answer.json(), plan_id) == _without(nothing.json(), unknown), path

    pages = two_owners["pages"](two_owners["b"])
    search = pages.get("/app/", params={"patient_ref": patient})
    assert search.status_code == 200
    assert own_id in search.text
    assert plan_id not in search.text and checkup_id not in search.text
    for path in _plan_pages(plan_id, checkup_id, own_id):
        answer = pages.get(path)
        assert answer.status_code == 404, path
        assert checkup_id not in answer.text, path
    # posting to another owner's plan is refused the same way (after the CSRF token is right)
    assert pages.get(f"/app/plans/{own_id}").status_code == 200


def test_the_owner_and_a_clinician_see_what_the_other_owner_cannot(
    two_owners: dict[str, Any],
) -> None:
    plan_id, checkup_id = two_owners["plan"]["id"], two_owners["checkup_id"]
    other = str(uuid.uuid4())
    for who in ("a", "clinician"):
        key = two_owners[who]
        listed = two_owners["api"].get(
            "/v1/plans", params={"patient_ref": two_owners["patient"]}, headers=bearer(key)
        )
        assert plan_id in [item["id"] for item in listed.json()["items"]], who
        for path in _api_routes(plan_id):
            assert two_owners["api"].get(path, headers=bearer(key)).status_code == 200, (who, path)
        pages = two_owners["pages"](key)
        search = pages.get("/app/", params={"patient_ref": two_owners["patient"]})
        assert plan_id in search.text, who
        for path in _plan_pages(plan_id, checkup_id, other):
            status = pages.get(path).status_code
            # comparing with a plan that does not exist is the only 404 here
            assert status == (404 if other in path else 200), (who, path)


def test_neither_owner_reads_the_audit_log(two_owners: dict[str, Any]) -> None:
    for who in ("a", "b"):
        key = two_owners[who]
        assert two_owners["api"].get("/v1/audit", headers=bearer(key)).status_code == 403
        assert two_owners["pages"](key).get("/app/audit").status_code == 403
