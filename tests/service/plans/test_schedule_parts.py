"""The patient's sheet and the clinician's report as PDFs of their own.

``?part=patient`` is the sheet alone (what the nurse hands over: no paper symbols, no
clinician's pages), ``?part=clinician`` the report alone, and without ``part`` the route keeps
its meaning: the sheet, then the report from a new page. Read back with poppler's pdftotext.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from pathlib import Path

from fastapi.testclient import TestClient

from service.settings import Settings
from tests.service.plans.test_schedule_render import pdf_pages, tools_or_skip

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "plan-right-tibia.json"
SHEET = "Your strut adjustment sheet"
REPORT = "Clinician's report"


def test_the_sheet_and_the_report_print_apart(
    make_client: Callable[..., TestClient], settings: Settings, tmp_path: Path
) -> None:
    tools = tools_or_skip("pdftotext", "pdfinfo")
    client = make_client(settings, real=True)
    request = json.loads(EXAMPLE.read_text("utf-8"))
    request["patient_ref"] = f"MRN-P{uuid.uuid4().hex[:8]}"
    request["correction"]["uncertainty_trials"] = 0
    created = client.post("/v1/plans", json=request)
    assert created.status_code == 201, created.text
    plan_id = created.json()["id"]

    def pages(query: str) -> list[str]:
        answer = client.get(f"/v1/plans/{plan_id}/schedule.pdf{query}")
        assert answer.status_code == 200, answer.text
        path = tmp_path / f"p{len(query)}.pdf"
        path.write_bytes(answer.content)
        return pdf_pages(tools, path)

    both, patient, clinician = pages(""), pages("?part=patient"), pages("?part=clinician")
    assert SHEET in both[0] and any(REPORT in text for text in both[1:])
    assert SHEET in patient[0] and not any(REPORT in text for text in patient)
    # the patient's pages are the sheet's pages of the whole document, no more
    assert len(patient) == next(i for i, text in enumerate(both) if REPORT in text)
    assert REPORT in clinician[0] and not any(SHEET in text for text in clinician)
    assert len(patient) + len(clinician) == len(both)
    # the same choice through ?format= and in the HTML page
    answer = client.get(f"/v1/plans/{plan_id}/schedule?format=html&part=patient")
    assert SHEET in answer.text and REPORT not in answer.text
    refused = client.get(f"/v1/plans/{plan_id}/schedule.pdf?part=nurse")
    assert refused.status_code == 422
    assert refused.headers["content-type"].startswith("application/problem+json")
