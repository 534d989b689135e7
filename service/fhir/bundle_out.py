"""A stored plan as a FHIR R4B Bundle (type ``collection``), built with the fhir.resources models.

The Bundle holds (docs/fhir.md has the mapping element by element):

- the plan request, as :func:`request_bundle` writes it: a ``ServiceRequest`` (correction
  options), one ``Observation`` per measurement and one for the mounting case, and the frame as
  ``Device`` resources (the frame, its two rings);
- a ``CarePlan``: one activity per step (step 0 = the settings at mounting, then each
  adjustment with its date and six strut readings), one per strut exchange, warnings as notes;
- a ``Device`` per strut (its size at mounting) and one for the planning software;
- a ``Provenance``: plan id, software version, the API key that asked, the SHA-256 of the
  stored plan document.

Every ``fullUrl`` is a ``urn:uuid:`` derived from the plan id (the CarePlan's is the plan id
itself), so the same plan always gives the same Bundle, and references between entries are
those URNs.
"""

from __future__ import annotations

import datetime as dt
import re
import uuid
from collections.abc import Sequence
from decimal import Decimal
from typing import Any, cast

from fhir.resources.R4B.annotation import Annotation
from fhir.resources.R4B.bundle import Bundle, BundleEntry
from fhir.resources.R4B.careplan import CarePlan, CarePlanActivity, CarePlanActivityDetail
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.coding import Coding
from fhir.resources.R4B.contactpoint import ContactPoint
from fhir.resources.R4B.device import Device, DeviceDeviceName, DeviceProperty, DeviceVersion
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.humanname import HumanName
from fhir.resources.R4B.identifier import Identifier
from fhir.resources.R4B.observation import Observation, ObservationComponent
from fhir.resources.R4B.organization import Organization
from fhir.resources.R4B.period import Period
from fhir.resources.R4B.practitioner import Practitioner
from fhir.resources.R4B.provenance import Provenance, ProvenanceAgent, ProvenanceEntity
from fhir.resources.R4B.quantity import Quantity
from fhir.resources.R4B.reference import Reference
from fhir.resources.R4B.resource import Resource
from fhir.resources.R4B.servicerequest import ServiceRequest

from service.fhir import codes as c
from service.schemas import Frame, Plan, PlanRequest, Step
from service.schemas.checkup import CheckupOut
from service.schemas.plan import (
    Correction,
    PaperMeasurements,
    StrutChangeOut,
    StrutSizeOut,
    UncertaintyOut,
)

_PARTICIPANT_TYPE = "http://terminology.hl7.org/CodeSystem/provenance-participant-type"
_DATA_OPERATION = "http://terminology.hl7.org/CodeSystem/v3-DataOperation"
_SHA256_HEX = re.compile(r"^[0-9a-f]{64}$")


# --- small builders -----------------------------------------------------------------------


def decimal(value: float) -> Decimal:
    """``value`` as the decimal its shortest repr writes, in plain notation (``1e-05`` ->
    ``0.00001``), so that reading it back as a float gives ``value`` exactly."""
    return Decimal(format(Decimal(repr(float(value))), "f"))


def quantity(value: float, unit: str) -> Quantity:
    """A UCUM quantity (``unit`` is both the display unit and the UCUM code)."""
    return Quantity(value=decimal(value), unit=unit, system=c.UCUM, code=unit)


def concept(system: str, code: str, display: str | None = None) -> CodeableConcept:
    """A CodeableConcept of one coding."""
    return CodeableConcept(coding=[Coding(system=system, code=code, display=display)])


def fixator_concept(code: str) -> CodeableConcept:
    """A CodeableConcept of the service's fixator code system."""
    return concept(c.FIXATOR_SYSTEM, code, c.FIXATOR_DISPLAY[code])


def patient_reference(patient_identifier_system: str, patient_ref: str) -> Reference:
    """The patient, by identifier: ``patient_ref`` in the hospital's identifier system."""
    return Reference(
        type="Patient", identifier=Identifier(system=patient_identifier_system, value=patient_ref)
    )


def plan_identifier(plan_id: str) -> Identifier:
    """A plan's business identifier: its UUID as ``urn:uuid:`` (RFC 3986 system)."""
    return Identifier(system=c.URI_SYSTEM, value=f"urn:uuid:{plan_id}")


def _urn(seed: str, name: str) -> str:
    return f"urn:uuid:{uuid.uuid5(uuid.NAMESPACE_URL, f'{seed}#{name}')}"


def _ref(url: str, kind: str, display: str | None = None) -> Reference:
    return Reference(reference=url, type=kind, display=display)


