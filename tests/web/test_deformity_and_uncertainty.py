"""The deformity in the surgeon's words in the planning form, and a plan's uncertainty and
readings at mounting on its page, without a browser.

The form's clinical fields post the request's ``deformity`` (the paper's six measurements are
then not sent, so a form never gives both); the paper's choice posts no deformity. A refused
deformity value is shown at its field. A plan given in clinical terms fills its revision's
form back. The plan page shows the stored plan's uncertainty (rounded as the page rounds it),
its largest sources in the clinician's report's words, and, for a plan mounted with strut
readings, how far they are from the radiographs and the deformity they imply. The planning is
the real one, on the examples' right tibia.
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Callable
from html import unescape
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.examples import safe_request
from service.render.view import error_sources
from service.schemas import Plan
from service.schemas.measurements import DEFORMITY_FIELDS
from service.web import forms
from tests.service.conftest import KeyMaker, bearer
from tests.web.conftest import csrf_of, signed_in
from tests.web.test_pages_browser import plan_of

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "plan-right-tibia.json"

#: The examples' right tibia's deformity as a surgeon types it into the form's clinical fields.
TYPED_DEFORMITY = {
    "deformity_kind": "clinical",
    "/deformity/side": "right",
    "/deformity/bone": "tibia",
    "/deformity/a1_direction": "anterior",
    "/deformity/coronal_angulation/deg": "10",
    "/deformity/coronal_angulation/type": "varus",
    "/deformity/sagittal_angulation/deg": "5,5",
    "/deformity/sagittal_angulation/type": "procurvatum",
    "/deformity/axial_rotation/deg": "",
    "/deformity/axial_rotation/type": "",
    "/deformity/axial_translation/mm": "15",
    "/deformity/axial_translation/type": "short",
}
#: The paper's six as a form without script also posts them (every field shown).
TYPED_PAPER = {f"/measurements/{name}": "1" for name in DEFORMITY_FIELDS}


def rest_of_the_form(patient: str) -> dict[str, str]:
    """The form's other fields for the examples' tibia (its request without the deformity)."""
    request = safe_request(patient_ref=patient)
    del request["deformity"]
    values = forms.form_values(request)
    del values["deformity_kind"]
    return values


def test_the_clinical_fields_post_the_requests_deformity() -> None:
    posted = {**rest_of_the_form("MRN-1"), **TYPED_PAPER, **TYPED_DEFORMITY}
    data, errors, _ = forms.request_data(forms.plan_form(), posted)
    assert errors == []
    assert data["deformity"] == {
        "side": "right",
        "bone": "tibia",
        "a1_direction": "anterior",
        "coronal_angulation": {"deg": 10.0, "type": "varus"},
        "sagittal_angulation": {"deg": 5.5, "type": "procurvatum"},
        "axial_translation": {"mm": 15.0, "type": "short"},
    }
    # the paper's six shown beside them (no script) are not sent: nothing is given twice
    assert not set(data["measurements"]) & set(DEFORMITY_FIELDS)
    plan_request, problems = forms.validate(data)
    assert problems == [] and plan_request is not None
    assert plan_request.deformity is not None and plan_request.deformity.signed()["varus_deg"] == 10


def test_choosing_the_paper_form_sends_no_deformity() -> None:
    posted = {**rest_of_the_form("MRN-1"), **TYPED_PAPER, **TYPED_DEFORMITY}
    posted["deformity_kind"] = "paper"
    data, errors, _ = forms.request_data(forms.plan_form(), posted)
    assert errors == [] and "deformity" not in data
    assert {name: data["measurements"][name] for name in DEFORMITY_FIELDS} == dict.fromkeys(
        DEFORMITY_FIELDS, 1
    )
    assert forms.validate(data)[1] == []


def test_a_new_plan_is_given_in_clinical_terms() -> None:
    assert forms.new_plan_values()["deformity_kind"] == "clinical"
    # posted without a choice (a page of an older form): the default, clinical, is read
    posted = {**rest_of_the_form("MRN-1"), **TYPED_PAPER}
    data, _, _ = forms.request_data(forms.plan_form(), posted)
    assert data["deformity"] == {} and "e_x_mm" not in data["measurements"]


def test_a_clinical_deformity_left_blank_is_asked_for_at_its_fields() -> None:
    posted = {**rest_of_the_form("MRN-1"), "deformity_kind": "clinical"}
    spec = forms.plan_form()
    data, own, rows = forms.request_data(spec, posted)
    _, api = forms.validate(data)
    placed = forms.place_errors(spec, forms.combined(own, api, rows))
    # side and bone at their fields; not the paper's six, which the form did not offer
    assert placed == {"/deformity/side": ["Field required"], "/deformity/bone": ["Field required"]}


@pytest.mark.parametrize(
    ("name", "text", "expected"),
    [
        ("/deformity/coronal_angulation/deg", "95", "Input should be less than or equal to 85"),
        ("/deformity/axial_translation/type", "", "Field required"),
        (
            "/deformity/a1_angle_deg",
            "30",
            "choose where joint A1 points or give its angle, not both",
        ),
    ],
)
def test_a_bad_deformity_value_is_shown_next_to_its_field(
    page_client: Callable[..., TestClient],
    make_key: KeyMaker,
    patient_ref: str,
    name: str,
    text: str,
    expected: str,
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    form = client.get("/app/plans/new")
    posted = {**rest_of_the_form(patient_ref), **TYPED_DEFORMITY, name: text}
    posted.update(csrf_token=csrf_of(form.text), action="preview")
    answer = client.post("/app/plans/new", data=posted)
    assert answer.status_code == 422
    html = answer.text
    # A1 given twice (a direction and an angle) is said in the form's words at the direction
    where = name if name != "/deformity/a1_angle_deg" else "/deformity/a1_direction"
    anchor = forms.plan_form().anchor_ids()[where]
    errors = re.findall(rf'<p class="field-error" id="{anchor}-error-\d+">([^<]*)</p>', html)
    assert [unescape(e) for e in errors] == [expected]
    assert html.count('class="field-error"') == 1  # nothing else, the paper's six least of all
    # the error summary links to it
    assert f'href="#{anchor}"' in html


def test_form_values_round_trip_a_clinical_plan() -> None:
    request = json.loads(EXAMPLE.read_text("utf-8"))
    turned = copy.deepcopy(request)
    del turned["deformity"]["a1_direction"]
    turned["deformity"]["a1_angle_deg"] = -12.5  # a ring turned between the named directions
    turned["deformity"]["coronal_translation"] = {"mm": 2.5, "type": "lateral"}
    for original in (request, turned):
        values = forms.form_values(original)
        assert values["deformity_kind"] == "clinical"
        data, errors, _ = forms.request_data(forms.plan_form(), values)
        assert errors == [] and data == original
        assert forms.validate(data)[1] == []


@pytest.fixture
def api_and_pages(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> tuple[TestClient, TestClient, str]:
    """A client of the API (with the real planner), one of the pages signed in as a
    clinician, and the API's key (an integration's: a clinician's key plans in the pages)."""
    api = page_client(real=True)
    pages = signed_in(page_client(real=True), make_key("clinician"))
    return api, pages, make_key("integration")


