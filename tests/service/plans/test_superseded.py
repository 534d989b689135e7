"""A plan that a newer revision replaces says so wherever it is printed.

Plans are never updated, so the supersession is looked up when a plan is read: the parent's
PDF carries "superseded by revision 2 - do not use" on every page (read back with poppler's
pdftotext), its HTML page in the banner and in every printed page's header box, and the
revision itself carries nothing of the kind. The plans are the README's: the right tibia and
its revision after the check-up radiographs.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from service.settings import Settings
from tests.service.plans.test_schedule_render import (
    pdf_pages,
    print_with_chromium,
    tools_or_skip,
)

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
BANNER = "superseded by revision 2 - do not use"


def example(name: str, patient: str) -> dict[str, Any]:
    request: dict[str, Any] = json.loads((EXAMPLES / name).read_text("utf-8"))
    request["patient_ref"] = patient
    request["correction"]["uncertainty_trials"] = 0
    return request


def test_a_superseded_plan_says_so_on_every_page(
    make_client: Callable[..., TestClient], settings: Settings, tmp_path: Path
) -> None:
    tools = tools_or_skip("pdftotext", "pdfinfo")
    client = make_client(settings, real=True)
    patient = f"MRN-S{uuid.uuid4().hex[:8]}"
    parent = client.post("/v1/plans", json=example("plan-right-tibia.json", patient))
    assert parent.status_code == 201, parent.text
    parent_id = parent.json()["id"]
    before = client.get(f"/v1/plans/{parent_id}/schedule.pdf")
    path = tmp_path / "before.pdf"
    path.write_bytes(before.content)
    assert not any(BANNER in " ".join(p.lower().split()) for p in pdf_pages(tools, path))

    child = client.post(
        f"/v1/plans/{parent_id}/revisions", json=example("revision-after-checkup.json", patient)
    )
    assert child.status_code == 201, child.text
    assert child.json()["revision"] == 2
    # the stored parent is unchanged, byte for byte
    assert client.get(f"/v1/plans/{parent_id}").text == parent.text

    path = tmp_path / "parent.pdf"
    path.write_bytes(client.get(f"/v1/plans/{parent_id}/schedule.pdf").content)
    pages = pdf_pages(tools, path)
    assert len(pages) >= 3
    for number, text in enumerate(pages, 1):
        assert BANNER in " ".join(text.lower().split()), f"page {number} does not say it"

    html = client.get(f"/v1/plans/{parent_id}/schedule.html").text
    assert 'class="superseded" role="alert">Superseded by revision 2 - do not use<' in html
    # printed by Chromium, every page's header box says it
    printed = print_with_chromium(tools_or_skip("chromium", "pdftotext", "pdfinfo"), html, tmp_path)
    assert len(printed) >= 3
    for number, text in enumerate(printed, 1):
        assert BANNER in " ".join(text.lower().split()), f"printed page {number} does not say it"

    path = tmp_path / "child.pdf"
    path.write_bytes(client.get(f"/v1/plans/{child.json()['id']}/schedule.pdf").content)
    assert not any("superseded" in p.lower() for p in pdf_pages(tools, path))
    child_html = client.get(f"/v1/plans/{child.json()['id']}/schedule.html").text
    assert "superseded by" not in child_html.lower()