def _instant(moment: dt.datetime) -> dt.datetime:
    """A FHIR instant/dateTime: with a time zone (UTC when it has none)."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=dt.UTC)


def _date(day: dt.date) -> dt.datetime:
    """A FHIR dateTime of day precision (written ``YYYY-MM-DD``). The models take a date
    there but are typed ``datetime``, hence the cast."""
    return cast(dt.datetime, day)


def _day_period(day: dt.date) -> Period:
    return Period(start=_date(day), end=_date(day))


class _Entries:
    """The Bundle's entries, in order, each with its ``urn:uuid:`` fullUrl."""

    def __init__(self, seed: str) -> None:
        self.seed = seed
        self.items: list[BundleEntry] = []

    def url(self, name: str) -> str:
        return _urn(self.seed, name)

    def add(self, url: str, resource: Resource) -> str:
        self.items.append(BundleEntry(fullUrl=url, resource=resource))
        return url


# --- the request part ---------------------------------------------------------------------


def _correction_extension(correction: Correction) -> Extension | None:
    """The correction options the request gave (besides ``start_date``), or ``None``."""
    given = correction.model_fields_set
    subs: list[Extension] = []
    if "steps" in given and correction.steps is not None:
        subs.append(Extension(url=c.SUB_STEPS, valueInteger=correction.steps))
    if "adjustments_per_day" in given:
        subs.append(Extension(url=c.SUB_PER_DAY, valueInteger=correction.adjustments_per_day))
    if "max_rate_mm_per_day" in given:
        subs.append(
            Extension(
                url=c.SUB_MAX_RATE,
                valueQuantity=quantity(correction.max_rate_mm_per_day, c.MM_PER_DAY),
            )
        )
    if "trajectory" in given:
        subs.append(Extension(url=c.SUB_TRAJECTORY, valueCode=correction.trajectory))
    subs += [Extension(url=c.SUB_OVERRIDE, valueCode=name) for name in correction.overrides]
    for sub, field in (
        (c.SUB_LATENCY, "latency_days"),
        (c.SUB_CHECKUP_EVERY, "checkup_every_days"),
        (c.SUB_TRIALS, "uncertainty_trials"),
    ):
        value = getattr(correction, field)
        if field in given and value is not None:
            subs.append(Extension(url=sub, valueInteger=value))
    for structure in correction.structures_at_risk:
        if structure.position_mm is None:
            raise ValueError(_IN_PAPER_TERMS)
        parts = [Extension(url=c.SUB_NAME, valueString=structure.name)]
        parts += [
            Extension(url=axis, valueQuantity=quantity(value, c.MM))
            for axis, value in zip(c.SUB_POSITION, structure.position_mm, strict=True)
        ]
        if structure.max_rate_mm_per_day is not None:
            parts.append(
                Extension(
                    url=c.SUB_MAX_RATE,
                    valueQuantity=quantity(structure.max_rate_mm_per_day, c.MM_PER_DAY),
                )
            )
        subs.append(Extension(url=c.SUB_STRUCTURE, extension=parts))
    return Extension(url=c.EXT_CORRECTION, extension=subs) if subs else None


def measurement_concept(field: str) -> tuple[CodeableConcept, str]:
    """The measurement-system concept of a ``measurements`` field name and its UCUM unit."""
    code = c.MEASUREMENT_FIELDS.get(field)
    if code is None:
        raise ValueError(f"{field!r} is not a measurement")
    return concept(c.MEASUREMENT_SYSTEM, code, c.measurement_display(code)), c.MEASUREMENT_CODES[
        code
    ][1]


def _sd_extensions(request: PlanRequest) -> list[Extension]:
    """One ``measurement-sd`` extension per standard deviation the request gave."""
    if request.uncertainty is None:
        return []
    found = []
    for field, sd in request.uncertainty.sd.items():
        code = c.MEASUREMENT_FIELDS.get(field)
        if code is None:
            raise ValueError(f"uncertainty.sd: {field!r} is not a measurement")
        unit = c.MEASUREMENT_CODES[code][1]
        coding = Coding(system=c.MEASUREMENT_SYSTEM, code=code, display=c.measurement_display(code))
        found.append(
            Extension(
                url=c.EXT_MEASUREMENT_SD,
                extension=[
                    Extension(url=c.SUB_MEASUREMENT, valueCoding=coding),
                    Extension(url=c.SUB_SD, valueQuantity=quantity(sd, unit)),
                ],
            )
        )
    return found


