"""Which plan is current, without a browser: a plan that a newer revision replaces says so
on its page (and its prescription button is no longer the first choice), the patient page
marks the current plan, and any two plans of a patient can be compared, with the inputs
that differ and each plan's calendar in words.

The plans are the README's right tibia and its revision after the check-up radiographs,
created through the API by an integration key (as a hospital system does) and read by a
signed-in clinician.
"""

from __future__ import annotations

import json
import re
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient

from tests.service.conftest import KeyMaker, bearer
from tests.web.conftest import signed_in

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def example(name: str, patient: str) -> dict[str, Any]:
    request: dict[str, Any] = json.loads((EXAMPLES / name).read_text("utf-8"))
    request["patient_ref"] = patient
    request["correction"]["uncertainty_trials"] = 0
    return request


def test_the_current_plan_is_marked_and_any_two_plans_compare(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    owner = make_key("integration")
    api = page_client(real=True)
    patient = f"MRN-C{uuid.uuid4().hex[:8]}"
    first = api.post(
        "/v1/plans", json=example("plan-right-tibia.json", patient), headers=bearer(owner)
    )
    assert first.status_code == 201, first.text
    parent = first.json()
    revised = api.post(
        f"/v1/plans/{parent['id']}/revisions",
        json=example("revision-after-checkup.json", patient),
        headers=bearer(owner),
    )
    assert revised.status_code == 201, revised.text
    child = revised.json()
    # an unrelated first plan of the same patient, made later
    other = api.post(
        "/v1/plans", json=example("plan-right-tibia.json", patient), headers=bearer(owner)
    )
    assert other.status_code == 201
    client = signed_in(page_client(real=True), make_key("clinician"))

    page = client.get(f"/app/plans/{parent['id']}").text
    assert "Superseded by revision 2 - do not use." in page
    assert "Superseded prescription (PDF)" in page
    assert 'class="button primary" href="/app/plans/' not in page  # no first choice left
    assert "superseded by revision 2 - do not use</span>" in page  # the status badge's words
    assert "Superseded by" not in client.get(f"/app/plans/{child['id']}").text

    listing = client.get("/app/", params={"patient_ref": patient}).text
    classes = re.findall(r'<li class="timeline-item([^"]*)">', listing)
    assert len(classes) == 3
    assert sum("superseded" in c for c in classes) == 1
    assert sum("current" in c for c in classes) == 1
    # the current plan is the newest that nothing revises: the unrelated one, made last
    current = listing.split('current">', 1)[1].split("</li>", 1)[0]
    assert f'/app/plans/{other.json()["id"]}"' in current and "current plan" in current
    # the chooser offers every plan, on both sides
    assert listing.count(f'<option value="{parent["id"]}"') == 2

    chosen = client.get(
        "/app/compare",
        params={"first": other.json()["id"], "second": child["id"]},
        follow_redirects=False,
    )
    assert chosen.status_code == 303
    assert chosen.headers["location"] == f"/app/plans/{other.json()['id']}/compare/{child['id']}"
    compared = client.get(chosen.headers["location"]).text
    inputs = compared.split('<table class="inputs">', 1)[1].split("</table>", 1)[0]
    # what the revision's request gives differently (examples/*.json, read by hand)
    for pointer, a, b in (
        ("/mounting_case", "1", "2"),
        ("/measurements/h_0_mm", "not given", "228.5"),
        ("/deformity/coronal_angulation/deg", "10", "3"),
        ("/deformity/coronal_translation/type", "not given", "lateral"),
    ):
        assert re.search(
            rf"<code>{re.escape(pointer)}</code></th><td>{re.escape(a)}</td><td>{re.escape(b)}</td>",
            inputs,
        ), pointer
    assert "/patient_ref" not in inputs
    # the calendar in words: counts and a day difference, never a negative count
    a, b = other.json()["schedule"], child["schedule"]
    fewer = a["adjustments"] - b["adjustments"]
    assert fewer > 0
    assert (
        f"Revision 2 has {b['adjustments']} adjustments, {fewer} fewer than revision 1" in compared
    )
    assert not re.search(r"has -\d", compared)
    refused = client.get("/app/compare", params={"first": child["id"], "second": child["id"]})
    assert refused.status_code == 422 and "Choose two different plans" in refused.text