def test_a_clinical_plans_revision_form_is_filled_in_clinical_terms(
    api_and_pages: tuple[TestClient, TestClient, str], patient_ref: str, database_url: str
) -> None:
    api, pages, key = api_and_pages
    request = json.loads(EXAMPLE.read_text("utf-8"))
    request["patient_ref"] = patient_ref
    created = api.post("/v1/plans", json=request, headers=bearer(key))
    assert created.status_code == 201, created.text
    plan = Plan.model_validate(created.json())
    # the stored plan keeps the request's deformity, and the paper's six it became
    assert (
        plan.request.model_dump(mode="json", exclude_unset=True)["deformity"]
        == (request["deformity"])
    )
    assert plan.paper_measurements is not None and plan.patient is not None
    html = pages.get(f"/app/plans/{plan.id}/revise").text
    assert re.search(r'name="deformity_kind" value="clinical" checked', html)
    assert re.search(r'name="deformity_kind" value="paper">', html)
    assert re.search(r'<option value="right" selected>', html)
    assert (
        'id="f-deformity-sagittal_angulation-deg" name="/deformity/sagittal_angulation/deg" '
        'value="5"' in html
    )
    assert re.search(r'<option value="procurvatum" selected>', html)
    # the revision's radiographs, in clinical terms too: the correction left 1 deg of varus
    values = forms.form_values(plan.request.model_dump(mode="json", exclude_unset=True))
    for name in list(values):
        if name.startswith(("/deformity/sagittal_angulation/", "/deformity/axial_translation/")):
            values[name] = ""
    values["/deformity/coronal_angulation/deg"] = "1"
    values["/correction/start_date"] = "2027-06-01"  # after the plan's last adjustment
    values.update(csrf_token=csrf_of(html), action="create")
    made = pages.post(f"/app/plans/{plan.id}/revise", data=values, follow_redirects=False)
    assert made.status_code == 303, made.text
    child_id = made.headers["location"].rsplit("/", 1)[1]
    child = plan_of(database_url, child_id)  # made with the clinician's key, in the pages
    assert child.parent_id == plan.id and child.request.deformity is not None
    assert child.request.deformity.signed()["varus_deg"] == 1
    assert child.request.deformity.signed()["short_mm"] == 0
    # the plan's page shows the deformity as given beside the paper's measurements it became
    page = unescape(pages.get(f"/app/plans/{plan.id}").text)
    assert "Deformity, as given" in page
    assert "sagittal angulation 5\N{DEGREE SIGN} procurvatum" in page
    assert f"<b>beta_L</b> {plan.paper_measurements.beta_L_deg:.2f}\N{DEGREE SIGN}" in page