def _service_request(
    request: PlanRequest,
    subject: Reference,
    clinic: Reference | None,
    surgeon: Reference | None,
) -> ServiceRequest:
    correction = request.correction
    extensions = [_correction_extension(correction), *_sd_extensions(request)]
    start = correction.start_date if "start_date" in correction.model_fields_set else None
    return ServiceRequest(
        status="active",
        intent="order",
        code=fixator_concept(c.CORRECTION_PLAN),
        subject=subject,
        occurrenceDateTime=None if start is None else _date(start),
        extension=[e for e in extensions if e is not None] or None,
        performer=None if clinic is None else [clinic],
        requester=surgeon,
    )


def _component(code: CodeableConcept, **value: Any) -> ObservationComponent:
    return ObservationComponent(code=code, **value)


def _deformity_observation(request: PlanRequest, subject: Reference) -> Observation:
    deformity = request.deformity
    assert deformity is not None
    parts: list[ObservationComponent] = []
    for name in c.DEFORMITY_WORDS:
        word = getattr(deformity, name)
        if word is not None:
            parts.append(
                _component(
                    concept(c.DEFORMITY_SYSTEM, name),
                    valueCodeableConcept=concept(c.DEFORMITY_TERM_SYSTEM, word),
                )
            )
    if deformity.a1_angle_deg is not None:
        parts.append(
            _component(
                concept(c.DEFORMITY_SYSTEM, c.A1_ANGLE),
                valueQuantity=quantity(deformity.a1_angle_deg, c.DEG),
            )
        )
    for code, (field, word, unit) in c.DEFORMITY_COMPONENTS.items():
        part = getattr(deformity, field)
        if part is not None and part.type == word:
            magnitude = part.deg if unit == c.DEG else part.mm
            parts.append(
                _component(
                    concept(c.DEFORMITY_SYSTEM, code), valueQuantity=quantity(magnitude, unit)
                )
            )
    return Observation(
        status="final",
        code=fixator_concept(c.DEFORMITY),
        subject=subject,
        bodySite=CodeableConcept(text=f"{deformity.side} {deformity.bone}"),
        component=parts,
    )


def _frame_state_observation(request: PlanRequest, subject: Reference) -> Observation:
    state = request.frame_state
    assert state is not None
    parts = [
        _component(fixator_concept(code), valueQuantity=quantity(value, c.MM))
        for code, value in zip(c.READINGS, state.strut_readings_mm, strict=True)
    ]
    parts += [
        _component(fixator_concept(code), valueString=size)
        for code, size in zip(c.SIZES, state.strut_sizes, strict=True)
    ]
    return Observation(
        status="final", code=fixator_concept(c.FRAME_STATE), subject=subject, component=parts
    )


def _clinic_resources(request: PlanRequest) -> tuple[Organization, Practitioner | None]:
    clinic = request.clinic
    assert clinic is not None
    organization = Organization(
        extension=[Extension(url=c.EXT_CALL_IF, valueString=line) for line in clinic.call_if or []]
        or None,
        type=[fixator_concept(c.CLINIC)],
        name=clinic.name,
        telecom=[ContactPoint(system="phone", value=clinic.phone)],
    )
    surgeon = (
        None if clinic.surgeon is None else Practitioner(name=[HumanName(text=clinic.surgeon)])
    )
    return organization, surgeon


def _observations(request: PlanRequest, subject: Reference) -> list[tuple[str, Observation]]:
    """``(name, Observation)`` of the mounting case, then of each measurement given."""
    case = request.mounting_case
    found = [
        (
            c.MOUNTING_CASE,
            Observation(
                status="final",
                code=fixator_concept(c.MOUNTING_CASE),
                subject=subject,
                valueCodeableConcept=concept(
                    c.MOUNTING_CASE_SYSTEM, str(case), c.MOUNTING_CASE_DISPLAY[case]
                ),
            ),
        )
    ]
    for field, value in request.measurements.model_dump().items():
        if value is None:
            continue
        code = c.MEASUREMENT_FIELDS[field]
        unit = c.MEASUREMENT_CODES[code][1]
        found.append(
            (
                code,
                Observation(
                    status="final",
                    code=concept(c.MEASUREMENT_SYSTEM, code, c.measurement_display(code)),
                    subject=subject,
                    valueQuantity=quantity(value, unit),
                ),
            )
        )
    return found


def _ring_properties(
    sides_mm: Sequence[float] | None, joints_mm: Sequence[Sequence[float]] | None
) -> list[DeviceProperty]:
    if sides_mm is not None:
        return [
            DeviceProperty(
                type=fixator_concept(c.RING_SIDES),
                valueQuantity=[quantity(side, c.MM) for side in sides_mm],
            )
        ]
    assert joints_mm is not None
    return [
        DeviceProperty(type=fixator_concept(code), valueQuantity=[quantity(v, c.MM) for v in joint])
        for code, joint in zip(c.JOINTS, joints_mm, strict=True)
    ]


