"""The clinic's calendar through the API: visits on the clinic's weekdays (the request's, else
the settings'), strut changes made by the clinic at a visit unless the patient may, an
end-of-correction visit and the sheet's stop line."""

from __future__ import annotations

import datetime as dt
from typing import Any

from service.examples import clinic_tibia_request, safe_request
from service.settings import Settings

#: Python's weekday numbers of the names the API takes.
NUMBER = {"mon": 0, "tue": 1, "wed": 2, "thu": 3, "fri": 4, "sat": 5, "sun": 6}


def _visit_weekdays(plan: dict[str, Any]) -> set[int]:
    return {dt.date.fromisoformat(v["date"]).weekday() for v in plan["schedule"]["visits"]}


def test_visits_fall_on_the_requests_clinic_days(make_client: Any, settings: Any) -> None:
    client = make_client(settings, real=True)
    request = clinic_tibia_request(patient_ref="MRN-visits")
    request["clinic"]["weekdays"] = ["mon", "wed"]
    request["correction"]["uncertainty_trials"] = 0
    plan = client.post("/v1/plans", json=request).json()
    visits = plan["schedule"]["visits"]
    assert plan["schedule"]["clinic_weekdays"] == ["mon", "wed"]
    assert _visit_weekdays(plan) <= {0, 2}
    (end,) = [v for v in visits if "end_of_correction" in v["reasons"]]
    last = plan["steps"][-1]
    assert last["day"] <= end["day"] < last["day"] + 7
    checkup_days = [s["day"] for s in plan["steps"] if s["checkup"]]
    assert checkup_days == [v["day"] for v in visits if "checkup" in v["reasons"]]
    sheet = " ".join(client.get(f"/v1/plans/{plan['id']}/schedule?format=html").text.split())
    assert sheet.count("STOP TURNING AFTER THIS ROW") == 1
    end_date = dt.date.fromisoformat(end["date"])
    assert (
        f"STOP TURNING AFTER THIS ROW: adjustment {last['step']} is the last of the correction. "
        f"Come to the clinic on day {end['day']}, {end_date:%a} {end_date.day} {end_date:%b %Y}."
    ) in sheet


def test_the_settings_clinic_days_apply_without_the_requests(
    make_client: Any, database_url: str, tmp_path: Any
) -> None:
    settings = Settings(
        database_url=database_url, data_dir=tmp_path, auth="off", clinic_weekdays=["tue"]
    )
    client = make_client(settings, real=True)
    request = safe_request(patient_ref="MRN-visits-tue", uncertainty_trials=0)
    request["correction"].update(start_date="2027-03-01", checkup_every_days=7)
    plan = client.post("/v1/plans", json=request).json()
    assert plan["schedule"]["clinic_weekdays"] == ["tue"]
    assert _visit_weekdays(plan) == {NUMBER["tue"]}


def test_strut_changes_are_the_clinics_unless_the_patient_may(
    make_client: Any, settings: Any
) -> None:
    client = make_client(settings, real=True)
    request = safe_request(patient_ref="MRN-visits-struts", uncertainty_trials=0)
    request["correction"].update(start_date="2027-03-01", checkup_every_days=7)
    # ends overlapping 15 mm at mounting, turning about the centre: its struts pass a size
    request["measurements"]["bone_end_gap_mm"] = -15
    request["deformity"]["hinge"] = "centre"
    plan = client.post("/v1/plans", json=request).json()
    assert plan["strut_changes"], "the example changes a strut"
    change_days = {v["day"] for v in plan["schedule"]["visits"] if "strut_change" in v["reasons"]}
    for c in plan["strut_changes"]:
        assert c["day"] in change_days
        assert c["instruction"].startswith(f"At the clinic visit of day {c['day']}")
    request["correction"]["patient_changes_struts"] = True
    own = client.post("/v1/plans", json=request).json()
    for c in own["strut_changes"]:
        assert c["instruction"].startswith(f"On day {c['day']}")
    sheet = client.get(f"/v1/plans/{own['id']}/schedule?format=html").text
    assert "Do not change struts yourself" not in sheet and "Change one strut at a time" in sheet
