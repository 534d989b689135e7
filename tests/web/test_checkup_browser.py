"""Check-ups in a real headless Chromium (the system's, driven by Playwright): a clinician
opens a plan, records a check-up at which one strut was not turned, reads which strut it was
and why, finds it listed on the plan page, and is led to the field of a wrong reading.

The plan is the paper's Example 1 planned from the form with the real planner; every reading
typed is computed from the stored plan (the strut not turned shows the reading the plan
prescribes the day before).
"""

from __future__ import annotations

import re
from typing import Any

import pytest

from tests.service.conftest import KeyMaker
from tests.web.live import LiveServer, fill_checkup_form, not_turned, sign_in
from tests.web.test_pages_browser import create_from_form, example, new_patient, plan_of

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

#: The check-up's day: mid-correction (ten adjustments, one a day).
DAY = 5


def open_checkup_form(page: Any, live: LiveServer, key: str) -> str:
    """Sign in, plan, and follow the plan page's "Record a check-up"; the plan's id."""
    sign_in(page, live.url, key)
    plan_id = create_from_form(page, live, example(1, new_patient(), steps=10))
    page.get_by_role("link", name="Record a check-up").click()
    page.wait_for_url(re.compile(r"/checkups/new$"))
    return plan_id


def test_a_strut_not_turned_is_flagged_and_the_plan_lists_the_checkup(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    plan_id = open_checkup_form(page, live, module_keys("clinician"))
    plan = plan_of(database_url, plan_id)
    strut, found = not_turned(plan, DAY)
    prescribed = [s for s in plan.steps if s.day == DAY][-1].strut_readings_mm
    assert found != prescribed
    fill_checkup_form(page, DAY, found)
    page.get_by_role("button", name="Record check-up").click()
    page.wait_for_url(re.compile(rf"/app/plans/{plan_id}/checkups/[0-9a-f-]{{36}}$"))
    checkup_url = page.url
    heading = page.get_by_role("heading", level=1).inner_text()
    assert heading.startswith(f"Check-up of day {DAY}")
    assert page.get_by_role("heading", name="1 of 6 struts off plan").is_visible()
    rows = page.locator("table.checkup-struts tbody tr")
    assert rows.count() == 6
    for k in range(1, 7):
        cells = rows.nth(k - 1).locator("th, td")
        assert cells.nth(0).inner_text().startswith(f"Strut {k} (")
        if k == strut:
            assert cells.nth(5).inner_text().endswith("Yes, off plan")
            assert cells.nth(6).inner_text() == "not turned"
            # found: the day before's reading; prescribed: the day's
            assert cells.nth(2).inner_text() == f"{prescribed[k - 1]:.1f}"
            assert cells.nth(3).inner_text() == f"{found[k - 1]:.1f}"
        else:
            assert cells.nth(5).inner_text().endswith("No, on plan")
            assert cells.nth(6).inner_text() == "-"
    revise = page.get_by_role("link", name="Revise from this check-up")
    assert revise.get_attribute("href").endswith(f"/revise?checkup_id={checkup_url[-36:]}")
    page.get_by_role("link", name="Back to the plan").click()
    page.wait_for_url(re.compile(rf"/app/plans/{plan_id}$"))
    listed = page.locator("table.checkup-list tbody tr")
    assert listed.count() == 1
    text = listed.first.inner_text()
    assert text.startswith(str(DAY)) and str(strut) in text
    page.get_by_role("link", name=f"Check-up of day {DAY}").click()
    page.wait_for_load_state()
    assert page.url == checkup_url


def test_a_wrong_reading_takes_the_focus_to_its_field(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    plan_id = open_checkup_form(page, live, module_keys("clinician"))
    _, found = not_turned(plan_of(database_url, plan_id), DAY)
    fill_checkup_form(page, DAY, found)
    page.get_by_label(re.compile(r"^Strut 4 \(")).fill("four")
    page.get_by_role("button", name="Record check-up").click()
    page.wait_for_load_state()
    assert page.evaluate("document.activeElement.id") == "f-strut_readings_mm-3"
    field = page.locator('.field[data-pointer="/strut_readings_mm/3"]')
    assert field.locator(".field-error").inner_text() == "enter a number"
    assert page.locator(".field-error").count() == 1
    described = page.locator("#f-strut_readings_mm-3").get_attribute("aria-describedby") or ""
    assert "f-strut_readings_mm-3-error-1" in described.split()
    # the summary links to the field, and what was typed stays
    link = page.locator("#error-summary a", has_text="Strut 4")
    assert link.get_attribute("href") == "#f-strut_readings_mm-3"
    assert page.get_by_label("Day of the plan").input_value() == str(DAY)


def test_the_checkup_pages_at_tablet_width(
    browser: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    context = browser.new_context(viewport={"width": 768, "height": 1024})
    page = context.new_page()
    try:
        plan_id = open_checkup_form(page, live, module_keys("clinician"))
        _, found = not_turned(plan_of(database_url, plan_id), DAY)
        pages = [page.url]
        fill_checkup_form(page, DAY, found)
        page.get_by_role("button", name="Record check-up").click()
        page.wait_for_url(re.compile(r"/checkups/[0-9a-f-]{36}$"))
        pages.append(page.url)
        for url in pages:
            page.goto(url)
            overflow = page.evaluate(
                "document.documentElement.scrollWidth - document.documentElement.clientWidth"
            )
            assert overflow <= 0, (url, overflow)
            assert page.locator("h1").count() == 1
            unlabelled = page.evaluate(
                """() => [...document.querySelectorAll('input:not([type=hidden]), select')]
                     .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label'))
                     .map(e => e.name || e.id)"""
            )
            assert unlabelled == [], (url, unlabelled)
    finally:
        context.close()