#: Why a request in the newer clinical forms has no FHIR form of its own.
_IN_PAPER_TERMS = (
    "FHIR carries the frame, the ring's placement and the structures at risk in the paper's "
    "terms: a request with catalogue rings, frame offsets or anatomical positions is written "
    "from its plan (plan_bundle), which holds what they became"
)


def paper_terms_request(plan: Plan) -> PlanRequest:
    """The plan's request with what the planning read in the newer clinical forms written as
    the stored plan says it became: catalogue rings as ``catalogue_frame``, frame offsets as
    ``paper_mounting`` (A1 by its angle, the rotary offset applied), anatomical positions of
    structures at risk as their ``points_of_interest`` positions. Nothing is recomputed."""
    request = plan.request
    data = request.model_dump(exclude_unset=True)
    if plan.catalogue_frame is not None:
        data["frame"] = plan.catalogue_frame.model_dump(exclude_none=True)
    placed = plan.paper_mounting
    if placed is not None and "deformity" in data:
        del data["frame_offsets"]
        data["measurements"].update(b_mm=placed.b_mm, q_x_mm=placed.q_x_mm, q_y_mm=placed.q_y_mm)
        data["deformity"].pop("a1_direction", None)
        data["deformity"]["a1_angle_deg"] = placed.a1_angle_deg
    structures = request.correction.structures_at_risk
    watched = plan.points_of_interest[len(plan.points_of_interest) - len(structures) :]
    for given, structure, point in zip(
        data.get("correction", {}).get("structures_at_risk", []), structures, watched, strict=True
    ):
        if structure.position is not None:
            del given["position"]
            given["position_mm"] = list(point.position_mm)
    if data == request.model_dump(exclude_unset=True):
        return request
    return PlanRequest.model_validate(data)


def _frame_devices(frame: Frame, patient: Reference, frame_url: str) -> list[tuple[str, Device]]:
    """``(name, Device)`` of the frame and of its proximal and distal rings."""
    if frame.proximal_ring is not None:
        raise ValueError(_IN_PAPER_TERMS)
    form = "6-6 frame" if frame.proximal_joints_mm is not None else "3-3 frame"
    parent = _ref(frame_url, "Device")
    rings = (
        (c.PROXIMAL_RING, frame.proximal_ring_sides_mm, frame.proximal_joints_mm),
        (c.DISTAL_RING, frame.distal_ring_sides_mm, frame.distal_joints_mm),
    )
    devices = [
        (
            c.FRAME,
            Device(
                status="active",
                type=fixator_concept(c.FRAME),
                deviceName=[
                    DeviceDeviceName(
                        name=f"Hexapod external fixator ({form})", type="user-friendly-name"
                    )
                ],
                patient=patient,
            ),
        )
    ]
    for code, sides, joints in rings:
        devices.append(
            (
                code,
                Device(
                    status="active",
                    type=fixator_concept(code),
                    deviceName=[
                        DeviceDeviceName(name=c.FIXATOR_DISPLAY[code], type="user-friendly-name")
                    ],
                    patient=patient,
                    parent=parent,
                    property=_ring_properties(sides, joints),
                ),
            )
        )
    return devices


class _Clinic:
    """References to the clinic's Organization and the surgeon's Practitioner, if any."""

    def __init__(self, clinic: Reference | None = None, surgeon: Reference | None = None) -> None:
        self.clinic = clinic
        self.surgeon = surgeon


