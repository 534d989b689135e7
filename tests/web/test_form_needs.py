"""The planning form says what it needs: defaults a surgeon would give (mounting case 1,
the offsets 0), the required fields marked, and on the first submit every missing value
listed at its field in the form's own words, never the API's field names.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from fastapi.testclient import TestClient

from service.plans.core_inputs import strut_catalogue
from service.settings import Settings
from service.web import forms
from tests.service.conftest import KeyMaker
from tests.web.conftest import csrf_of, signed_in


def test_the_new_plan_form_has_its_defaults_and_marks_what_is_required(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    page = client.get("/app/plans/new").text
    assert re.search(r'name="/mounting_case" value="1" checked', page)
    for name in ("q_x_mm", "q_y_mm", "r_x_mm", "r_y_mm", "delta_0_deg"):
        assert re.search(rf'name="/measurements/{name}" value="0"', page), name
    # labels in clinical words, the paper's symbol beside them
    assert (
        'Proximal fragment length, ring to fracture <span class="unit">(mm)</span></label>' in page
    )
    assert '<abbr class="symbol" title="the paper\'s symbol">c_L</abbr>' in page
    assert re.search(r'id="f-patient_ref" name="/patient_ref"[^>]*aria-required="true"', page)
    assert page.count('<span class="required-mark">required</span>') >= 8


def test_every_missing_value_is_listed_on_the_first_submit_in_the_forms_words(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    form = client.get("/app/plans/new").text
    posted = {
        **forms.new_plan_values(),
        "csrf_token": csrf_of(form),
        "action": "preview",
        "idempotency_key": "k1",
    }
    answer = client.post("/app/plans/new", data=posted)
    assert answer.status_code == 422
    summary = answer.text.split('id="error-summary"', 1)[1].split("</div>", 1)[0]
    items = re.findall(r"<li><a href=\"#([^\"]+)\">([^<]+)</a>: ([^<]+)</li>", summary)
    said = {anchor: detail for anchor, _, detail in items}
    wanted = {
        "f-patient_ref": "enter the patient reference",
        "f-frame-proximal_ring_sides_mm": "enter the proximal ring sides a1, a2, a3",
        "f-frame-distal_ring_sides_mm": "enter the distal ring sides b1, b2, b3",
        "f-deformity-side": "choose the side",
        "f-deformity-bone": "choose the bone",
        "f-deformity-a1_direction": "choose where joint A1 points, or give its angle from anterior",
        "f-measurements-b_mm": "enter the proximal fragment length, ring to fracture (b)",
        "f-measurements-c_L_mm": "enter the distal fragment length on the lateral film (c_L)",
    }
    assert said == wanted, said
    # nothing in the API's names
    for text in ("a1_direction", "a1_angle_deg", "Field required", "_mm"):
        assert text not in " ".join(detail for _, _, detail in items), text


def test_the_form_asks_for_the_clinics_calendar_and_names_and_offers_the_catalogue(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    page = client.get("/app/plans/new").text
    for pointer in (
        "/correction/latency_days",
        "/correction/checkup_every_days",
        "/clinic/name",
        "/clinic/phone",
        "/clinic/weekdays",
    ):
        assert f'name="{pointer}"' in page, pointer
    # the struts as mounted: sizes chosen from the catalogue the service plans with
    select = page.split('name="/frame_state/strut_sizes/0"', 1)[1].split("</select>", 1)[0]
    offered = re.findall(r'<option value="([^"]+)"', select)
    assert offered == [s.name for s in strut_catalogue(Settings()).sizes]
    # typed in, they are the request's
    spec = forms.plan_form(strut_sizes=offered)
    posted = {
        "/correction/latency_days": "7",
        "/correction/checkup_every_days": "14",
        "/clinic/name": "Limb Reconstruction Unit",
        "/clinic/phone": "+44 20 7946 0000",
        "/clinic/weekdays": "Mon, thu",
    }
    data, own, _ = forms.request_data(spec, posted)
    assert own == []
    assert data["correction"]["latency_days"] == 7
    assert data["correction"]["checkup_every_days"] == 14
    assert data["clinic"] == {
        "name": "Limb Reconstruction Unit",
        "phone": "+44 20 7946 0000",
        "weekdays": ["mon", "thu"],
    }
    # and a revision's form shows them as typed
    assert forms.form_values(data)["/clinic/weekdays"] == "mon, thu"