def _figures(html: str) -> dict[str, str]:
    return dict(re.findall(r'data-figure="([^"]+)">([^<]*)<', html))


def test_the_plan_page_shows_the_uncertainty_and_the_readings_at_mounting(
    api_and_pages: tuple[TestClient, TestClient, str], patient_ref: str
) -> None:
    api, pages, key = api_and_pages
    first = api.post(
        "/v1/plans", json=safe_request(patient_ref=patient_ref), headers=bearer(key)
    ).json()
    # the frame mounted with strut 1 read 0.5 mm longer than the radiographs' pose gives
    step = first["steps"][0]
    readings = list(step["strut_readings_mm"])
    readings[0] += 0.5
    mounted = safe_request(patient_ref=patient_ref)
    mounted["frame_state"] = {"strut_sizes": step["strut_sizes"], "strut_readings_mm": readings}
    created = api.post("/v1/plans", json=mounted, headers=bearer(key))
    assert created.status_code == 201, created.text
    plan = Plan.model_validate(created.json())
    u, m = plan.uncertainty, plan.mounting_consistency
    assert u is not None and m is not None and m.implied_deformity is not None
    html = unescape(pages.get(f"/app/plans/{plan.id}").text)
    assert _figures(html) == {
        "residual_mm.p50": f"{u.residual_mm.p50:.1f} mm",
        "residual_mm.p95": f"{u.residual_mm.p95:.1f} mm",
        "residual_deg.p50": f"{u.residual_deg.p50:.1f} deg",
        "residual_deg.p95": f"{u.residual_deg.p95:.1f} deg",
        "distance_mm": f"{m.distance_mm:.1f} mm",
        "angle_deg": f"{m.angle_deg:.1f} deg",
    }
    # the three largest sources, in the words the clinician's report prints
    sources = error_sources(u)
    named = [name for name in u.largest_mm[:3] if u.share_mm.get(name, 0.0) > 0.0]
    assert len(named) == 3  # every default SD is positive, so three sources carry a share
    assert len(sources) == len(named)
    for name, sentence in zip(named, sources, strict=True):
        assert f"({name.rsplit('_', 1)[0]})" in sentence  # the report names its symbol
    report = unescape(pages.get(f"/app/plans/{plan.id}/prescription.html").text)
    for sentence in sources:
        assert sentence in report
        assert f"<li>{sentence[:1].upper()}{sentence[1:]}.</li>" in html
    # each measurement's share, largest first
    shares = re.findall(r'<table class="shares">.*?</table>', html, flags=re.S)[0]
    assert shares.count("<tr>") == len(u.sd) + 1
    # the deformity the readings imply, beside the one given (varus 10 as given)
    agreement = re.findall(r"<tr><th scope=\"row\">Coronal angulation</th>.*?</tr>", html)[0]
    implied = m.implied_deformity["varus_deg"]
    assert "<td>10.0\N{DEGREE SIGN} varus</td>" in agreement
    assert f"<td>{abs(implied):.1f}\N{DEGREE SIGN} {'varus' if implied > 0 else 'valgus'}</td>" in (
        agreement
    )
    beta = re.findall(r"<tr><th scope=\"row\">beta_L</th>.*?</tr>", html)[0]
    assert f"{m.implied_measurements.beta_L_deg:.2f}\N{DEGREE SIGN}" in beta
    # its revision's form does not offer the readings at its mounting again: the revision
    # starts from the struts as the plan leaves them
    revise = pages.get(f"/app/plans/{plan.id}/revise").text
    assert re.search(r'name="/frame_state/strut_readings_mm/0" value=""', revise)
    # a plan without readings shows no such section
    plain = unescape(pages.get(f"/app/plans/{first['id']}").text)
    assert "How sure the correction is" in plain
    assert "Readings at mounting against the radiographs" not in plain