def _request_entries(
    entries: _Entries, request: PlanRequest, patient: Reference, clinic: _Clinic | None = None
) -> list[Reference]:
    """Add the request's resources; answer references to them (for ``supportingInfo``)."""
    clinic = clinic if clinic is not None else _Clinic()
    organization: tuple[str, Organization] | None = None
    practitioner: tuple[str, Practitioner] | None = None
    if request.clinic is not None:
        org, surgeon = _clinic_resources(request)
        organization = (entries.url(f"Organization/{c.CLINIC}"), org)
        clinic.clinic = _ref(organization[0], "Organization", request.clinic.name)
        if surgeon is not None:
            practitioner = (entries.url("Practitioner/surgeon"), surgeon)
            clinic.surgeon = _ref(practitioner[0], "Practitioner", request.clinic.surgeon)
    refs = [
        _ref(
            entries.add(
                entries.url("ServiceRequest"),
                _service_request(request, patient, clinic.clinic, clinic.surgeon),
            ),
            "ServiceRequest",
        )
    ]
    observations = _observations(request, patient)
    if request.deformity is not None:
        observations.append((c.DEFORMITY, _deformity_observation(request, patient)))
    if request.frame_state is not None:
        observations.append((c.FRAME_STATE, _frame_state_observation(request, patient)))
    for name, observation in observations:
        refs.append(
            _ref(entries.add(entries.url(f"Observation/{name}"), observation), "Observation")
        )
    frame_url = entries.url(f"Device/{c.FRAME}")
    for name, device in _frame_devices(request.frame, patient, frame_url):
        refs.append(_ref(entries.add(entries.url(f"Device/{name}"), device), "Device"))
    if organization is not None:
        entries.add(*organization)
    if practitioner is not None:
        entries.add(*practitioner)
    return refs


def request_bundle(request: PlanRequest, *, patient_identifier_system: str) -> Bundle:
    """A plan request as a FHIR Bundle (type ``collection``), what ``plan_request_from_bundle``
    reads: ServiceRequest, Observations and frame Devices, the patient referenced by
    identifier (``request.patient_ref`` in ``patient_identifier_system``).

    Fields the request left out stay out (so the defaults apply again when it is read back).
    A request with catalogue rings, frame offsets or anatomical positions of structures at
    risk is refused (``ValueError``): :func:`plan_bundle` writes what its plan made of them.
    """
    if request.frame_offsets is not None:
        raise ValueError(_IN_PAPER_TERMS)
    body = request.model_dump_json(exclude_unset=True)
    entries = _Entries(f"urn:gsfixator:request:{patient_identifier_system}|{body}")
    _request_entries(
        entries, request, patient_reference(patient_identifier_system, request.patient_ref)
    )
    return Bundle(type="collection", entry=entries.items)


# --- the plan part ------------------------------------------------------------------------


def _readings_text(readings_mm: Sequence[float]) -> str:
    return " / ".join(f"{value:g}" for value in readings_mm)


def _when(step: Step, per_day: int) -> tuple[Period | None, str | None]:
    """``(scheduledPeriod, scheduledString)`` of a step: its date, or its day without one."""
    if step.step == 0:
        return None, "at mounting"
    if step.date is not None:
        return _day_period(step.date), None
    return None, f"day {step.day}, adjustment {step.slot} of {per_day}"


def _setting_activity(step: Step, per_day: int) -> CarePlanActivity:
    subs = [
        Extension(url="step", valueInteger=step.step),
        Extension(url="day", valueInteger=step.day),
        Extension(url="slot", valueInteger=step.slot),
    ]
    subs += [
        Extension(url="reading", valueQuantity=quantity(v, c.MM)) for v in step.strut_readings_mm
    ]
    subs += [Extension(url="size", valueString=size) for size in step.strut_sizes]
    if step.step == 0:
        code, text = c.FRAME_MOUNTING, "At mounting, struts 1-6 read"
    else:
        code, text = c.STRUT_ADJUSTMENT, f"Adjustment {step.step}: set struts 1-6 to"
    period, when = _when(step, per_day)
    detail = CarePlanActivityDetail(
        extension=[Extension(url=c.EXT_STRUT_SETTING, extension=subs)],
        code=fixator_concept(code),
        status="scheduled",
        scheduledPeriod=period,
        scheduledString=when,
        description=f"{text} {_readings_text(step.strut_readings_mm)} mm",
    )
    return CarePlanActivity(detail=detail)


def _change_activity(change: StrutChangeOut) -> CarePlanActivity:
    subs = [
        Extension(url="strut", valueInteger=change.strut),
        Extension(url="step", valueInteger=change.step),
        Extension(url="day", valueInteger=change.day),
        Extension(url="from_size", valueString=change.from_size),
        Extension(url="to_size", valueString=change.to_size),
        Extension(url="set_reading", valueQuantity=quantity(change.set_reading_mm, c.MM)),
    ]
    detail = CarePlanActivityDetail(
        extension=[Extension(url=c.EXT_STRUT_CHANGE, extension=subs)],
        code=fixator_concept(c.STRUT_CHANGE),
        status="scheduled",
        scheduledPeriod=None if change.date is None else _day_period(change.date),
        scheduledString=(
            f"day {change.day}, before adjustment {change.step}" if change.date is None else None
        ),
        description=change.instruction,
    )
    return CarePlanActivity(detail=detail)


