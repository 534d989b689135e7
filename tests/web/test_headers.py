"""The headers of patient data and of HTML, on every route they belong to: every answer of the
API and the pages is ``no-store`` and ``nosniff`` (refusals included), and every HTML answer
(pages, printable prescriptions, the docs) forbids being framed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi.testclient import TestClient

from service.examples import safe_request
from tests.service.conftest import KeyMaker, bearer
from tests.web.conftest import signed_in

_API_GETS = (
    "/v1/plans/{plan_id}",
    "/v1/plans/{plan_id}?format=fhir",
    "/v1/plans/{plan_id}/checkups",
    "/v1/plans/{plan_id}/schedule",
    "/v1/plans/{plan_id}/schedule.pdf",
    "/v1/plans/{plan_id}/schedule.csv",
    "/v1/plans/{plan_id}/schedule.html",
    "/v1/plans?patient_ref={patient}",
)
_PAGES = (
    "/app/",
    "/app/?patient_ref={patient}",
    "/app/plans/{plan_id}",
    "/app/plans/{plan_id}/revise",
    "/app/plans/{plan_id}/prescription.html",
    "/app/plans/{plan_id}/prescription.pdf",
    "/app/plans/{plan_id}/checkups/new",
    "/app/plans/new",
)


def _assert_patient_data_headers(answer: Any, what: str) -> None:
    assert answer.headers.get("x-content-type-options") == "nosniff", what
    assert "no-store" in answer.headers.get("cache-control", ""), what
    if answer.headers.get("content-type", "").startswith("text/html"):
        assert answer.headers.get("x-frame-options") == "DENY", what
        assert "frame-ancestors 'none'" in answer.headers["content-security-policy"], what


def test_every_answer_with_patient_data_is_no_store_nosniff_and_unframeable(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    api = page_client(real=True)
    owner = make_key("integration")
    created = api.post(
        "/v1/plans",
        json=safe_request(patient_ref=patient_ref, uncertainty_trials=0),
        headers=bearer(owner),
    )
    assert created.status_code == 201, created.text
    _assert_patient_data_headers(created, "POST /v1/plans")
    plan_id = created.json()["id"]
    clinician = make_key("clinician")
    for path in _API_GETS:
        url = path.format(plan_id=plan_id, patient=patient_ref)
        answer = api.get(url, headers=bearer(clinician))
        assert answer.status_code == 200, (url, answer.text)
        _assert_patient_data_headers(answer, url)
        # and the refusals of the same routes
        _assert_patient_data_headers(api.get(url), f"{url} without a key")
    pages = signed_in(page_client(real=True), clinician)
    for path in _PAGES:
        url = path.format(plan_id=plan_id, patient=patient_ref)
        answer = pages.get(url)
        assert answer.status_code == 200, (url, answer.text[:300])
        _assert_patient_data_headers(answer, url)
    _assert_patient_data_headers(page_client().get(f"/app/plans/{plan_id}"), "401 page")
    for path in ("/v1/keys", "/v1/audit"):
        _assert_patient_data_headers(api.get(path, headers=bearer(make_key("admin"))), path)
    docs = api.get("/docs")
    assert docs.headers["x-frame-options"] == "DENY"
    assert "frame-ancestors 'none'" in docs.headers["content-security-policy"]