def test_the_preview_of_a_clinical_form_shows_the_uncertainty(
    api_and_pages: tuple[TestClient, TestClient, str], patient_ref: str
) -> None:
    api, pages, key = api_and_pages
    form = pages.get("/app/plans/new")
    posted = {**rest_of_the_form(patient_ref), **TYPED_DEFORMITY}
    posted.update(csrf_token=csrf_of(form.text), action="preview")
    answer = pages.post("/app/plans/new", data=posted)
    assert answer.status_code == 200, answer.text
    html = unescape(answer.text)
    assert "Preview (not stored)" in html and "Deformity, as given" in html
    # the API plans the same request with the same (seeded) figures
    request = forms.request_data(forms.plan_form(), posted)[0]
    plan = Plan.model_validate(api.post("/v1/plans", json=request, headers=bearer(key)).json())
    assert plan.uncertainty is not None
    figures = _figures(html)
    assert figures["residual_mm.p95"] == f"{plan.uncertainty.residual_mm.p95:.1f} mm"
    assert figures["residual_deg.p50"] == f"{plan.uncertainty.residual_deg.p50:.1f} deg"


def test_the_struts_as_mounted_are_all_six_or_none() -> None:
    spec = forms.plan_form()
    posted = {**rest_of_the_form("MRN-1"), **TYPED_DEFORMITY}
    struts = {f"/frame_state/strut_sizes/{k}": "M" for k in range(6)}
    struts.update({f"/frame_state/strut_readings_mm/{k}": f"{100 + k},5" for k in range(6)})
    data, errors, _ = forms.request_data(spec, {**posted, **struts})
    assert errors == []
    assert data["frame_state"] == {
        "strut_sizes": ["M"] * 6,
        "strut_readings_mm": [100.5, 101.5, 102.5, 103.5, 104.5, 105.5],
    }
    # one left blank: asked for at its field, and no part of the readings is sent
    struts["/frame_state/strut_readings_mm/4"] = " "
    data, own, rows = forms.request_data(spec, {**posted, **struts})
    assert "frame_state" not in data
    _, api = forms.validate(data)
    placed = forms.place_errors(spec, forms.combined(own, api, rows))
    assert placed == {
        "/frame_state/strut_readings_mm/4": ["give the size and reading of every strut"]
    }
    # none given: no readings, no error
    data, errors, _ = forms.request_data(spec, posted)
    assert errors == [] and "frame_state" not in data


def test_a_preview_with_the_struts_as_mounted_shows_how_they_agree(
    api_and_pages: tuple[TestClient, TestClient, str], patient_ref: str
) -> None:
    api, pages, key = api_and_pages
    posted = {**rest_of_the_form(patient_ref), **TYPED_DEFORMITY}
    unmounted = forms.request_data(forms.plan_form(), posted)[0]
    first = api.post("/v1/plans", json=unmounted, headers=bearer(key)).json()
    step = first["steps"][0]
    for k in range(6):
        posted[f"/frame_state/strut_sizes/{k}"] = step["strut_sizes"][k]
        # strut 3 read one graduation (0.5 mm) short of what the radiographs' pose gives
        reading = step["strut_readings_mm"][k] - (0.5 if k == 2 else 0.0)
        posted[f"/frame_state/strut_readings_mm/{k}"] = repr(reading)
    posted.update(csrf_token=csrf_of(pages.get("/app/plans/new").text), action="preview")
    answer = pages.post("/app/plans/new", data=posted)
    assert answer.status_code == 200, answer.text
    html = unescape(answer.text)
    assert "Readings at mounting against the radiographs" in html
    request = forms.request_data(forms.plan_form(), posted)[0]
    assert request["frame_state"]["strut_sizes"] == step["strut_sizes"]
    plan = Plan.model_validate(api.post("/v1/plans", json=request, headers=bearer(key)).json())
    m = plan.mounting_consistency
    assert m is not None and m.distance_mm > 0
    figures = _figures(html)
    assert figures["distance_mm"] == f"{m.distance_mm:.1f} mm"
    assert figures["angle_deg"] == f"{m.angle_deg:.1f} deg"