def _activities(plan: Plan) -> list[CarePlanActivity]:
    """Step 0, then each step's strut exchanges followed by its adjustment."""
    per_day = plan.schedule.adjustments_per_day
    due: dict[int, list[StrutChangeOut]] = {}
    for change in plan.strut_changes:
        due.setdefault(change.step, []).append(change)
    activities: list[CarePlanActivity] = []
    for step in plan.steps:
        activities += [_change_activity(change) for change in due.get(step.step, [])]
        activities.append(_setting_activity(step, per_day))
    return activities


def _status(plan: Plan, today: dt.date) -> str:
    end = plan.schedule.end_date
    return "completed" if end is not None and end < today else "active"


#: What each override lets through, for the CarePlan's notes.
_OVERRIDE_TEXT = {
    "rate_limit": "a schedule faster than the rate limits (an acute or fast correction)",
    "bone_contact": "bone ends pressed into each other on the way",
    "measurement_mismatch": "measurements that disagree beyond what measuring explains",
}


def _overrides(plan: Plan) -> list[str]:
    """The checks the plan records as overridden (a plan stored before it recorded them: the
    request's)."""
    if plan.overrides is not None:
        return list(plan.overrides)
    return list(plan.request.correction.overrides)


def _care_plan(
    plan: Plan, patient: Reference, supporting: list[Reference], today: dt.date, clinic: _Clinic
) -> CarePlan:
    s = plan.schedule
    period = None
    if s.start_date is not None and s.end_date is not None:
        period = Period(start=_date(s.start_date), end=_date(s.end_date))
    replaces = None
    if plan.parent_id is not None:
        replaces = [Reference(type="CarePlan", identifier=plan_identifier(plan.parent_id))]
    overrides = _overrides(plan)
    notes = [
        Annotation(
            text=f"Override {name}: the surgeon overrode the {name} check; the plan allows "
            f"{_OVERRIDE_TEXT.get(name, name)}"
        )
        for name in overrides
    ]
    notes += [Annotation(text=f"Warning {w.code}: {w.message}") for w in plan.warnings]
    return CarePlan(
        extension=[
            Extension(url=c.EXT_REVISION, valueInteger=plan.revision),
            *(Extension(url=c.EXT_OVERRIDE, valueCode=name) for name in overrides),
        ],
        identifier=[plan_identifier(plan.id)],
        replaces=replaces,
        status=_status(plan, today),
        intent="plan",
        title=f"Hexapod fixator correction plan, revision {plan.revision}",
        description=(
            f"{s.adjustments} adjustments over {s.days} days, {s.adjustments_per_day} a day "
            f"({s.trajectory}); strut catalogue {s.strut_catalogue}."
        ),
        subject=patient,
        period=period,
        created=_instant(plan.created_at),
        author=clinic.surgeon,
        contributor=None if clinic.clinic is None else [clinic.clinic],
        supportingInfo=supporting,
        activity=_activities(plan),
        note=notes or None,
    )


def _figure(code: str) -> CodeableConcept:
    return concept(c.FIGURE_SYSTEM, code, c.FIGURE_DISPLAY[code])


def _measurement_components(
    values: dict[str, float | None], unit: str | None = None
) -> list[ObservationComponent]:
    """One component per measurement (code of the measurement system), in its unit or in
    ``unit``; ``None`` values left out."""
    parts = []
    for field, value in values.items():
        if value is None:
            continue
        code, own = measurement_concept(field)
        parts.append(_component(code, valueQuantity=quantity(value, unit or own)))
    return parts


def _residual(
    u: UncertaintyOut, which: str, unit: str, shares: dict[str, float], largest: list[str]
) -> list[ObservationComponent]:
    p = u.residual_mm if which == c.RESIDUAL_DISTANCE else u.residual_deg
    parts = [
        _component(_figure("p50"), valueQuantity=quantity(p.p50, unit)),
        _component(_figure("p95"), valueQuantity=quantity(p.p95, unit)),
        _component(_figure("trials"), valueInteger=u.trials),
        _component(_figure("failed_trials"), valueInteger=u.failed_trials),
    ]
    parts += _measurement_components(dict(shares), c.DIMENSIONLESS)
    parts += [
        _component(_figure("largest"), valueCodeableConcept=measurement_concept(field)[0])
        for field in largest
    ]
    return parts


def _paper(values: PaperMeasurements) -> dict[str, float | None]:
    return dict(values.model_dump())


