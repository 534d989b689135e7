"""A stored plan as one Bundle (:func:`plan_bundle`): its request, care plan and figures, a
``Device`` per strut (its size at mounting) and one for the planning software, and the
``Provenance`` that names the software, the API key that asked and the SHA-256 of the stored
plan document."""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Sequence

from fhir.resources.R4B.bundle import Bundle, BundleEntry
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.device import Device, DeviceDeviceName, DeviceProperty, DeviceVersion
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.identifier import Identifier
from fhir.resources.R4B.provenance import Provenance, ProvenanceAgent, ProvenanceEntity
from fhir.resources.R4B.reference import Reference

from service.fhir import codes as c
from service.fhir.bundle_out.care_plan import care_plan_resource
from service.fhir.bundle_out.elements import (
    Entries,
    concept,
    fhir_instant,
    fixator_concept,
    patient_reference,
    plan_identifier,
    quantity,
    reference_to,
)
from service.fhir.bundle_out.figures import checkup_observation, figure_observation, plan_figures
from service.fhir.bundle_out.request import ClinicReferences, paper_terms_request, request_entries
from service.schemas import Plan
from service.schemas.checkup import CheckupOut
from service.schemas.plan import (
    StrutSizeOut,
)

_PARTICIPANT_TYPE = "http://terminology.hl7.org/CodeSystem/provenance-participant-type"
_DATA_OPERATION = "http://terminology.hl7.org/CodeSystem/v3-DataOperation"
_SHA256_HEX = re.compile(r"^[0-9a-f]{64}$")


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
        parent=reference_to(frame_url, "Device"),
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
            who=reference_to(software_url, "Device", f"gsfixator {plan.software_version}"),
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
        target=[reference_to(care_plan_url, "CarePlan")],
        recorded=fhir_instant(plan.created_at),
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
    entries = Entries(f"urn:uuid:{plan.id}")
    patient = patient_reference(patient_identifier_system, plan.patient_ref)
    care_plan_url = f"urn:uuid:{plan.id}"
    care_ref = reference_to(care_plan_url, "CarePlan")
    placeholder = len(entries.items)
    clinic = ClinicReferences()
    supporting = request_entries(entries, paper_terms_request(plan), patient, clinic)
    for code, parts, method in plan_figures(plan):
        entries.add(
            entries.url(f"Observation/{code}"),
            figure_observation(plan, code, parts, method, patient, care_ref),
        )
    for checkup in checkups:
        entries.add(
            entries.url(f"Observation/{c.CHECKUP}/{checkup.id}"),
            checkup_observation(checkup, patient, care_ref),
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
            fullUrl=care_plan_url,
            resource=care_plan_resource(plan, patient, supporting, today, clinic),
        ),
    )
    entries.add(
        entries.url("Provenance"),
        _provenance(plan, care_plan_url, software_url, created_by_key_id, document_sha256),
    )
    return Bundle(type="collection", timestamp=fhir_instant(plan.created_at), entry=entries.items)
