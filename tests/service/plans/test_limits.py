"""Every input that could make the service work without bound is bounded, with a clear problem.

Where each limit is tested:

* request body size (``GSFIXATOR_MAX_BODY_BYTES``, 413): ``tests/service/test_problems_http.py``
  (``test_body_over_the_limit_*``, ``test_body_limit_is_exact``) and
  ``tests/service/test_uvicorn.py``;
* page size of ``GET /v1/plans`` (``GSFIXATOR_MAX_PAGE_SIZE``, 422): ``test_plans_api.py``
  (``test_listing_page_size_is_bounded``); of ``GET /v1/audit``:
  ``tests/service/audit/test_audit.py``;
* number of steps (``GSFIXATOR_MAX_STEPS``, 422 ``too_many_steps``):
  ``tests/service/test_problems_http.py``
  (``test_more_steps_than_the_settings_allow_is_named``);
* ``Idempotency-Key`` length (422): ``test_idempotency.py``;
* number of days and the calendar's end: here.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

from service.examples import PAPER_CORRECTION, safe_request
from service.problems import PROBLEM_BASE, PROBLEM_JSON
from service.settings import Settings
from tests.service.fakes import FakePlanner, example_request


def assert_problem(response: Any, code: str, pointer: str) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    assert response.headers["content-type"] == PROBLEM_JSON
    body: dict[str, Any] = response.json()
    assert body["type"] == PROBLEM_BASE + code
    assert [error["pointer"] for error in body["errors"]] == [pointer]
    return body


def test_days_are_bounded_by_max_steps(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    """Without ``steps`` the schedule takes as many days as the rate limit needs: at most
    GSFIXATOR_MAX_STEPS adjustments (so days), else a 422 naming the rate."""
    client = make_client(Settings(database_url=database_url, max_steps=40), real=True)
    # SAFE_REQUEST lengthens by 15 mm: at 0.5 mm/day that alone needs 30 days, and the 10 deg
    # of varus move the cortex further, so more than 40; at 2 mm/day it fits
    request = safe_request(patient_ref="MRN-0042", max_rate_mm_per_day=0.5)
    body = assert_problem(
        client.post("/v1/plans", json=request),
        "rate_limit_exceeded",
        "/correction/max_rate_mm_per_day",
    )
    assert body["values"]["max_days"] == 40
    assert "40 days" in body["detail"]
    fits = safe_request(patient_ref="MRN-0042", max_rate_mm_per_day=2.0)
    planned = client.post("/v1/plans", json=fits)
    assert planned.status_code == 201, planned.text
    assert planned.json()["schedule"]["days"] <= 40


def test_a_start_date_too_near_the_end_of_the_calendar_is_refused(
    client: TestClient, fake_planner: FakePlanner
) -> None:
    request = example_request(correction={"steps": 10, "start_date": "9999-12-01"})
    body = assert_problem(
        client.post("/v1/plans", json=request), "date_out_of_range", "/correction/start_date"
    )
    assert "9999-12-31" in body["detail"]
    assert fake_planner.calls == []  # refused before any computation


def test_the_real_planner_answers_the_last_start_date_without_overflow(
    make_client: Callable[..., TestClient], database_url: str
) -> None:
    client = make_client(Settings(database_url=database_url, max_steps=20), real=True)
    for start, status in (("9999-12-11", 201), ("9999-12-12", 422)):
        correction = {**PAPER_CORRECTION, "steps": 20, "start_date": start}
        request = example_request(correction=correction)
        response = client.post("/v1/plans", json=request)
        assert response.status_code == status, (start, response.text)


class LateParentPlanner(FakePlanner):
    """A fake whose plans end on the last day of the calendar."""

    def plan_document(self, request: Any, *, settings: Settings, parent: Any = None) -> Any:
        document = super().plan_document(request, settings=settings, parent=parent)
        document["schedule"]["start_date"] = "9999-12-20"
        document["schedule"]["end_date"] = "9999-12-31"
        return document


def test_a_revision_starting_after_a_late_parent_is_refused(
    make_client: Callable[..., TestClient], settings: Settings, patient_ref: str
) -> None:
    client = make_client(settings, planner=LateParentPlanner())
    parent = client.post("/v1/plans", json=example_request(patient_ref=patient_ref))
    assert parent.status_code == 201, parent.text
    revision = client.post(
        f"/v1/plans/{parent.json()['id']}/revisions",
        content=json.dumps(example_request(patient_ref=patient_ref)),
        headers={"content-type": "application/json"},
    )
    assert_problem(revision, "date_out_of_range", "/correction/start_date")