def _figures(plan: Plan) -> list[tuple[str, list[ObservationComponent], str | None]]:
    """``(code, components, method text)`` of each figure Observation the plan has."""
    found: list[tuple[str, list[ObservationComponent], str | None]] = []
    u = plan.uncertainty
    if u is not None:
        method = f"Seeded Monte Carlo, {u.trials} trials (docs/uncertainty.md)"
        found.append((c.UNCERTAINTY_SD, _measurement_components(dict(u.sd)), method))
        found.append(
            (
                c.RESIDUAL_DISTANCE,
                _residual(u, c.RESIDUAL_DISTANCE, c.MM, u.share_mm, u.largest_mm),
                method,
            )
        )
        found.append(
            (
                c.RESIDUAL_ANGLE,
                _residual(u, c.RESIDUAL_ANGLE, c.DEG, u.share_deg, u.largest_deg),
                method,
            )
        )
    if plan.paper_measurements is not None:
        found.append(
            (c.PAPER_MEASUREMENTS, _measurement_components(_paper(plan.paper_measurements)), None)
        )
    m = plan.mounting_consistency
    if m is not None:
        parts = [
            _component(_figure("distance"), valueQuantity=quantity(m.distance_mm, c.MM)),
            _component(_figure("angle"), valueQuantity=quantity(m.angle_deg, c.DEG)),
            *_measurement_components(_paper(m.implied_measurements)),
        ]
        for key, value in (m.implied_deformity or {}).items():
            stem, _, unit = key.rpartition("_")
            parts.append(
                _component(concept(c.DEFORMITY_SYSTEM, stem), valueQuantity=quantity(value, unit))
            )
        found.append((c.MOUNTING_CONSISTENCY, parts, None))
    return found


def _figure_observation(
    plan: Plan,
    code: str,
    parts: list[ObservationComponent],
    method: str | None,
    patient: Reference,
    care_plan: Reference,
) -> Observation:
    return Observation(
        status="final",
        code=fixator_concept(code),
        subject=patient,
        focus=[care_plan],
        issued=_instant(plan.created_at),
        method=None if method is None else CodeableConcept(text=method),
        component=parts,
    )


def _checkup_observation(
    checkup: CheckupOut, patient: Reference, care_plan: Reference
) -> Observation:
    parts = [
        _component(_figure("day"), valueInteger=checkup.day),
        _component(_figure("step"), valueInteger=checkup.step),
        *(
            _component(fixator_concept(code), valueQuantity=quantity(value, c.MM))
            for code, value in zip(c.READINGS, checkup.strut_readings_mm, strict=True)
        ),
        *(
            _component(fixator_concept(code), valueString=size)
            for code, size in zip(c.SIZES, checkup.strut_sizes, strict=True)
        ),
        _component(_figure("distance"), valueQuantity=quantity(checkup.distance_mm, c.MM)),
        _component(_figure("angle"), valueQuantity=quantity(checkup.angle_deg, c.DEG)),
        *(
            _component(_figure("off_plan_strut"), valueInteger=strut)
            for strut in checkup.off_plan_struts
        ),
    ]
    return Observation(
        identifier=[Identifier(system=c.URI_SYSTEM, value=f"urn:uuid:{checkup.id}")],
        status="final",
        code=fixator_concept(c.CHECKUP),
        subject=patient,
        focus=[care_plan],
        effectiveDateTime=None if checkup.date is None else _date(checkup.date),
        issued=_instant(checkup.created_at),
        component=parts,
        note=[Annotation(text=cause) for cause in checkup.likely_causes] or None,
    )


def _size_properties(size: StrutSizeOut | None, name: str) -> list[DeviceProperty]:
    props = [
        DeviceProperty(type=fixator_concept(c.STRUT_SIZE), valueCode=[CodeableConcept(text=name)])
    ]
    if size is None:
        return props
    props += [
        DeviceProperty(type=fixator_concept(code), valueQuantity=[quantity(value, c.MM)])
        for code, value in (
            (c.MIN_LENGTH, size.min_length_mm),
            (c.MAX_LENGTH, size.max_length_mm),
            (c.READING_OFFSET, size.reading_offset_mm),
            (c.GRADUATION, size.graduation_mm),
        )
    ]
    props.append(
        DeviceProperty(
            type=fixator_concept(c.COLOUR), valueCode=[CodeableConcept(text=size.colour)]
        )
    )
    return props


def _strut_device(plan: Plan, number: int, patient: Reference, frame_url: str) -> Device:
    name = plan.steps[0].strut_sizes[number - 1]
    size = next((s for s in plan.strut_sizes if s.name == name), None)
    return Device(
        status="active",
        type=fixator_concept(c.STRUT),
        deviceName=[DeviceDeviceName(name=f"Strut {number}", type="user-friendly-name")],
        modelNumber=name,
        patient=patient,
        parent=_ref(frame_url, "Device"),
        property=[
            DeviceProperty(
                type=fixator_concept(c.STRUT_NUMBER),
                valueQuantity=[quantity(number, c.DIMENSIONLESS)],
            ),
            *_size_properties(size, name),
        ],
    )


