"""The pages in a real headless Chromium (the system's, driven by Playwright): a clinician
signs in, plans from the form, previews, reads the views with the day slider, compares a
revision with its parent, opens the prescription and signs out.

The planning is the real one, on the paper's Example 1 (mounting case 1) and, as a revision
after the check-up radiographs, Example 2 (case 2). The views are checked against the stored
plan: the distal ring centre drawn at a step is the step's ``distal_ring_center_mm``
projected as the views project (AP: x, z; lateral: y, z; docs/conventions.md).
"""

from __future__ import annotations

import re
import uuid
from typing import Any

import pytest

from service.db.engine import Database
from service.examples import paper_example_request
from service.plans.repository import PlanRepository
from service.schemas import Plan
from tests.service.conftest import KeyMaker
from tests.web.live import LiveServer, fill_plan_form, sign_in

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def plan_of(database_url: str, plan_id: str) -> Plan:
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            text = PlanRepository(session).get_json(plan_id)
    finally:
        database.dispose()
    assert text is not None
    return Plan.model_validate_json(text)


def plans_of(database_url: str, patient: str) -> int:
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            return PlanRepository(session).count(patient)
    finally:
        database.dispose()


def new_patient() -> str:
    return f"MRN-W{uuid.uuid4().hex[:8]}"


def example(number: int, patient: str, **correction: Any) -> dict[str, Any]:
    """The paper's example ``number``; its small rings press the bone ends together and move
    the cortex fast on the way, so the pages plan it with both checks overridden (as the form
    offers them)."""
    correction.setdefault("overrides", ["rate_limit", "bone_contact"])
    return paper_example_request(number, patient_ref=patient, correction=correction)


def create_from_form(page: Any, live: LiveServer, request: dict[str, Any]) -> str:
    """Fill the new-plan form, create the plan; its id (from the page's address)."""
    page.goto(f"{live.url}/app/plans/new")
    fill_plan_form(page, request)
    page.get_by_role("button", name="Create plan").click()
    page.wait_for_url(re.compile(r"/app/plans/[0-9a-f-]{36}$"))
    return page.url.rsplit("/", 1)[1]


def test_sign_in_and_find_a_patient(page: Any, live: LiveServer, module_keys: KeyMaker) -> None:
    patient = new_patient()
    sign_in(page, live.url, module_keys("clinician", "Dr Web"))
    assert page.get_by_role("heading", name="Find a patient").is_visible()
    plan_id = create_from_form(page, live, example(1, patient, steps=10, start_date="2027-01-04"))
    page.goto(f"{live.url}/app/")
    page.get_by_label("Patient reference").fill(patient)
    page.get_by_role("button", name="Find").click()
    page.wait_for_load_state()
    assert page.get_by_role("heading", name=f"Plans of patient {patient}").is_visible()
    items = page.locator(".timeline-item")
    assert items.count() == 1
    text = items.first.inner_text()
    assert "Revision 1" in text and "10 adjustments" in text and "2027-01-04" in text
    assert "planned" in text  # 2027 is after today
    assert page.locator(f'.timeline-item a[href="/app/plans/{plan_id}"]').count() == 1


