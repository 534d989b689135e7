"""``plan_bundle``: what the Bundle of a plan holds, element by element (docs/fhir.md)."""

from __future__ import annotations

import datetime as dt
import json
import uuid
from collections import Counter
from collections.abc import Iterator
from functools import cache
from typing import Any

import pytest
from fhir.resources.R4B.bundle import Bundle

from service.examples import paper_example_request
from service.fhir import codes, plan_bundle
from service.schemas import Plan
from tests.fhir.helpers import MRN_SYSTEM, PAPER_OVERRIDES, SHA, make_plan, tibia_request

UCUM = "http://unitsofmeasure.org"


@cache
def _dated_plan() -> Plan:
    """Example 2, 20 adjustments, two a day from 2027-01-04: a strut exchange and a warning."""
    return make_plan(
        paper_example_request(
            2,
            patient_ref="MRN-0042",
            correction={
                "steps": 20,
                "start_date": "2027-01-04",
                "adjustments_per_day": 2,
                "overrides": PAPER_OVERRIDES,
            },
        )
    )


@cache
def _undated_plan() -> Plan:
    return make_plan(
        paper_example_request(
            2,
            patient_ref="MRN-0042",
            correction={"steps": 15, "adjustments_per_day": 2, "overrides": PAPER_OVERRIDES},
        )
    )


def _bundle(
    plan: Plan, *, key: str | None = "key-7", today: dt.date | None = None
) -> dict[str, Any]:
    bundle = plan_bundle(
        plan,
        patient_identifier_system=MRN_SYSTEM,
        created_by_key_id=key,
        document_sha256=SHA,
        today=today or dt.date(2027, 1, 1),
    )
    text = bundle.model_dump_json()
    Bundle.model_validate_json(text)
    loaded: dict[str, Any] = json.loads(text)
    return loaded