def _software_device(version: str) -> Device:
    return Device(
        status="active",
        type=fixator_concept(c.SOFTWARE),
        deviceName=[DeviceDeviceName(name="gsfixator", type="manufacturer-name")],
        version=[DeviceVersion(value=version)],
    )


def _provenance(
    plan: Plan,
    care_plan_url: str,
    software_url: str,
    created_by_key_id: str | None,
    document_sha256: str,
) -> Provenance:
    agents = [
        ProvenanceAgent(
            type=concept(_PARTICIPANT_TYPE, "assembler", "Assembler"),
            who=_ref(software_url, "Device", f"gsfixator {plan.software_version}"),
        )
    ]
    if created_by_key_id is not None:
        agents.append(
            ProvenanceAgent(
                type=concept(_PARTICIPANT_TYPE, "enterer", "Enterer"),
                who=Reference(
                    identifier=Identifier(system=c.API_KEY_SYSTEM, value=created_by_key_id),
                    display=f"API key {created_by_key_id}",
                ),
            )
        )
    return Provenance(
        target=[_ref(care_plan_url, "CarePlan")],
        recorded=_instant(plan.created_at),
        activity=concept(_DATA_OPERATION, "CREATE", "create"),
        agent=agents,
        entity=[
            ProvenanceEntity(
                extension=[Extension(url=c.EXT_DOCUMENT_SHA256, valueString=document_sha256)],
                role="source",
                what=Reference(identifier=plan_identifier(plan.id), display="stored plan document"),
            )
        ],
    )


def plan_bundle(
    plan: Plan,
    *,
    patient_identifier_system: str,
    created_by_key_id: str | None,
    document_sha256: str,
    today: dt.date | None = None,
    checkups: Sequence[CheckupOut] = (),
) -> Bundle:
    """A stored plan as a FHIR R4B Bundle of type ``collection``.

    ``patient_identifier_system`` is the hospital's identifier system of ``plan.patient_ref``;
    ``created_by_key_id`` the id of the API key that created the plan (``None`` when the
    service ran without keys); ``document_sha256`` the SHA-256 of the stored plan document
    (64 lowercase hex digits, as the audit log records it). The CarePlan is ``completed`` when
    the last adjustment date is before ``today`` (default: today's date in UTC), else
    ``active``. ``checkups`` (the plan's, as ``GET /v1/plans/{id}/checkups`` lists them) are
    added as one Observation each. Lengths are in mm, angles in deg, rates in mm/d (UCUM).
    """
    if not _SHA256_HEX.match(document_sha256):
        raise ValueError("document_sha256 must be 64 lowercase hexadecimal digits")
    today = today if today is not None else dt.datetime.now(dt.UTC).date()
    entries = _Entries(f"urn:uuid:{plan.id}")
    patient = patient_reference(patient_identifier_system, plan.patient_ref)
    care_plan_url = f"urn:uuid:{plan.id}"
    care_ref = _ref(care_plan_url, "CarePlan")
    placeholder = len(entries.items)
    clinic = _Clinic()
    supporting = _request_entries(entries, paper_terms_request(plan), patient, clinic)
    for code, parts, method in _figures(plan):
        entries.add(
            entries.url(f"Observation/{code}"),
            _figure_observation(plan, code, parts, method, patient, care_ref),
        )
    for checkup in checkups:
        entries.add(
            entries.url(f"Observation/{c.CHECKUP}/{checkup.id}"),
            _checkup_observation(checkup, patient, care_ref),
        )
    frame_url = entries.url(f"Device/{c.FRAME}")
    for number in range(1, 7):
        entries.add(
            entries.url(f"Device/{c.STRUT}_{number}"),
            _strut_device(plan, number, patient, frame_url),
        )
    software_url = entries.add(
        entries.url(f"Device/{c.SOFTWARE}"), _software_device(plan.software_version)
    )
    entries.items.insert(
        placeholder,
        BundleEntry(
            fullUrl=care_plan_url, resource=_care_plan(plan, patient, supporting, today, clinic)
        ),
    )
    entries.add(
        entries.url("Provenance"),
        _provenance(plan, care_plan_url, software_url, created_by_key_id, document_sha256),
    )
    return Bundle(type="collection", timestamp=_instant(plan.created_at), entry=entries.items)
