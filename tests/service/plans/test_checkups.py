"""Check-ups, with the real planner: the day's prescribed readings are on plan, each slip is
named for its strut, and a revision from a check-up starts at its readings on its day."""

from __future__ import annotations

import copy
import datetime as dt
from typing import Any

import pytest

from service.examples import safe_request
from service.plans.service import plan_content

#: The realistic right tibia of the examples (170 mm rings, 10 deg varus, 15 mm short), no
#: uncertainty (it is not what these tests are about).
TIBIA: dict[str, Any] = safe_request(patient_ref="MRN-checkups", uncertainty_trials=0)


@pytest.fixture
def plan(make_client: Any, settings: Any) -> tuple[Any, dict[str, Any]]:
    client = make_client(settings, real=True)
    created = client.post("/v1/plans", json=TIBIA)
    assert created.status_code == 201, created.text
    return client, created.json()


def _day(plan: dict[str, Any], day: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The last step of ``day`` and the step before it (computed here from the plan)."""
    last = [s for s in plan["steps"] if s["day"] == day][-1]
    return last, plan["steps"][last["step"] - 1]


def test_the_prescribed_readings_are_on_plan(plan: tuple[Any, dict[str, Any]]) -> None:
    client, p = plan
    step, _ = _day(p, 12)
    r = client.post(
        f"/v1/plans/{p['id']}/checkups",
        json={"day": 12, "strut_readings_mm": step["strut_readings_mm"]},
    )
    assert r.status_code == 201, r.text
    c = r.json()
    assert c["off_plan_struts"] == [] and c["likely_causes"] == []
    assert c["step"] == step["step"]
    assert c["prescribed_readings_mm"] == step["strut_readings_mm"]
    # The set readings hold the frame within the rounding the plan itself reports.
    assert c["distance_mm"] <= step["rounding_error_mm"] + 1e-6
    listed = client.get(f"/v1/plans/{p['id']}/checkups").json()["items"]
    assert [x["id"] for x in listed] == [c["id"]]


def test_a_reading_between_the_marks_is_accepted_and_warned(
    plan: tuple[Any, dict[str, Any]],
) -> None:
    """A strut read 0.2 mm past its mark (read between the marks of its scale) is taken as
    given: the check-up is recorded, names that strut, and the others (on their marks) not."""
    client, p = plan
    step, _ = _day(p, 12)
    sizes = {s["name"]: s["graduation_mm"] for s in p["strut_sizes"]}
    readings = list(step["strut_readings_mm"])
    readings[2] = round(readings[2] + 0.2, 1)
    assert 0.2 < sizes[step["strut_sizes"][2]]  # strictly between two marks
    r = client.post(
        f"/v1/plans/{p['id']}/checkups", json={"day": 12, "strut_readings_mm": readings}
    )
    assert r.status_code == 201, r.text
    c = r.json()
    assert c["readings_between_graduations"] == [3]
    assert c["strut_readings_mm"] == readings
    on_marks = client.post(
        f"/v1/plans/{p['id']}/checkups",
        json={"day": 12, "strut_readings_mm": step["strut_readings_mm"]},
    )
    assert on_marks.json()["readings_between_graduations"] == []


def _one_graduation_step(plan: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any], int]:
    """A step that moves a strut by exactly one graduation (0.5 mm on the generic catalogue),
    the step before it and that strut (0-based), found by reading the plan."""
    sizes = {s["name"]: s["graduation_mm"] for s in plan["strut_sizes"]}
    steps = plan["steps"]
    for now, prev in zip(steps[2:], steps[1:-1], strict=True):
        for j in range(6):
            g = sizes[now["strut_sizes"][j]]
            same = now["strut_sizes"][j] == prev["strut_sizes"][j]
            delta = now["strut_readings_mm"][j] - prev["strut_readings_mm"][j]
            if same and abs(abs(delta) - g) < 1e-9:
                return now, prev, j
    raise AssertionError("no step moves a strut by one graduation")


@pytest.mark.parametrize("slip", ["not_turned", "turned_wrong_way", "turned_twice", "exchanged"])
def test_each_slip_of_one_graduation_is_named_for_its_strut_only(
    plan: tuple[Any, dict[str, Any]], slip: str
) -> None:
    client, p = plan
    step, before, j = _one_graduation_step(p)
    now, prev = step["strut_readings_mm"], before["strut_readings_mm"]
    change = now[j] - prev[j]  # one graduation, either sign
    found = list(now)
    if slip == "not_turned":
        found[j] = prev[j]
    elif slip == "turned_wrong_way":
        found[j] = prev[j] - change
    elif slip == "turned_twice":
        found[j] = prev[j] + 2 * change
    else:
        # Two struts whose prescribed readings differ by the least that is off plan.
        k = min(
            (k for k in range(6) if k != j and abs(now[k] - now[j]) >= 0.5 - 1e-9),
            key=lambda k: abs(now[k] - now[j]),
        )
        found[j], found[k] = now[k], now[j]
    r = client.post(
        f"/v1/plans/{p['id']}/checkups", json={"day": step["day"], "strut_readings_mm": found}
    )
    assert r.status_code == 201, r.text
    c = r.json()
    named = {f["strut"]: f["cause"] for f in c["struts"] if f["cause"] is not None}
    if slip == "exchanged":
        assert named == {j + 1: "exchanged", k + 1: "exchanged"}
        assert sorted(c["off_plan_struts"]) == sorted([j + 1, k + 1])
    else:
        assert named == {j + 1: slip}
        assert c["off_plan_struts"] == [j + 1]
        assert len(c["likely_causes"]) == 1 and f"strut {j + 1} " in c["likely_causes"][0]
    if slip == "not_turned":
        assert c["struts"][j]["missed_adjustments"] == 1
        assert "not turned for 1 adjustment" in c["likely_causes"][0]


def test_readings_before_the_days_adjustment_are_on_plan_against_the_day_before(
    plan: tuple[Any, dict[str, Any]],
) -> None:
    client, p = plan
    day = 12
    yesterday, _ = _day(p, day - 1)
    today, _ = _day(p, day)
    assert today["strut_readings_mm"] != yesterday["strut_readings_mm"]
    body = {"day": day, "strut_readings_mm": yesterday["strut_readings_mm"]}
    before = client.post(
        f"/v1/plans/{p['id']}/checkups", json={**body, "read": "before_adjustment"}
    ).json()
    assert before["off_plan_struts"] == [] and before["likely_causes"] == []
    assert before["step"] == yesterday["step"] and before["read"] == "before_adjustment"
    # The same readings said to be taken after the day's adjustment: every strut the day
    # moves looks not turned for the day's one adjustment.
    after = client.post(f"/v1/plans/{p['id']}/checkups", json=body).json()
    moved = [
        j + 1
        for j in range(6)
        if abs(today["strut_readings_mm"][j] - yesterday["strut_readings_mm"][j]) >= 0.5 - 1e-9
    ]
    assert after["off_plan_struts"] == moved
    assert {f["strut"]: f["missed_adjustments"] for f in after["struts"] if f["off_plan"]} == {
        s: 1 for s in moved
    }
    assert "record the check-up as read before_adjustment" in after["likely_causes"][-1]


def _deformity_request(d: dict[str, float]) -> dict[str, Any]:
    """The request's clinical deformity of the signed components ``d`` (right tibia, A1
    anterior, as TIBIA)."""
    pairs = {
        "coronal_angulation": ("varus_deg", "deg", "varus", "valgus"),
        "sagittal_angulation": ("procurvatum_deg", "deg", "procurvatum", "recurvatum"),
        "axial_rotation": ("internal_rotation_deg", "deg", "internal", "external"),
        "coronal_translation": ("medial_translation_mm", "mm", "medial", "lateral"),
        "sagittal_translation": ("anterior_translation_mm", "mm", "anterior", "posterior"),
        "axial_translation": ("short_mm", "mm", "short", "long"),
    }
    out: dict[str, Any] = {"side": "right", "bone": "tibia", "a1_direction": "anterior"}
    for part, (key, unit, positive, negative) in pairs.items():
        out[part] = {unit: abs(d[key]), "type": positive if d[key] >= 0 else negative}
    return out


def test_a_revision_from_a_check_up_starts_at_its_readings_on_its_day(
    make_client: Any, settings: Any, plan: tuple[Any, dict[str, Any]]
) -> None:
    _, p = plan
    starts: list[Any] = []

    def recording_planner(*args: Any, **kwargs: Any) -> Any:
        starts.append(kwargs.get("start"))
        return plan_content(*args, **kwargs)

    client = make_client(settings, planner=recording_planner)
    step, _ = _day(p, 12)
    readings = step["strut_readings_mm"]
    c = client.post(
        f"/v1/plans/{p['id']}/checkups", json={"day": 12, "strut_readings_mm": readings}
    ).json()
    # The deformity the frame has at day 12, read off a plan mounted at those readings: the
    # check-up computes the same (independently, through the frame-state path).
    probe = copy.deepcopy(TIBIA)
    probe["frame_state"] = {"strut_sizes": step["strut_sizes"], "strut_readings_mm": readings}
    probe["correction"] = {"uncertainty_trials": 0, "overrides": ["measurement_mismatch"]}
    implied = client.post("/v1/plans", json=probe).json()["mounting_consistency"]
    left = c["deformity_left"]["clinical"]
    for key, value in implied["implied_deformity"].items():
        assert left[key] == pytest.approx(value, abs=1e-6)
    # The parent's own request is refused, naming the check-up's readings and what agrees.
    parents = copy.deepcopy(TIBIA)
    del parents["correction"]["start_date"]  # the day after the check-up, by default
    refused = client.post(f"/v1/plans/{p['id']}/revisions?checkup_id={c['id']}", json=parents)
    assert refused.status_code == 422 and refused.json()["code"] == "revision_mismatch"
    problem = refused.json()
    assert problem["errors"][0]["pointer"] == "/deformity"
    detail = problem["errors"][0]["detail"]
    assert "check-up of day 12" in detail and f"{readings[0]:g}" in detail
    assert f"{abs(left['varus_deg']):.1f} deg varus" in detail
    # The deformity left, as the check-up gives it, plans.
    revision = copy.deepcopy(TIBIA)
    revision["deformity"] = _deformity_request(left)
    revision["correction"] = {"uncertainty_trials": 0}
    r = client.post(f"/v1/plans/{p['id']}/revisions?checkup_id={c['id']}", json=revision)
    assert r.status_code == 201, r.text
    v = r.json()
    assert v["steps"][0]["strut_readings_mm"] == readings
    assert v["steps"][1]["day"] == 13
    assert [w["code"] for w in v["warnings"] if w["code"].startswith("revision")] == []
    assert [s is not None and s.last_day == 12 for s in starts] == [False, True, True]
    # Its sheet: rows in the course's days, the day it continues on, step 0 as read.
    sheet = " ".join(client.get(f"/v1/plans/{v['id']}/schedule?format=html").text.split())
    day_13 = dt.date.fromisoformat(c["date"]) + dt.timedelta(days=1)
    assert v["steps"][1]["date"] == day_13.isoformat()
    assert f"continues on day 13, {day_13:%a} {day_13.day} {day_13:%b %Y}" in sheet
    assert "Step 0 is read at the check-up of day 12" in sheet
    assert "Day 1 is" not in sheet and "PROVISIONAL" not in sheet
    other = client.post(f"/v1/plans/{p['id']}/revisions?checkup_id=nope", json=revision)
    assert other.status_code == 404 and other.json()["code"] == "checkup_not_found"


def test_the_prescription_lists_the_check_ups(plan: tuple[Any, dict[str, Any]]) -> None:
    client, p = plan
    step, before = _day(p, 12)
    found = list(step["strut_readings_mm"])
    moving = next(j for j in range(6) if abs(found[j] - before["strut_readings_mm"][j]) >= 1.0)
    found[moving] = before["strut_readings_mm"][moving]
    client.post(f"/v1/plans/{p['id']}/checkups", json={"day": 12, "strut_readings_mm": found})
    page = client.get(f"/v1/plans/{p['id']}/schedule", headers={"Accept": "text/html"}).text
    assert "Check-ups" in page and f"off plan: strut {moving + 1}" in page
