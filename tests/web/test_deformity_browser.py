"""The deformity in the surgeon's words, in a real headless Chromium (the system's, driven by
Playwright): a clinician signs in, types the examples' right tibia into the new-plan form in
clinical terms (the form's default), creates the plan and reads how sure it is on its page.

The stored plan keeps the deformity as typed, and the paper's six measurements it became are
the ones the API computes for the same request posted to ``POST /v1/plans``; the page's
uncertainty figures are the stored plan's, rounded as the page rounds them.
"""

from __future__ import annotations

import copy
import json
import re
import uuid
from pathlib import Path
from typing import Any

import pytest

from service.schemas import Plan
from service.web import forms
from tests.service.conftest import KeyMaker, bearer
from tests.web.live import LiveServer, fill_plan_form, sign_in
from tests.web.test_pages_browser import plan_of

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "plan-right-tibia.json"


def tibia(patient: str) -> dict[str, Any]:
    """The examples' right tibia (A1 anterior, varus, procurvatum, short) for ``patient``."""
    request = json.loads(EXAMPLE.read_text("utf-8"))
    request["patient_ref"] = patient
    return request


def type_deformity(page: Any, deformity: dict[str, Any]) -> None:
    """Choose "in clinical terms" and type ``deformity`` into its fields by their labels, as a
    person reads them."""
    page.get_by_label(forms.DEFORMITY_KINDS["clinical"]).check()
    page.get_by_label("Side", exact=True).select_option(deformity["side"])
    page.get_by_label("Bone", exact=True).select_option(deformity["bone"])
    page.get_by_label("Where joint A1 points").select_option(deformity["a1_direction"])
    for part, types in (
        ("coronal_angulation", "Varus or valgus"),
        ("sagittal_angulation", "Procurvatum or recurvatum"),
        ("axial_translation", "Short or long"),
    ):
        given = deformity[part]
        size = given.get("deg", given.get("mm"))
        page.get_by_label(part.replace("_", " ").capitalize()).fill(str(size))
        page.get_by_label(types).select_option(given["type"])


def test_plan_in_clinical_terms_and_read_how_sure_it_is(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    patient = f"MRN-D{uuid.uuid4().hex[:8]}"
    request = tibia(patient)
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    # a new plan is given in clinical terms: the paper's six are hidden (and not sent)
    clinical = page.get_by_label(forms.DEFORMITY_KINDS["clinical"])
    paper = page.get_by_label(forms.DEFORMITY_KINDS["paper"])
    assert clinical.is_checked()
    beta_l = page.locator("#f-measurements-beta_L_deg")
    side = page.get_by_label("Side", exact=True)
    assert side.is_visible() and not beta_l.is_visible() and beta_l.is_disabled()
    # the keyboard moves the choice, and the fields shown follow it
    clinical.focus()
    page.keyboard.press("ArrowDown")
    assert paper.is_checked() and beta_l.is_visible() and not side.is_visible()
    page.keyboard.press("ArrowUp")
    assert clinical.is_checked() and side.is_visible() and not beta_l.is_visible()

    rest = copy.deepcopy(request)
    del rest["deformity"]
    fill_plan_form(page, rest)  # chooses the paper's form, as a request without a deformity
    type_deformity(page, request["deformity"])
    page.get_by_role("button", name="Create plan").click()
    page.wait_for_url(re.compile(r"/app/plans/[0-9a-f-]{36}$"))
    plan = plan_of(database_url, page.url.rsplit("/", 1)[1])

    # the stored request is the one typed: the deformity, none of the paper's six
    assert plan.request.model_dump(mode="json", exclude_unset=True) == request
    # and the paper's measurements it became are the API's for the same request
    answer = page.context.request.post(
        f"{live.url}/v1/plans",
        data=json.dumps(request),
        headers={**bearer(module_keys("integration")), "Content-Type": "application/json"},
    )
    assert answer.status == 201, answer.text()
    by_api = Plan.model_validate_json(answer.text())
    assert plan.paper_measurements is not None and by_api.paper_measurements is not None
    assert plan.paper_measurements.model_dump() == pytest.approx(
        by_api.paper_measurements.model_dump(), abs=1e-9
    )
    assert plan.paper_measurements.beta_L_deg != 0  # a varus tibia tilts on the AP view

    # the page shows the deformity as given, and the uncertainty as the plan holds it
    summary = page.locator(".summary")
    assert "Right tibia" in summary.inner_text()
    assert "coronal angulation 10\N{DEGREE SIGN} varus" in summary.inner_text()
    u = plan.uncertainty
    assert u is not None
    section = page.locator("section.uncertainty")
    assert section.get_by_role("heading", name="How sure the correction is").is_visible()
    shown = {
        name: section.locator(f'[data-figure="{name}"]').inner_text()
        for name in ("residual_mm.p50", "residual_mm.p95", "residual_deg.p50", "residual_deg.p95")
    }
    assert shown == {
        "residual_mm.p50": f"{u.residual_mm.p50:.1f} mm",
        "residual_mm.p95": f"{u.residual_mm.p95:.1f} mm",
        "residual_deg.p50": f"{u.residual_deg.p50:.1f} deg",
        "residual_deg.p95": f"{u.residual_deg.p95:.1f} deg",
    }
    assert section.locator("ol.sources li").count() == min(3, len(u.largest_mm))
    # every share behind a disclosure the keyboard opens
    section.locator("details.shares summary").focus()
    page.keyboard.press("Enter")
    assert section.locator("table.shares tbody tr").count() == len(u.sd)
