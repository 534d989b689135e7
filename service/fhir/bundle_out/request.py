"""The plan request as FHIR resources (:func:`request_bundle`): the ``ServiceRequest`` of the
correction options, one ``Observation`` per measurement, one for the deformity and one for
the readings at mounting, the clinic, the frame and its two rings as ``Device`` resources;
and the request in the paper's terms."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fhir.resources.R4B.bundle import Bundle
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.coding import Coding
from fhir.resources.R4B.contactpoint import ContactPoint
from fhir.resources.R4B.device import Device, DeviceDeviceName, DeviceProperty
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.humanname import HumanName
from fhir.resources.R4B.observation import Observation, ObservationComponent
from fhir.resources.R4B.organization import Organization
from fhir.resources.R4B.practitioner import Practitioner
from fhir.resources.R4B.reference import Reference
from fhir.resources.R4B.servicerequest import ServiceRequest

from service.fhir import codes as c
from service.fhir.bundle_out.elements import (
    Entries,
    concept,
    fhir_date,
    fixator_concept,
    patient_reference,
    quantity,
    reference_to,
)
from service.schemas import Frame, Plan, PlanRequest
from service.schemas.plan import (
    Correction,
)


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
        occurrenceDateTime=None if start is None else fhir_date(start),
        extension=[e for e in extensions if e is not None] or None,
        performer=None if clinic is None else [clinic],
        requester=surgeon,
    )


def component(code: CodeableConcept, **value: Any) -> ObservationComponent:
    """An Observation component of ``code`` holding ``value`` (one ``value[x]`` element)."""
    return ObservationComponent(code=code, **value)


def _deformity_observation(request: PlanRequest, subject: Reference) -> Observation:
    deformity = request.deformity
    assert deformity is not None
    parts: list[ObservationComponent] = []
    for name in c.DEFORMITY_WORDS:
        word = getattr(deformity, name)
        if word is not None:
            parts.append(
                component(
                    concept(c.DEFORMITY_SYSTEM, name),
                    valueCodeableConcept=concept(c.DEFORMITY_TERM_SYSTEM, word),
                )
            )
    if deformity.a1_angle_deg is not None:
        parts.append(
            component(
                concept(c.DEFORMITY_SYSTEM, c.A1_ANGLE),
                valueQuantity=quantity(deformity.a1_angle_deg, c.DEG),
            )
        )
    for code, (field, word, unit) in c.DEFORMITY_COMPONENTS.items():
        part = getattr(deformity, field)
        if part is not None and part.type == word:
            magnitude = part.deg if unit == c.DEG else part.mm
            parts.append(
                component(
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
        component(fixator_concept(code), valueQuantity=quantity(value, c.MM))
        for code, value in zip(c.READINGS, state.strut_readings_mm, strict=True)
    ]
    parts += [
        component(fixator_concept(code), valueString=size)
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
    parent = reference_to(frame_url, "Device")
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


class ClinicReferences:
    """References to the clinic's Organization and the surgeon's Practitioner, if any."""

    def __init__(self, clinic: Reference | None = None, surgeon: Reference | None = None) -> None:
        self.clinic = clinic
        self.surgeon = surgeon


def request_entries(
    entries: Entries,
    request: PlanRequest,
    patient: Reference,
    clinic: ClinicReferences | None = None,
) -> list[Reference]:
    """Add the request's resources; answer references to them (for ``supportingInfo``)."""
    clinic = clinic if clinic is not None else ClinicReferences()
    organization: tuple[str, Organization] | None = None
    practitioner: tuple[str, Practitioner] | None = None
    if request.clinic is not None:
        org, surgeon = _clinic_resources(request)
        organization = (entries.url(f"Organization/{c.CLINIC}"), org)
        clinic.clinic = reference_to(organization[0], "Organization", request.clinic.name)
        if surgeon is not None:
            practitioner = (entries.url("Practitioner/surgeon"), surgeon)
            clinic.surgeon = reference_to(practitioner[0], "Practitioner", request.clinic.surgeon)
    refs = [
        reference_to(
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
            reference_to(
                entries.add(entries.url(f"Observation/{name}"), observation), "Observation"
            )
        )
    frame_url = entries.url(f"Device/{c.FRAME}")
    for name, device in _frame_devices(request.frame, patient, frame_url):
        refs.append(reference_to(entries.add(entries.url(f"Device/{name}"), device), "Device"))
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
    entries = Entries(f"urn:gsfixator:request:{patient_identifier_system}|{body}")
    request_entries(
        entries, request, patient_reference(patient_identifier_system, request.patient_ref)
    )
    return Bundle(type="collection", entry=entries.items)