def test_create_a_plan_from_the_form(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    patient = new_patient()
    sign_in(page, live.url, module_keys("clinician"))
    plan_id = create_from_form(page, live, example(1, patient, steps=10))
    assert page.get_by_role("heading", level=1).inner_text().startswith("Plan revision 1")
    plan = plan_of(database_url, plan_id)
    assert plan.patient_ref == patient and plan.revision == 1
    assert plan.request.model_dump(exclude_unset=True) == example(1, patient, steps=10)
    # the schedule table is the prescription's: step 0 and ten adjustments
    rows = page.locator("table.schedule tbody tr:not(.instr)")
    assert rows.count() == 11
    first_reading = plan.steps[0].strut_readings_mm[0]
    assert f"{first_reading:.1f}" in rows.first.inner_text()


def test_a_field_error_is_shown_next_to_its_field(
    page: Any, live: LiveServer, module_keys: KeyMaker
) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    request = example(1, new_patient(), steps=10)
    request["mounting_case"] = 2  # case 2 also needs h_0_mm, which is not given
    fill_plan_form(page, request)
    page.get_by_role("button", name="Preview").click()
    page.wait_for_load_state()
    field = page.locator('.field[data-pointer="/measurements/h_0_mm"]')
    error = field.locator(".field-error")
    assert error.inner_text() == "enter the distance between the rings (h_0)"
    entry = page.locator("#f-measurements-h_0_mm")
    assert entry.get_attribute("aria-invalid") == "true"
    assert error.get_attribute("id") in (entry.get_attribute("aria-describedby") or "").split()
    # the error summary names the field and links to it, and has the focus
    link = page.locator("#error-summary a", has_text="Distance between the rings")
    assert link.get_attribute("href") == "#f-measurements-h_0_mm"
    assert page.evaluate("document.activeElement.id") == "error-summary"
    # nothing else is reported, and the other fields keep what was typed
    assert page.locator(".field-error").count() == 1
    assert page.locator("#f-measurements-beta_L_deg").input_value() == "12.48"


def test_preview_shows_the_views_and_the_schedule_without_storing(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    patient = new_patient()
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    fill_plan_form(page, example(1, patient, steps=10))
    page.get_by_role("button", name="Preview").click()
    page.wait_for_load_state()
    preview = page.locator("#preview")
    assert preview.get_by_role("heading", name="Preview (not stored)").is_visible()
    assert preview.locator("svg#view-ap").is_visible()
    assert preview.locator("svg#view-lateral").is_visible()
    assert preview.locator("table.schedule tbody tr:not(.instr)").count() == 11
    assert preview.locator("figure.plot").count() == 3
    assert plans_of(database_url, patient) == 0


def _drawn(page: Any, view: str) -> tuple[float, float]:
    centre = page.locator(f"svg#view-{view} .distal-centre")
    return float(centre.get_attribute("cx")), float(centre.get_attribute("cy"))


def test_the_day_slider_moves_the_distal_ring_in_both_views(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    plan_id = create_from_form(page, live, example(1, new_patient(), steps=10))
    plan = plan_of(database_url, plan_id)
    slider = page.get_by_role("slider", name="Day")
    assert slider.is_visible()  # shown by the script
    seen = []
    for index in (0, 3, 7, 10):
        slider.fill(str(index))
        x, y, z = plan.steps[index].distal_ring_center_mm
        assert _drawn(page, "ap") == pytest.approx((x, z), abs=1e-3)
        assert _drawn(page, "lateral") == pytest.approx((y, z), abs=1e-3)
        seen.append(page.locator("svg#view-ap .distal-ring").get_attribute("points"))
        readout = page.locator(".readout").inner_text()
        assert readout.startswith(f"Step {index} of 10")
        # that step's six readings, as the schedule prints them
        shown = [float(v) for _, v in re.findall(r"strut (\d) (-?[\d.]+)", readout)]
        assert shown == pytest.approx(plan.steps[index].strut_readings_mm, abs=1e-9)
        # strut k ends at the distal joint the frame joins it to (eq 29: B1 B1 B2 B2 B3 B3)
        for k, joint in enumerate((0, 0, 1, 1, 2, 2)):
            strut = page.locator(f'svg#view-lateral .strut[data-strut="{k + 1}"]')
            jy, jz = plan.steps[index].distal_joints_mm[joint][1:]
            assert float(strut.get_attribute("x2")) == pytest.approx(jy, abs=1e-3)
            assert float(strut.get_attribute("y2")) == pytest.approx(jz, abs=1e-3)
    assert len(set(seen)) == 4  # the ring moved at every step shown
    # the step buttons and the keyboard move it one step at a time
    page.get_by_role("button", name="Previous step").click()
    x, _, z = plan.steps[9].distal_ring_center_mm
    assert _drawn(page, "ap") == pytest.approx((x, z), abs=1e-3)
    slider.focus()
    page.keyboard.press("Home")
    x, _, z = plan.steps[0].distal_ring_center_mm
    assert _drawn(page, "ap") == pytest.approx((x, z), abs=1e-3)
    page.get_by_role("button", name="Next step").click()
    x, _, z = plan.steps[1].distal_ring_center_mm
    assert _drawn(page, "ap") == pytest.approx((x, z), abs=1e-3)


def test_compare_a_revision_with_its_parent(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    patient = new_patient()
    sign_in(page, live.url, module_keys("clinician"))
    parent_id = create_from_form(page, live, example(1, patient, steps=10, start_date="2027-01-04"))
    page.get_by_role("link", name="Revise").click()
    page.wait_for_load_state()
    assert page.locator("#f-patient_ref").input_value() == patient
    # the check-up radiographs: the paper's Example 2 (mounting case 2)
    revision = example(2, patient)
    del revision["patient_ref"]
    fill_plan_form(page, revision)
    page.get_by_role("button", name="Create revision").click()
    page.wait_for_url(re.compile(r"/app/plans/[0-9a-f-]{36}$"))
    revision_id = page.url.rsplit("/", 1)[1]
    assert revision_id != parent_id
    child = plan_of(database_url, revision_id)
    assert child.parent_id == parent_id and child.revision == 2
    page.get_by_role("link", name="Compare with the plan it revises").click()
    page.wait_for_load_state()
    assert page.url.endswith(f"/app/plans/{parent_id}/compare/{revision_id}")
    heading = page.get_by_role("heading", level=1).inner_text()
    assert "revision 1 with revision 2" in heading
    rows = page.locator("table.compare tbody tr")
    assert rows.count() == 6
    parent = plan_of(database_url, parent_id)
    strut1 = rows.first.inner_text()
    assert f"{parent.steps[-1].strut_readings_mm[0]:.1f}" in strut1
    assert f"{child.steps[-1].strut_readings_mm[0]:.1f}" in strut1
    for view in ("ap", "lateral"):
        overlay = page.locator(f"svg#overlay-{view}")
        assert overlay.locator(".plan-first .path-end").count() == 1
        assert overlay.locator(".plan-second .path-end").count() == 1


def test_open_the_pdf(page: Any, live: LiveServer, module_keys: KeyMaker) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    plan_id = create_from_form(page, live, example(1, new_patient(), steps=10))
    link = page.get_by_role("link", name="Prescription (PDF)")
    href = link.get_attribute("href")
    assert href == f"/app/plans/{plan_id}/prescription.pdf"
    answer = page.context.request.get(f"{live.url}{href}")  # with the page's session cookie
    assert answer.status == 200
    assert answer.headers["content-type"] == "application/pdf"
    assert answer.body().startswith(b"%PDF-")
    page.get_by_role("link", name="Prescription (HTML)").click()
    page.wait_for_load_state()
    assert page.get_by_role("heading", name="Your strut adjustment sheet").is_visible()
    assert page.get_by_role("heading", name="Clinician's report").is_visible()


def test_sign_out_and_be_refused(page: Any, live: LiveServer, module_keys: KeyMaker) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    plan_id = create_from_form(page, live, example(1, new_patient(), steps=10))
    page.get_by_role("button", name="Sign out").click()
    page.wait_for_load_state()
    assert page.get_by_text("You are signed out.").is_visible()
    answer = page.goto(f"{live.url}/app/plans/{plan_id}")
    assert answer is not None and answer.status == 401
    assert page.get_by_role("heading", name="Sign in").is_visible()
    assert page.locator("svg#view-ap").count() == 0


@pytest.mark.parametrize("width", [768, 1024])
def test_tablet_and_laptop_widths_and_labels(
    browser: Any, live: LiveServer, module_keys: KeyMaker, width: int
) -> None:
    context = browser.new_context(viewport={"width": width, "height": 1024})
    page = context.new_page()
    try:
        sign_in(page, live.url, module_keys("clinician"))
        plan_id = create_from_form(page, live, example(1, new_patient(), steps=10))
        for path in (f"/app/plans/{plan_id}", "/app/plans/new", f"/app/plans/{plan_id}/revise"):
            page.goto(f"{live.url}{path}")
            # nothing wider than the screen: wide tables scroll inside their own region
            overflow = page.evaluate(
                "document.documentElement.scrollWidth - document.documentElement.clientWidth"
            )
            assert overflow <= 0, (path, overflow)
            assert page.locator("h1").count() == 1
            unlabelled = page.evaluate(
                """() => [...document.querySelectorAll('input:not([type=hidden]), select')]
                     .filter(e => !e.disabled && e.offsetParent !== null)
                     .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label'))
                     .map(e => e.name || e.id)"""
            )
            assert unlabelled == [], (path, unlabelled)
        # the skip link leads the keyboard to the content
        page.keyboard.press("Tab")
        assert page.evaluate("document.activeElement.textContent") == "Skip to content"
    finally:
        context.close()