def _resources(bundle: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    return [e["resource"] for e in bundle["entry"] if e["resource"]["resourceType"] == kind]


def _code(concept: dict[str, Any], system: str) -> str:
    return next(c["code"] for c in concept["coding"] if c["system"] == system)


def _references(value: Any) -> Iterator[dict[str, Any]]:
    if isinstance(value, dict):
        if "reference" in value and isinstance(value["reference"], str):
            yield value
        for item in value.values():
            yield from _references(item)
    elif isinstance(value, list):
        for item in value:
            yield from _references(item)


def _ext(element: dict[str, Any], url: str) -> list[dict[str, Any]]:
    subs: list[dict[str, Any]] = next(e for e in element["extension"] if e["url"] == url)[
        "extension"
    ]
    return subs


def test_the_plan_has_what_it_needs_for_these_checks() -> None:
    plan = _dated_plan()
    assert plan.strut_changes and plan.warnings and plan.schedule.adjustments_per_day == 2


def test_entries_types_and_full_urls() -> None:
    plan = _dated_plan()
    bundle = _bundle(plan)
    assert bundle["type"] == "collection"
    kinds = Counter(e["resource"]["resourceType"] for e in bundle["entry"])
    given = sum(v is not None for v in plan.request.measurements.model_dump().values())
    figures = 3 * (plan.uncertainty is not None) + (plan.paper_measurements is not None)
    assert kinds == {
        "CarePlan": 1,
        "ServiceRequest": 1,
        "Observation": given + 1 + figures,
        "Device": 3 + 6 + 1,
        "Provenance": 1,
    }
    assert bundle["entry"][0]["fullUrl"] == f"urn:uuid:{plan.id}"
    urls = [e["fullUrl"] for e in bundle["entry"]]
    assert len(set(urls)) == len(urls)
    for url in urls:
        assert url.startswith("urn:uuid:") and str(uuid.UUID(url[9:])) == url[9:]


def test_every_reference_resolves_to_an_entry_of_its_type() -> None:
    bundle = _bundle(_dated_plan())
    kind_of = {e["fullUrl"]: e["resource"]["resourceType"] for e in bundle["entry"]}
    refs = list(_references(bundle))
    assert len(refs) > 20
    for ref in refs:
        assert kind_of[ref["reference"]] == ref["type"]


def test_the_same_plan_gives_the_same_bundle() -> None:
    assert _bundle(_dated_plan()) == _bundle(_dated_plan())


def test_care_plan() -> None:
    plan = _dated_plan()
    care = _resources(_bundle(plan), "CarePlan")[0]
    assert care["status"] == "active" and care["intent"] == "plan"
    assert care["subject"] == {
        "type": "Patient",
        "identifier": {"system": MRN_SYSTEM, "value": "MRN-0042"},
    }
    assert care["period"] == {"start": "2027-01-04", "end": "2027-01-13"}
    assert care["identifier"] == [{"system": "urn:ietf:rfc:3986", "value": f"urn:uuid:{plan.id}"}]
    assert plan.overrides
    assert care["extension"] == [
        {"url": codes.EXT_REVISION, "valueInteger": 1},
        *({"url": codes.EXT_OVERRIDE, "valueCode": name} for name in plan.overrides),
    ]
    assert "replaces" not in care
    assert dt.datetime.fromisoformat(care["created"]) == plan.created_at
    notes = [n["text"] for n in care["note"]]
    n = len(plan.overrides)
    assert [t.split(":")[0] for t in notes[:n]] == [f"Override {o}" for o in plan.overrides]
    assert notes[n:] == [f"Warning {w.code}: {w.message}" for w in plan.warnings]


@pytest.mark.parametrize(
    ("today", "status"),
    [
        (dt.date(2027, 1, 13), "active"),
        (dt.date(2027, 1, 14), "completed"),
        (dt.date(2020, 1, 1), "active"),
    ],
)
def test_care_plan_status_follows_the_last_adjustment_date(today: dt.date, status: str) -> None:
    assert _resources(_bundle(_dated_plan(), today=today), "CarePlan")[0]["status"] == status


def test_an_undated_plan_is_active_and_scheduled_by_day() -> None:
    plan = _undated_plan()
    care = _resources(_bundle(plan, today=dt.date(9999, 1, 1)), "CarePlan")[0]
    assert care["status"] == "active" and "period" not in care
    details = [a["detail"] for a in care["activity"]]
    assert all("scheduledPeriod" not in d for d in details)
    strings = [
        d["scheduledString"]
        for d in details
        if _code(d["code"], codes.FIXATOR_SYSTEM) == "strut_adjustment"
    ]
    assert strings[:3] == [
        "day 1, adjustment 1 of 2",
        "day 1, adjustment 2 of 2",
        "day 2, adjustment 1 of 2",
    ]
    change = plan.strut_changes[0]
    assert f"day {change.day}, before adjustment {change.step}" in [
        d["scheduledString"] for d in details
    ]


def test_one_activity_per_step_and_per_strut_exchange() -> None:
    plan = _dated_plan()
    activities = _resources(_bundle(plan), "CarePlan")[0]["activity"]
    details = [a["detail"] for a in activities]
    kinds = [_code(d["code"], codes.FIXATOR_SYSTEM) for d in details]
    assert kinds.count("frame_mounting") == 1 and kinds[0] == "frame_mounting"
    assert kinds.count("strut_adjustment") == plan.schedule.adjustments
    assert kinds.count("strut_change") == len(plan.strut_changes)
    settings = [d for d, k in zip(details, kinds, strict=True) if k != "strut_change"]
    for step, detail in zip(plan.steps, settings, strict=True):
        subs = _ext(detail, codes.EXT_STRUT_SETTING)
        values = {s["url"]: s for s in subs}
        assert values["step"]["valueInteger"] == step.step
        assert (
            values["day"]["valueInteger"] == step.day
            and values["slot"]["valueInteger"] == step.slot
        )
        readings = [s["valueQuantity"] for s in subs if s["url"] == "reading"]
        assert [q["value"] for q in readings] == step.strut_readings_mm
        assert {(q["unit"], q["system"], q["code"]) for q in readings} == {("mm", UCUM, "mm")}
        assert [s["valueString"] for s in subs if s["url"] == "size"] == step.strut_sizes
        assert detail["status"] == "scheduled"
        if step.step:
            day = step.date.isoformat() if step.date else None
            assert detail["scheduledPeriod"] == {"start": day, "end": day}
        else:
            assert detail["scheduledString"] == "at mounting"


def test_a_strut_exchange_comes_before_the_adjustment_it_precedes() -> None:
    plan = _dated_plan()
    change = plan.strut_changes[0]
    details = [a["detail"] for a in _resources(_bundle(plan), "CarePlan")[0]["activity"]]
    at = next(i for i, d in enumerate(details) if d["description"] == change.instruction)
    following = {s["url"]: s for s in _ext(details[at + 1], codes.EXT_STRUT_SETTING)}
    assert following["step"]["valueInteger"] == change.step
    subs = {s["url"]: s for s in _ext(details[at], codes.EXT_STRUT_CHANGE)}
    assert subs["strut"]["valueInteger"] == change.strut
    assert subs["from_size"]["valueString"] == change.from_size
    assert subs["to_size"]["valueString"] == change.to_size
    assert subs["set_reading"]["valueQuantity"]["value"] == change.set_reading_mm
    day = change.date.isoformat() if change.date else None
    assert details[at]["scheduledPeriod"] == {"start": day, "end": day}


def test_a_revision_replaces_its_parent() -> None:
    parent = make_plan(
        paper_example_request(
            1,
            patient_ref="MRN-0042",
            correction={"steps": 10, "start_date": "2027-03-01", "overrides": PAPER_OVERRIDES},
        )
    )
    child = make_plan(
        paper_example_request(
            2, patient_ref="MRN-0042", correction={"steps": 12, "overrides": PAPER_OVERRIDES}
        ),
        parent=parent,
    )
    care = _resources(_bundle(child), "CarePlan")[0]
    assert care["replaces"][0]["identifier"]["value"] == f"urn:uuid:{parent.id}"
    assert care["extension"][0] == {"url": codes.EXT_REVISION, "valueInteger": 2}


def test_observations_one_per_measurement_with_ucum_units() -> None:
    plan = _dated_plan()
    observations = _resources(_bundle(plan), "Observation")
    case = [o for o in observations if o["code"]["coding"][0]["code"] == codes.MOUNTING_CASE]
    assert len(case) == 1
    assert case[0]["valueCodeableConcept"]["coding"][0]["system"] == codes.MOUNTING_CASE_SYSTEM
    assert case[0]["valueCodeableConcept"]["coding"][0]["code"] == "2"
    measured = {
        _code(o["code"], codes.MEASUREMENT_SYSTEM): o["valueQuantity"]
        for o in observations
        if o["code"]["coding"][0]["system"] == codes.MEASUREMENT_SYSTEM
    }
    given = {k: v for k, v in plan.request.measurements.model_dump().items() if v is not None}
    assert {codes.MEASUREMENT_CODES[k][0] for k in measured} == set(given)
    assert measured["b"] == {"value": 120.0, "unit": "mm", "system": UCUM, "code": "mm"}
    assert measured["beta_AP"] == {"value": 28.34, "unit": "deg", "system": UCUM, "code": "deg"}
    assert all(
        o["status"] == "final" and o["subject"]["identifier"]["value"] == "MRN-0042"
        for o in observations
    )


def test_devices_frame_rings_struts_and_software() -> None:
    plan = _dated_plan()
    devices = _resources(_bundle(plan), "Device")
    by_kind: dict[str, list[dict[str, Any]]] = {}
    for device in devices:
        by_kind.setdefault(_code(device["type"], codes.FIXATOR_SYSTEM), []).append(device)
    assert {k: len(v) for k, v in by_kind.items()} == {
        "hexapod_frame": 1,
        "proximal_ring": 1,
        "distal_ring": 1,
        "strut": 6,
        "software": 1,
    }
    sides = by_kind["proximal_ring"][0]["property"][0]
    assert _code(sides["type"], codes.FIXATOR_SYSTEM) == "ring_sides"
    assert [q["value"] for q in sides["valueQuantity"]] == [100.0, 100.0, 100.0]
    for number, strut in enumerate(by_kind["strut"], start=1):
        assert strut["deviceName"][0]["name"] == f"Strut {number}"
        assert strut["modelNumber"] == plan.steps[0].strut_sizes[number - 1]
        props = {_code(p["type"], codes.FIXATOR_SYSTEM): p for p in strut["property"]}
        size = next(s for s in plan.strut_sizes if s.name == strut["modelNumber"])
        assert props["strut_number"]["valueQuantity"][0]["value"] == number
        assert props["min_length"]["valueQuantity"][0]["value"] == size.min_length_mm
        assert props["max_length"]["valueQuantity"][0]["value"] == size.max_length_mm
        assert props["strut_size"]["valueCode"][0]["text"] == size.name
    assert by_kind["software"][0]["version"] == [{"value": plan.software_version}]


def test_provenance() -> None:
    plan = _dated_plan()
    bundle = _bundle(plan)
    provenance = _resources(bundle, "Provenance")[0]
    software = next(
        e["fullUrl"] for e in bundle["entry"] if e["resource"].get("version") is not None
    )
    assert provenance["target"] == [{"reference": f"urn:uuid:{plan.id}", "type": "CarePlan"}]
    assert dt.datetime.fromisoformat(provenance["recorded"]) == plan.created_at
    assistant, enterer = provenance["agent"]
    assert assistant["type"]["coding"][0]["code"] == "assembler"
    assert assistant["who"]["reference"] == software
    assert assistant["who"]["display"] == f"gsfixator {plan.software_version}"
    assert enterer["type"]["coding"][0]["code"] == "enterer"
    assert enterer["who"]["identifier"] == {"system": codes.API_KEY_SYSTEM, "value": "key-7"}
    (entity,) = provenance["entity"]
    assert entity["role"] == "source"
    assert entity["what"]["identifier"]["value"] == f"urn:uuid:{plan.id}"
    assert entity["extension"] == [{"url": codes.EXT_DOCUMENT_SHA256, "valueString": SHA}]


def test_provenance_without_a_key_names_the_software_only() -> None:
    provenance = _resources(_bundle(_dated_plan(), key=None), "Provenance")[0]
    assert [a["type"]["coding"][0]["code"] for a in provenance["agent"]] == ["assembler"]


@pytest.mark.parametrize("sha", ["", "AB" * 32, "ab" * 31, "xy" * 32])
def test_a_malformed_document_hash_is_refused(sha: str) -> None:
    with pytest.raises(ValueError, match="document_sha256"):
        plan_bundle(
            _dated_plan(),
            patient_identifier_system=MRN_SYSTEM,
            created_by_key_id=None,
            document_sha256=sha,
        )


@cache
def _tibia_plan() -> Plan:
    """The realistic tibia, read off its frame after mounting, with its own SDs."""
    step_0 = make_plan(tibia_request()).steps[0]
    return make_plan(
        tibia_request(
            frame_state={
                "strut_sizes": list(step_0.strut_sizes),
                "strut_readings_mm": list(step_0.strut_readings_mm),
            },
            uncertainty={"sd": {"delta_0_deg": 2.0}},
        )
    )


def _observation(bundle: dict[str, Any], code: str) -> dict[str, Any]:
    (found,) = [
        o for o in _resources(bundle, "Observation") if o["code"]["coding"][0]["code"] == code
    ]
    return found


def _components(obs: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {p["code"]["coding"][0]["code"]: p for p in obs["component"]}


def test_uncertainty_as_observations_of_the_care_plan() -> None:
    plan = _tibia_plan()
    u = plan.uncertainty
    assert u is not None
    bundle = _bundle(plan)
    distance = _observation(bundle, codes.RESIDUAL_DISTANCE)
    assert distance["focus"] == [{"reference": f"urn:uuid:{plan.id}", "type": "CarePlan"}]
    parts = _components(distance)
    assert parts["p50"]["valueQuantity"]["value"] == u.residual_mm.p50
    assert parts["p95"]["valueQuantity"]["unit"] == "mm"
    assert parts["trials"]["valueInteger"] == u.trials
    assert parts["c_L"]["valueQuantity"] == {
        "value": u.share_mm["c_L_mm"],
        "unit": "1",
        "system": UCUM,
        "code": "1",
    }
    largest = [
        p["valueCodeableConcept"]["coding"][0]["code"]
        for p in distance["component"]
        if p["code"]["coding"][0]["code"] == "largest"
    ]
    assert largest == [codes.MEASUREMENT_FIELDS[f] for f in u.largest_mm]
    angle = _components(_observation(bundle, codes.RESIDUAL_ANGLE))
    assert angle["p95"]["valueQuantity"]["value"] == u.residual_deg.p95
    assert angle["p95"]["valueQuantity"]["unit"] == "deg"
    sd = _components(_observation(bundle, codes.UNCERTAINTY_SD))
    assert sd["delta_0"]["valueQuantity"]["value"] == 2.0
    assert sd["c_L"]["valueQuantity"]["unit"] == "mm"


def test_paper_measurements_and_mounting_consistency() -> None:
    plan = _tibia_plan()
    assert plan.paper_measurements is not None and plan.mounting_consistency is not None
    bundle = _bundle(plan)
    paper = _components(_observation(bundle, codes.PAPER_MEASUREMENTS))
    assert paper["e_z"]["valueQuantity"]["value"] == plan.paper_measurements.e_z_mm
    assert paper["beta_L"]["valueQuantity"]["unit"] == "deg"
    m = plan.mounting_consistency
    consistency = _components(_observation(bundle, codes.MOUNTING_CONSISTENCY))
    assert consistency["distance"]["valueQuantity"]["value"] == m.distance_mm
    assert consistency["angle"]["valueQuantity"]["value"] == m.angle_deg
    assert consistency["beta_L"]["valueQuantity"]["value"] == m.implied_measurements.beta_L_deg
    assert m.implied_deformity is not None
    assert consistency["varus"]["valueQuantity"]["value"] == m.implied_deformity["varus_deg"]


def test_the_request_part_carries_deformity_frame_state_and_clinic() -> None:
    plan = _tibia_plan()
    bundle = _bundle(plan)
    deformity = _components(_observation(bundle, codes.DEFORMITY))
    assert deformity["side"]["valueCodeableConcept"]["coding"][0]["code"] == "right"
    assert deformity["varus"]["valueQuantity"]["value"] == 10.0
    assert deformity["short"]["valueQuantity"]["unit"] == "mm"
    state = _components(_observation(bundle, codes.FRAME_STATE))
    assert state["reading_1"]["valueQuantity"]["value"] == plan.steps[0].strut_readings_mm[0]
    assert state["size_6"]["valueString"] == plan.steps[0].strut_sizes[5]
    (org,) = _resources(bundle, "Organization")
    (surgeon,) = _resources(bundle, "Practitioner")
    assert org["name"] == "Limb Reconstruction Unit"
    assert org["telecom"] == [{"system": "phone", "value": "+44 20 7946 0000"}]
    assert surgeon["name"] == [{"text": "Ms A. Surgeon"}]
    care = _resources(bundle, "CarePlan")[0]
    request = _resources(bundle, "ServiceRequest")[0]
    assert care["author"]["type"] == "Practitioner" and request["requester"] == care["author"]
    assert care["contributor"] == request["performer"]
    options = {e["url"]: e for e in _ext(request, codes.EXT_CORRECTION)}
    assert options["latency_days"]["valueInteger"] == 7
    assert options["checkup_every_days"]["valueInteger"] == 7
    assert "extension" not in care or all(e["url"] != codes.EXT_OVERRIDE for e in care["extension"])


def test_checkups_are_observations_when_given() -> None:
    from service.plans.checkups.service import checkup_document
    from service.schemas.checkup import CheckupRequest
    from service.settings import Settings

    plan = _tibia_plan()
    step = plan.steps[3]
    readings = list(step.strut_readings_mm)
    readings[0] = plan.steps[2].strut_readings_mm[0]
    checkup = checkup_document(
        plan, CheckupRequest(day=step.day, strut_readings_mm=readings), Settings()
    )
    without = _bundle(plan)
    bundle = json.loads(
        plan_bundle(
            plan,
            patient_identifier_system=MRN_SYSTEM,
            created_by_key_id=None,
            document_sha256=SHA,
            checkups=[checkup],
        ).model_dump_json()
    )
    Bundle.model_validate(bundle)
    assert len(bundle["entry"]) == len(without["entry"]) + 1
    obs = _observation(bundle, codes.CHECKUP)
    assert obs["identifier"][0]["value"] == f"urn:uuid:{checkup.id}"
    parts = _components(obs)
    assert parts["day"]["valueInteger"] == checkup.day
    assert parts["reading_1"]["valueQuantity"]["value"] == readings[0]
    assert parts["distance"]["valueQuantity"]["value"] == checkup.distance_mm
    off = [
        p["valueInteger"]
        for p in obs["component"]
        if p["code"]["coding"][0]["code"] == "off_plan_strut"
    ]
    assert off == checkup.off_plan_struts
