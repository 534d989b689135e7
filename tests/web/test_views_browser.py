"""The AP and lateral views as the radiographs show them, in a real headless Chromium.

The README's right tibia (10 deg varus, 5 deg procurvatum, 15 mm short, mounting case 1) is
planned for each side and each of the four directions of joint A1, and each plan's page is
read as a surgeon reads the films: on the view whose caption says AP, the angle between the
proximal fragment followed distally and the distal fragment is the coronal angulation, and
the distal fragment heads towards the edge labelled medial (varus: apex lateral); on the
lateral view the angle is the sagittal angulation, the distal fragment heading towards the
edge labelled posterior (procurvatum: apex anterior). The angles are measured from the lines'
coordinates in the page's SVG (plain 2-D geometry, nothing of the views' code): the
angulations are the projected angles each radiograph shows (docs/conventions.md, "The
deformity in clinical terms"), so a plane of the patient shows its own angle exactly and
the other angle not at all.
"""

from __future__ import annotations

import json
import math
import re
import uuid
from pathlib import Path
from typing import Any

import pytest

from service.schemas import Plan
from tests.service.conftest import KeyMaker, bearer
from tests.web.live import LiveServer, sign_in
from tests.web.test_pages_browser import plan_of

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "plan-right-tibia.json"
DIRECTIONS = ("anterior", "lateral", "posterior", "medial")


def _line(page: Any, view: str, css: str) -> tuple[float, float, float, float]:
    line = page.locator(f"svg#view-{view} .{css}")
    return tuple(float(line.get_attribute(a)) for a in ("x1", "y1", "x2", "y2"))  # type: ignore[return-value]


def angulation(page: Any, view: str) -> tuple[float, str]:
    """The angle (deg) between the proximal fragment continued distally and the distal
    fragment on ``view``, and the edge word the distal fragment turns towards."""
    kx, ky, fx, fy = _line(page, view, "proximal-fragment")  # K, then the far proximal end
    ex, ey, gx, gy = _line(page, view, "distal-fragment")  # G1', then the far distal end
    px, py = kx - fx, ky - fy  # the proximal fragment's direction, heading distally
    dx, dy = gx - ex, gy - ey  # the distal fragment's, heading distally
    # on the screen y points down: the distal fragment turns right of the proximal one when
    # the 2-D cross product p x d is positive
    cross, dot = px * dy - py * dx, px * dx + py * dy
    angle = math.degrees(math.atan2(abs(cross), dot))
    edge = "right" if -cross > 0 else "left"
    word = page.locator(f'.film[data-view="{view}"] .edge-{edge}').inner_text().strip().lower()
    return angle, word


@pytest.mark.parametrize("side", ["right", "left"])
def test_a_varus_shows_on_the_ap_view_and_a_procurvatum_on_the_lateral(
    page: Any, live: LiveServer, module_keys: KeyMaker, side: str
) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    headers = {**bearer(module_keys("integration")), "Content-Type": "application/json"}
    for direction in DIRECTIONS:
        request = json.loads(EXAMPLE.read_text("utf-8"))
        request["patient_ref"] = f"MRN-V{uuid.uuid4().hex[:8]}"
        request["deformity"]["side"] = side
        request["deformity"]["a1_direction"] = direction
        answer = page.context.request.post(
            f"{live.url}/v1/plans", data=json.dumps(request), headers=headers
        )
        assert answer.status == 201, answer.text()
        plan = Plan.model_validate_json(answer.text())
        page.goto(f"{live.url}/app/plans/{plan.id}")
        where = f"{side} tibia, A1 {direction}"
        assert "AP view" in page.locator('.film[data-view="ap"] + figcaption').inner_text()
        assert (
            "Lateral view" in page.locator('.film[data-view="lateral"] + figcaption').inner_text()
        )
        ap, ap_word = angulation(page, "ap")
        lateral, lateral_word = angulation(page, "lateral")
        assert ap == pytest.approx(10.0, abs=0.05), where
        assert ap_word == "medial", where  # varus: the distal part heads medially
        assert lateral == pytest.approx(5.0, abs=0.05), where
        assert lateral_word == "posterior", where  # procurvatum: it heads posteriorly
        # the film's marks: proximal up, the side marker, the other edges' words
        for view, words in (("ap", {"medial", "lateral"}), ("lateral", {"anterior", "posterior"})):
            film = page.locator(f'.film[data-view="{view}"]')
            assert film.locator(".edge-top").inner_text().strip().lower() == "proximal"
            assert film.locator(".edge-bottom").inner_text().strip().lower() == "distal"
            edges = {
                film.locator(f".edge-{e}").inner_text().strip().lower() for e in ("left", "right")
            }
            assert edges == words, where
            marker = film.locator(".side-marker")
            assert marker.get_attribute("title") == f"{side} limb", where
        # an AP film is viewed facing the patient: the patient's right on the viewer's left
        ap_left = page.locator('.film[data-view="ap"] .edge-left').inner_text().strip().lower()
        assert ap_left == ("lateral" if side == "right" else "medial"), where


def test_the_right_tibia_typed_in_one_submit_after_the_defaults(
    page: Any, live: LiveServer, module_keys: KeyMaker, database_url: str
) -> None:
    """The README's tibia as a surgeon types it: the form's defaults (clinical terms, case 1,
    offsets 0) kept, the rest typed by label, one press of Create plan."""
    request = json.loads(EXAMPLE.read_text("utf-8"))
    request["patient_ref"] = f"MRN-T{uuid.uuid4().hex[:8]}"
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    assert page.locator('input[name="/mounting_case"][value="1"]').is_checked()
    page.get_by_label("Patient reference").fill(request["patient_ref"])
    for ring in ("proximal", "distal"):
        for k, side in enumerate(request["frame"][f"{ring}_ring_sides_mm"]):
            page.get_by_label(
                re.compile(rf"^{ring.capitalize()} ring sides .*, value {k + 1}$")
            ).fill(str(side))
    d = request["deformity"]
    page.get_by_label("Side", exact=True).select_option(d["side"])
    page.get_by_label("Bone", exact=True).select_option(d["bone"])
    page.get_by_label("Where joint A1 points").select_option(d["a1_direction"])
    for part, types in (
        ("coronal_angulation", "Varus or valgus"),
        ("sagittal_angulation", "Procurvatum or recurvatum"),
        ("axial_translation", "Short or long"),
    ):
        given = d[part]
        page.get_by_label(part.replace("_", " ").capitalize()).fill(
            str(given.get("deg", given.get("mm")))
        )
        page.get_by_label(types).select_option(given["type"])
    m = request["measurements"]
    page.get_by_label("Proximal fragment length, ring to fracture").fill(str(m["b_mm"]))
    page.get_by_label("Distal fragment length on the lateral film").fill(str(m["c_L_mm"]))
    page.get_by_label("Bone diameter at the fracture").fill(str(m["bone_diameter_mm"]))
    page.get_by_label("Start date (day 1)").fill(request["correction"]["start_date"])
    page.get_by_role("button", name="Create plan").click()
    page.wait_for_url(re.compile(r"/app/plans/[0-9a-f-]{36}$"))
    plan = plan_of(database_url, page.url.rsplit("/", 1)[1])
    # the offsets the form filled in are the example's zeros: the request is the example's
    assert plan.request.model_dump(mode="json", exclude_unset=True) == request
    ap, ap_word = angulation(page, "ap")
    lateral, lateral_word = angulation(page, "lateral")
    assert (ap, ap_word) == (pytest.approx(10.0, abs=0.05), "medial")
    assert (lateral, lateral_word) == (pytest.approx(5.0, abs=0.05), "posterior")
