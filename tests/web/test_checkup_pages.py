"""The check-up pages without a browser: recording through the form (the API's model, code,
roles and audit action), CSRF, ownership, errors at their fields, a double submit, the
check-up's page, the plan page's list and a revision from a check-up.

The plan is the real planner's, on the examples' realistic tibia; every reading posted is
computed from the stored plan.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from html.parser import HTMLParser
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from service.auth.canonical import sha256_hex
from service.db.engine import Database
from service.db.models import AuditRow, CheckupRow
from service.examples import safe_request
from service.plans.repository import PlanRepository
from service.schemas import Plan
from service.sessions import service as sessions
from service.web import csrf, forms
from tests.service.conftest import KeyMaker, bearer
from tests.web.conftest import csrf_of, signed_in

_LOCATION = r"/app/plans/{plan_id}/checkups/"


def tibia(patient: str) -> dict[str, Any]:
    """The examples' realistic tibia, no uncertainty trials (not what these tests are about)."""
    return safe_request(patient_ref=patient, uncertainty_trials=0)


@pytest.fixture
def owner_checkups() -> Callable[..., list[dict[str, Any]]]:
    """``owner_checkups(client, plan_id, key)``: the plan's check-ups as the API lists them."""

    def listed(client: TestClient, plan_id: str, key: str) -> list[dict[str, Any]]:
        answer = client.get(f"/v1/plans/{plan_id}/checkups", headers=bearer(key))
        assert answer.status_code == 200, answer.text
        items: list[dict[str, Any]] = answer.json()["items"]
        return items

    return listed


