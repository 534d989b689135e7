"""Screenshots of the clinician's pages: ``docs/web-*.png``, taken by headless Chromium.

    .venv/bin/python docs/screenshots_web.py

Runs the service end to end on a throwaway SQLite database, served on a loopback port: a
clinician key, the paper's Example 1 planned from the form (mounting case 1, ten adjustments
a day apart from 2027-01-04), its revision after the check-up radiographs (Example 2, case
2), then the pages as a clinician sees them at laptop width, a check-up of the first plan on
day 5 at which one strut was not turned; last, the examples' right tibia
(``examples/plan-right-tibia.json``) typed into the form in clinical terms, and how sure its
plan is. Needs the system's Chromium
(``apt-get install chromium``) and Playwright (the dev extra); nothing is downloaded. The
plan ids and times differ on each run. ``tests/web/test_screenshots.py`` runs the same into
a temporary directory.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from playwright.sync_api import sync_playwright  # noqa: E402

from service.app import create_app  # noqa: E402
from service.audit import service as audit  # noqa: E402
from service.db import migrate  # noqa: E402
from service.db.engine import Database  # noqa: E402
from service.examples import paper_example_request  # noqa: E402
from service.keys import service as keys  # noqa: E402
from service.plans.repository import PlanRepository  # noqa: E402
from service.schemas import Plan  # noqa: E402
from service.settings import Settings  # noqa: E402
from tests.web.live import (  # noqa: E402
    LiveServer,
    fill_checkup_form,
    fill_plan_form,
    launch,
    not_turned,
    sign_in,
)

DOCS = Path(__file__).resolve().parent
PATIENT = "MRN-0042"
NAMES = (
    "web-sign-in",
    "web-patient",
    "web-plan",
    "web-views",
    "web-form-error",
    "web-compare",
    "web-checkup",
    "web-form-deformity",
    "web-uncertainty",
)
TIBIA = ROOT / "examples" / "plan-right-tibia.json"


def take(out: Path, chromium: str) -> list[Path]:
    """Take the screenshots into ``out``; the files written."""
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    with tempfile.TemporaryDirectory() as scratch:
        url = f"sqlite+pysqlite:///{scratch}/screenshots.sqlite3"
        migrate.upgrade(url)
        database = Database.connect(url, pool_size=1)
        with database.sessions() as session:
            origin = audit.Origin.of_command({"command": "screenshots"})
            key = keys.create(session, role="clinician", name="Dr Example", origin=origin).text
        database.dispose()
        server = LiveServer(create_app(Settings(database_url=url, data_dir=scratch, auth="on")))
        try:
            with sync_playwright() as playwright:
                browser = launch(playwright, chromium)
                context = browser.new_context(viewport={"width": 1280, "height": 860})
                page = context.new_page()
                page.set_default_timeout(30_000)

                def shot(name: str, target: object = None) -> None:
                    path = out / f"{name}.png"
                    if target is None:
                        page.screenshot(path=str(path))
                    else:
                        target.screenshot(path=str(path))  # type: ignore[attr-defined]
                    written.append(path)

                page.goto(f"{server.url}/app/")
                shot("web-sign-in")
                sign_in(page, server.url, key)
                first = paper_example_request(
                    1,
                    patient_ref=PATIENT,
                    correction={
                        "steps": 10,
                        "start_date": "2027-01-04",
                        "overrides": ["rate_limit", "bone_contact"],
                    },
                )
                page.goto(f"{server.url}/app/plans/new")
                fill_plan_form(page, first)
                page.get_by_role("button", name="Create plan").click()
                page.wait_for_url("**/app/plans/*")
                plan_url = page.url
                page.get_by_role("link", name="Revise").click()
                page.wait_for_load_state()
                second = paper_example_request(
                    2,
                    patient_ref=PATIENT,
                    correction={"steps": 8, "overrides": ["rate_limit", "bone_contact"]},
                )
                del second["patient_ref"]
                fill_plan_form(page, second)
                page.get_by_role("button", name="Create revision").click()
                page.wait_for_url("**/app/plans/*")
                page.goto(f"{server.url}/app/?patient_ref={PATIENT}")
                shot("web-patient")
                page.goto(plan_url)
                shot("web-plan")
                page.get_by_role("slider", name="Day").fill("6")
                shot("web-views", page.locator(".views-block"))
                page.goto(f"{server.url}/app/plans/new")
                wrong = dict(first, mounting_case=2)
                fill_plan_form(page, wrong)
                page.get_by_role("button", name="Preview").click()
                page.wait_for_load_state()
                page.locator(
                    '.field[data-pointer="/measurements/h_0_mm"]'
                ).scroll_into_view_if_needed()
                shot("web-form-error")
                page.goto(plan_url)
                page.get_by_role("link", name="All plans of the patient").click()
                page.wait_for_load_state()
                page.locator(".timeline a", has_text="Compare with revision 1").click()
                page.wait_for_load_state()
                shot("web-compare")
                # a check-up on day 5 of the first plan, one strut not turned
                plan_id = plan_url.rsplit("/", 1)[1]
                database = Database.connect(url, pool_size=1)
                with database.sessions() as session:
                    stored = Plan.model_validate_json(
                        PlanRepository(session).get_json(plan_id) or ""
                    )
                database.dispose()
                page.goto(plan_url)
                page.get_by_role("link", name="Record a check-up").click()
                page.wait_for_load_state()
                fill_checkup_form(page, 5, not_turned(stored, 5)[1])
                page.get_by_role("button", name="Record check-up").click()
                page.wait_for_url("**/checkups/*")
                shot("web-checkup")
                page.goto(f"{server.url}/app/plans/new")
                fill_plan_form(page, json.loads(TIBIA.read_text("utf-8")))
                deformity = page.locator(
                    "section.form-section",
                    has=page.get_by_role("heading", name="Deformity", exact=True),
                )
                shot("web-form-deformity", deformity)
                page.get_by_role("button", name="Create plan").click()
                page.wait_for_url("**/app/plans/*")
                shot("web-uncertainty", page.locator("section.uncertainty"))
                context.close()
                browser.close()
        finally:
            server.stop()
    return written


def main() -> int:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("screenshots_web.py: chromium is not installed", file=sys.stderr)
        return 1
    for path in take(DOCS, chromium):
        print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