@pytest.fixture
def planned(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> tuple[TestClient, dict[str, Any], str]:
    """A clinician's signed-in client, a plan (created by an integration key through the
    API, as a hospital system does) and the integration key."""
    owner = make_key("integration")
    api = page_client(real=True)
    created = api.post("/v1/plans", json=tibia(patient_ref), headers=bearer(owner))
    assert created.status_code == 201, created.text
    return signed_in(page_client(real=True), make_key("clinician")), created.json(), owner


def day_steps(plan: dict[str, Any], day: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The last step of ``day`` and the step before it."""
    last = [s for s in plan["steps"] if s["day"] == day][-1]
    return last, plan["steps"][last["step"] - 1]


def moving_strut(plan: dict[str, Any], day: int) -> int:
    """A strut (0-5) the day's last adjustment moves by at least two graduations."""
    now, before = day_steps(plan, day)
    return next(
        k
        for k in range(6)
        if abs(now["strut_readings_mm"][k] - before["strut_readings_mm"][k]) >= 1.0
    )


def form_values(day: int, readings: list[float], **more: str) -> dict[str, str]:
    values = {f"/strut_readings_mm/{k}": f"{r:g}" for k, r in enumerate(readings)}
    return {"/day": str(day), **values, **more}


def post_checkup(
    client: TestClient, plan_id: str, values: dict[str, str], *, key: str | None = None
) -> Any:
    form = client.get(f"/app/plans/{plan_id}/checkups/new")
    assert form.status_code == 200, form.text
    data = {
        "csrf_token": csrf_of(form.text),
        "idempotency_key": key or str(uuid.uuid4()),
        **values,
    }
    return client.post(f"/app/plans/{plan_id}/checkups/new", data=data, follow_redirects=False)


def stored_checkups(database_url: str, plan_id: str) -> list[Any]:
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            return list(
                connection.execute(sa.select(CheckupRow).where(CheckupRow.plan_id == plan_id)).all()
            )
    finally:
        engine.dispose()


def plan_of(database_url: str, plan_id: str) -> Plan:
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            text = PlanRepository(session).get_json(plan_id)
    finally:
        database.dispose()
    assert text is not None
    return Plan.model_validate_json(text)


def audit_of(database_url: str, plan_id: str) -> list[Any]:
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            return list(
                connection.execute(
                    sa.select(AuditRow).where(AuditRow.plan_id == plan_id).order_by(AuditRow.seq)
                ).all()
            )
    finally:
        engine.dispose()


def test_a_checkup_with_a_strut_not_turned_is_recorded_shown_and_listed(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str
) -> None:
    client, plan, owner = planned
    now, before = day_steps(plan, 12)
    j = moving_strut(plan, 12)
    found = list(now["strut_readings_mm"])
    found[j] = before["strut_readings_mm"][j]
    answer = post_checkup(client, plan["id"], form_values(12, found))
    assert answer.status_code == 303, answer.text
    location = answer.headers["location"]
    assert location.startswith(_LOCATION.format(plan_id=plan["id"]))
    checkup_id = location.rsplit("/", 1)[1]
    # the API serves what the form stored: the same check-up, computed by the same code
    listed = client.get(f"/v1/plans/{plan['id']}/checkups", headers=bearer(owner)).json()["items"]
    assert [c["id"] for c in listed] == [checkup_id]
    assert listed[0]["off_plan_struts"] == [j + 1]
    assert listed[0]["strut_readings_mm"] == found
    assert listed[0]["prescribed_readings_mm"] == now["strut_readings_mm"]
    # audited under the API's action, with the stored report's hash
    (row,) = stored_checkups(database_url, plan["id"])
    entries = [e for e in audit_of(database_url, plan["id"]) if e.action == "checkup.create"]
    assert [(e.status, e.document_sha256) for e in entries] == [(201, sha256_hex(row.checkup_json))]
    page = client.get(location)
    assert page.status_code == 200
    read = audit_of(database_url, plan["id"])[-1]
    assert (read.action, read.status) == ("checkup.read", 200)
    assert read.document_sha256 == sha256_hex(row.checkup_json)
    text = page.text
    assert f'<tr class="off-plan" data-strut="{j + 1}">' in text
    assert text.count('class="off-plan"') == 1 and text.count('class="on-plan"') == 5
    assert "not turned" in text and "Yes, off plan" in text and "No, on plan" in text
    assert f'href="/app/plans/{plan["id"]}/revise?checkup_id={checkup_id}"' in text
    assert f"{listed[0]['distance_mm']:.1f} mm" in text
    # the plan page lists it, with a link, and offers to record another
    plan_page = client.get(f"/app/plans/{plan['id']}").text
    assert f'href="{location}">Check-up of day 12</a>' in plan_page
    assert f"&#10007; {j + 1}</span>" in plan_page
    assert f'href="/app/plans/{plan["id"]}/checkups/new">Record a check-up</a>' in plan_page
    # a plan page that shows check-ups records their listing, as the API's listing does
    last = [e.action for e in audit_of(database_url, plan["id"])][-2:]
    assert last == ["checkup.list", "plan.read"]


def test_readings_taken_before_the_days_turns_are_on_plan_against_the_day_before(
    planned: tuple[TestClient, dict[str, Any], str],
) -> None:
    """The form asks when the struts were read: the readings of the sheet's last row of day 11,
    found on day 12 before its turns, are on plan; the same readings said to be read after the
    turns are off plan on the struts day 12 moves."""
    client, plan, owner = planned
    _, before = day_steps(plan, 12)
    found = list(before["strut_readings_mm"])
    assert before["day"] == 11
    early = post_checkup(
        client, plan["id"], form_values(12, found, **{"/read": "before_adjustment"})
    )
    assert early.status_code == 303, early.text
    late = post_checkup(client, plan["id"], form_values(12, found, **{"/read": "after_adjustment"}))
    assert late.status_code == 303, late.text
    listed = client.get(f"/v1/plans/{plan['id']}/checkups", headers=bearer(owner)).json()["items"]
    by_read = {c["read"]: c for c in listed}
    assert by_read["before_adjustment"]["off_plan_struts"] == []
    assert by_read["before_adjustment"]["prescribed_readings_mm"] == found
    moved = [
        k + 1
        for k in range(6)
        # half a graduation of the generic catalogue's 0.5 mm scales
        if abs(day_steps(plan, 12)[0]["strut_readings_mm"][k] - found[k]) >= 0.25
    ]
    assert moved and by_read["after_adjustment"]["off_plan_struts"] == moved


def test_a_form_without_the_right_csrf_token_is_refused(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str
) -> None:
    client, plan, _ = planned
    now, _ = day_steps(plan, 12)
    values = form_values(12, now["strut_readings_mm"], idempotency_key="k1")
    path = f"/app/plans/{plan['id']}/checkups/new"
    missing = client.post(path, data=values, follow_redirects=False)
    wrong = client.post(
        path, data={**values, "csrf_token": csrf.token_for("another")}, follow_redirects=False
    )
    for answer in (missing, wrong):
        assert answer.status_code == 403
        assert "security token" in answer.text
    assert stored_checkups(database_url, plan["id"]) == []


def test_an_auditor_cannot_record_a_checkup(
    planned: tuple[TestClient, dict[str, Any], str],
    page_client: Callable[..., TestClient],
    make_key: KeyMaker,
    database_url: str,
) -> None:
    _, plan, _ = planned
    auditor = signed_in(page_client(), make_key("auditor"))
    now, _ = day_steps(plan, 12)
    token = csrf.token_for(auditor.cookies.get(sessions.COOKIE) or "")
    path = f"/app/plans/{plan['id']}/checkups/new"
    for answer in (
        auditor.get(path),
        auditor.post(path, data={"csrf_token": token, **form_values(12, now["strut_readings_mm"])}),
    ):
        assert answer.status_code == 403
        assert "A key of role auditor may not open this page" in answer.text
    assert stored_checkups(database_url, plan["id"]) == []


def test_an_integration_key_cannot_open_another_owners_checkup(
    planned: tuple[TestClient, dict[str, Any], str],
    page_client: Callable[..., TestClient],
    make_key: KeyMaker,
    database_url: str,
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    location = post_checkup(client, plan["id"], form_values(12, now["strut_readings_mm"]))
    checkup_path = location.headers["location"]
    # its owner's integration key sees it; another owner's gets the 404 of no plan at all
    assert signed_in(page_client(), owner).get(checkup_path).status_code == 200
    other = signed_in(page_client(), make_key("integration"))
    unknown = other.get(f"/app/plans/{uuid.uuid4()}/checkups/{uuid.uuid4()}")
    assert unknown.status_code == 404
    token = csrf.token_for(other.cookies.get(sessions.COOKIE) or "")
    for answer in (
        other.get(checkup_path),
        other.get(f"/app/plans/{plan['id']}/checkups/new"),
        other.post(
            f"/app/plans/{plan['id']}/checkups/new",
            data={"csrf_token": token, **form_values(12, now["strut_readings_mm"])},
        ),
    ):
        assert answer.status_code == 404
        assert "No such plan" in answer.text and plan["id"] not in answer.text
    assert len(stored_checkups(database_url, plan["id"])) == 1
    # a check-up of another plan is not this plan's
    assert client.get(f"/app/plans/{plan['id']}/checkups/{uuid.uuid4()}").status_code == 404


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("-500", "Input should be greater than or equal to -100"),
        ("a lot", "enter a number"),
        ("", "enter the reading of strut 3"),
    ],
)
def test_a_bad_reading_is_shown_at_its_field(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str, text: str, error: str
) -> None:
    client, plan, _ = planned
    now, _ = day_steps(plan, 12)
    values = form_values(12, now["strut_readings_mm"])
    values["/strut_readings_mm/2"] = text
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 422
    page = answer.text
    field = page.index('data-pointer="/strut_readings_mm/2"')
    end = page.index("</div>", field)
    assert f'<p class="field-error" id="f-strut_readings_mm-2-error-1">{error}' in page[field:end]
    assert page.count('class="field-error"') == 1
    assert 'aria-invalid="true"' in page[field:end]
    assert '<a href="#f-strut_readings_mm-2">Strut 3' in page  # the summary links to it
    # what was typed is kept
    assert f'value="{now["strut_readings_mm"][0]:g}"' in page
    assert stored_checkups(database_url, plan["id"]) == []


def test_readings_that_hold_no_pose_are_shown_at_the_readings(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    readings = list(now["strut_readings_mm"])
    readings[2] = -5.0  # within the scale's range, but no pose of the frame has it
    api = client.post(
        f"/v1/plans/{plan['id']}/checkups",
        json={"day": 12, "strut_readings_mm": readings},
        headers=bearer(owner),
    )
    assert api.status_code == 422
    assert api.json()["errors"][0]["pointer"] == "/strut_readings_mm"
    detail = api.json()["errors"][0]["detail"]
    answer = post_checkup(client, plan["id"], form_values(12, readings))
    assert answer.status_code == 422
    page = answer.text
    group = page.index('id="g-strut_readings_mm"')
    assert page.index(
        f'<p class="field-error" id="g-strut_readings_mm-error-1">{detail}</p>', group
    ) < page.index("</fieldset>", group)
    assert stored_checkups(database_url, plan["id"]) == []


def test_a_day_that_is_not_a_number_is_the_only_error(
    planned: tuple[TestClient, dict[str, Any], str],
) -> None:
    client, plan, _ = planned
    now, _ = day_steps(plan, 12)
    values = form_values(12, now["strut_readings_mm"], **{"/day": "twelve"})
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 422
    assert '<p class="field-error" id="f-day-error-1">enter a whole number</p>' in answer.text
    assert answer.text.count('class="field-error"') == 1


def test_neither_day_nor_date_is_the_apis_error(
    planned: tuple[TestClient, dict[str, Any], str],
) -> None:
    client, plan, _ = planned
    now, _ = day_steps(plan, 12)
    values = form_values(12, now["strut_readings_mm"])
    del values["/day"]
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 422
    assert "give the day or the date of the check-up, one of them" in answer.text


def test_a_checkup_by_date_is_the_plans_day(
    planned: tuple[TestClient, dict[str, Any], str], owner_checkups: Callable[..., Any]
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    assert now["date"] is not None  # the tibia is planned from a start date
    values = form_values(12, now["strut_readings_mm"])
    del values["/day"]
    values["/date"] = now["date"]
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 303, answer.text
    (c,) = owner_checkups(client, plan["id"], owner)
    assert (c["day"], c["date"], c["step"]) == (12, now["date"], now["step"])
    assert c["off_plan_struts"] == []
    page = client.get(answer.headers["location"]).text
    assert f"Check-up of day 12, {now['date']}" in page and "All six struts on plan" in page


def test_a_date_on_a_plan_without_dates_is_shown_at_the_date(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str
) -> None:
    request = tibia(patient_ref)
    del request["correction"]["start_date"]
    owner = make_key("integration")
    plan = page_client(real=True).post("/v1/plans", json=request, headers=bearer(owner)).json()
    now, _ = day_steps(plan, 12)
    client = signed_in(page_client(real=True), owner)
    values = form_values(12, now["strut_readings_mm"])
    del values["/day"]
    values["/date"] = "2027-03-01"
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 422
    field = answer.text.index('data-pointer="/date"')
    assert (
        '<p class="field-error" id="f-date-error-1">this plan has no dates: give the '
        "check-up&#39;s day instead</p>"
    ) in answer.text[field : answer.text.index("</div>", field)]


def test_a_double_submit_stores_one_checkup(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str
) -> None:
    client, plan, _ = planned
    now, _ = day_steps(plan, 12)
    values = form_values(12, now["strut_readings_mm"])
    first = post_checkup(client, plan["id"], values, key="same-click")
    second = post_checkup(client, plan["id"], values, key="same-click")
    assert first.status_code == second.status_code == 303
    assert first.headers["location"] == second.headers["location"]
    assert len(stored_checkups(database_url, plan["id"])) == 1
    actions = [e.action for e in audit_of(database_url, plan["id"])]
    assert actions.count("checkup.create") == 1 and actions.count("checkup.replay") == 1
    # the same key with other values stores nothing, and says why
    other = dict(values, **{"/day": "13"})
    reused = post_checkup(client, plan["id"], other, key="same-click")
    assert reused.status_code == 422
    assert "This form recorded a check-up already" in reused.text
    assert len(stored_checkups(database_url, plan["id"])) == 1
    # a new key is a new check-up
    assert post_checkup(client, plan["id"], values).status_code == 303
    assert len(stored_checkups(database_url, plan["id"])) == 2


def test_a_changed_strut_size_and_new_measurements(
    planned: tuple[TestClient, dict[str, Any], str],
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    sizes = now["strut_sizes"]
    values = form_values(
        12,
        now["strut_readings_mm"],
        **{
            "/strut_sizes/0": sizes[0],
            "deformity_kind": "paper",
            "/measurements/beta_AP_deg": "2.5",
        },
    )
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 303, answer.text
    (c,) = client.get(f"/v1/plans/{plan['id']}/checkups", headers=bearer(owner)).json()["items"]
    assert c["strut_sizes"] == sizes  # the others take the plan's sizes of the day
    assert c["residual_deformity"]["paper"]["beta_AP_deg"] == 2.5
    page = client.get(answer.headers["location"]).text
    assert "In the paper&#39;s symbols" in page and "2.5 deg" in page
    unknown = post_checkup(client, plan["id"], dict(values, **{"/strut_sizes/1": "XXL"}))
    assert unknown.status_code == 422
    assert "no strut size" in unknown.text


def test_the_deformity_left_in_clinical_words_is_stored_as_typed(
    planned: tuple[TestClient, dict[str, Any], str],
) -> None:
    client, plan, owner = planned
    form = client.get(f"/app/plans/{plan['id']}/checkups/new").text
    # the clinical block is the one offered, with the limb and ring the plan names
    assert 'name="deformity_kind" value="clinical" checked' in form
    assert '<option value="right" selected>' in form
    now, _ = day_steps(plan, 12)
    # 5 deg of varus and 2 mm of lateral displacement left, as the surgeon reads the films
    values = form_values(
        12,
        now["strut_readings_mm"],
        **{
            "deformity_kind": "clinical",
            "/deformity/side": "right",
            "/deformity/bone": "tibia",
            "/deformity/a1_direction": "anterior",
            "/deformity/coronal_angulation/deg": "5",
            "/deformity/coronal_angulation/type": "varus",
            "/deformity/coronal_translation/mm": "2",
            "/deformity/coronal_translation/type": "lateral",
            # a paper field posted too is not read: the clinical block was chosen
            "/measurements/beta_AP_deg": "7",
        },
    )
    answer = post_checkup(client, plan["id"], values)
    assert answer.status_code == 303, answer.text
    (c,) = client.get(f"/v1/plans/{plan['id']}/checkups", headers=bearer(owner)).json()["items"]
    clinical = c["residual_deformity"]["clinical"]
    assert clinical["varus_deg"] == 5 and clinical["medial_translation_mm"] == -2
    assert [v for k, v in clinical.items() if k not in ("varus_deg", "medial_translation_mm")] == [
        0
    ] * 4
    # a right tibia with A1 anterior (docs/conventions.md): varus is beta_L negative (the
    # axis leans medially, -y), lateral displacement e_y positive; nothing on the AP view
    paper = c["residual_deformity"]["paper"]
    assert paper["beta_L_deg"] == pytest.approx(-5.0, abs=1e-9)
    assert paper["e_y_mm"] == pytest.approx(2.0, abs=1e-9)
    assert paper["beta_AP_deg"] == pytest.approx(0.0, abs=1e-9)
    page = client.get(answer.headers["location"]).text
    assert "5.0\N{DEGREE SIGN} varus" in page and "2.0 mm lateral" in page
    assert "-0.0" not in page and "procurvatum -" not in page and "varus -" not in page


def test_a_revision_from_a_checkup_starts_at_its_readings_on_its_day(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str, patient_ref: str
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    readings = now["strut_readings_mm"]
    location = post_checkup(client, plan["id"], form_values(12, readings)).headers["location"]
    checkup_id = location.rsplit("/", 1)[1]
    form = client.get(f"/app/plans/{plan['id']}/revise?checkup_id={checkup_id}")
    assert form.status_code == 200
    assert "found at the" in form.text and "check-up of day 12" in form.text
    action = f'action="/app/plans/{plan["id"]}/revise?checkup_id={checkup_id}"'
    assert action in form.text
    # the new radiographs: what a plan mounted at the day's readings implies (the API's own
    # mounting check); the planning form takes them in the paper's symbols
    probe = tibia(patient_ref)
    probe["frame_state"] = {"strut_sizes": now["strut_sizes"], "strut_readings_mm": readings}
    probe["correction"] = {"uncertainty_trials": 0, "overrides": ["measurement_mismatch"]}
    implied = client.post("/v1/plans", json=probe, headers=bearer(owner)).json()
    request = tibia(patient_ref)
    del request["deformity"]
    request["measurements"].update(implied["mounting_consistency"]["implied_measurements"])
    request["correction"] = {"uncertainty_trials": 0}
    values = forms.form_values(request)
    values.update(csrf_token=csrf_of(form.text), action="create", idempotency_key="rev")
    created = client.post(
        f"/app/plans/{plan['id']}/revise?checkup_id={checkup_id}",
        data=values,
        follow_redirects=False,
    )
    assert created.status_code == 303, created.text
    child_id = created.headers["location"].rsplit("/", 1)[1]
    child = plan_of(database_url, child_id)  # the clinician's plan: not the owner key's
    assert child.parent_id == plan["id"]
    assert child.steps[0].strut_readings_mm == readings
    assert child.steps[1].day == 13
    missing = client.get(f"/app/plans/{plan['id']}/revise?checkup_id={uuid.uuid4()}")
    assert missing.status_code == 404 and "No such check-up" in missing.text


class _FormValues(HTMLParser):
    """What a browser posts of a page's form as served: each input's value (checked boxes
    and radios only), each select's selected option, each textarea's text."""

    def __init__(self) -> None:
        super().__init__()
        self.values: dict[str, str] = {}
        self._select: str | None = None
        self._textarea: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        name = a.get("name")
        if tag == "input" and name:
            if a.get("type") in ("checkbox", "radio") and "checked" not in a:
                return
            if a.get("type") not in ("submit", "button"):
                self.values[name] = a.get("value", "on")
        elif tag == "select" and name:
            self._select = name
        elif tag == "option" and self._select is not None:
            if "selected" in a or self._select not in self.values:
                self.values[self._select] = a.get("value", "")
        elif tag == "textarea" and name:
            self._textarea = name
            self.values[name] = ""

    def handle_endtag(self, tag: str) -> None:
        if tag == "select":
            self._select = None
        elif tag == "textarea":
            self._textarea = None

    def handle_data(self, data: str) -> None:
        if self._textarea is not None:
            self.values[self._textarea] += data


def test_the_revision_form_from_a_checkup_plans_as_pre_filled(
    planned: tuple[TestClient, dict[str, Any], str], database_url: str
) -> None:
    client, plan, owner = planned
    now, _ = day_steps(plan, 12)
    readings = now["strut_readings_mm"]
    location = post_checkup(client, plan["id"], form_values(12, readings)).headers["location"]
    checkup_id = location.rsplit("/", 1)[1]
    (c,) = client.get(f"/v1/plans/{plan['id']}/checkups", headers=bearer(owner)).json()["items"]
    form = client.get(f"/app/plans/{plan['id']}/revise?checkup_id={checkup_id}")
    parsed = _FormValues()
    parsed.feed(form.text)
    values = parsed.values
    # pre-filled with the deformity the check-up's readings hold, not the parent's
    varus = c["deformity_left"]["clinical"]["varus_deg"]
    assert values["/deformity/coronal_angulation/deg"] == f"{round(abs(varus), 2):g}"
    values.update(action="create", idempotency_key="as-filled")
    created = client.post(
        f"/app/plans/{plan['id']}/revise?checkup_id={checkup_id}",
        data=values,
        follow_redirects=False,
    )
    assert created.status_code == 303, created.text
    child = plan_of(database_url, created.headers["location"].rsplit("/", 1)[1])
    assert child.steps[0].strut_readings_mm == readings
    assert child.steps[1].day == 13


def test_the_pages_prescription_is_the_apis_check_ups_included(
    planned: tuple[TestClient, dict[str, Any]], database_url: str
) -> None:
    client, plan, owner = planned
    now, before = day_steps(plan, 12)
    found = list(now["strut_readings_mm"])
    k = moving_strut(plan, 12)
    found[k] = before["strut_readings_mm"][k]
    assert post_checkup(client, plan["id"], form_values(12, found)).status_code == 303
    for suffix, api in (("pdf", "schedule.pdf"), ("html", "schedule.html")):
        page = client.get(f"/app/plans/{plan['id']}/prescription.{suffix}")
        served = client.get(f"/v1/plans/{plan['id']}/{api}", headers=bearer(owner))
        assert page.status_code == served.status_code == 200
        assert page.content == served.content, suffix
        assert page.headers["content-type"] == served.headers["content-type"]
    assert f"off plan: strut {k + 1}" in page.text  # the check-up is on both
