"""A FHIR R4B Bundle of measurements, frame and correction options read as a plan request.

:func:`plan_request_from_bundle` answers the dict that :func:`~service.schemas.plan_request`
accepts: the very JSON request that gives the same plan (docs/fhir.md has the mapping). Whatever is
wrong with the Bundle raises :class:`~service.fhir.errors.FhirInputError` naming the element
at fault (``Bundle.entry[3].resource.valueQuantity.unit``): a body that is not JSON, a Bundle
the FHIR models refuse, a resource of a type the service does not read, an unknown code, a
unit other than the documented one, two patients, a measurement or ring the mounting case
needs and the Bundle lacks, or a value the plan request refuses.
"""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Iterator, Sequence
from typing import Any, Final

from fhir.resources.R4B.bundle import Bundle
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.device import Device
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.observation import Observation, ObservationComponent
from fhir.resources.R4B.organization import Organization
from fhir.resources.R4B.patient import Patient
from fhir.resources.R4B.practitioner import Practitioner
from fhir.resources.R4B.quantity import Quantity
from fhir.resources.R4B.reference import Reference
from fhir.resources.R4B.servicerequest import ServiceRequest
from pydantic import BaseModel, ValidationError

from service.fhir import codes as c
from service.fhir.errors import FhirInputError, fhirpath
from service.schemas import REQUIRED, plan_request
from service.schemas.measurements import DEFORMITY_FIELDS

#: Resource types a plan request Bundle may hold. CarePlan and Provenance are what
#: ``plan_bundle`` adds to a request; they are read over, so a plan Bundle reads as its request.
READ: Final = frozenset(
    {"Observation", "Device", "ServiceRequest", "Patient", "Organization", "Practitioner"}
)
IGNORED: Final = frozenset({"CarePlan", "Provenance"})

_OBSERVATION_STATUSES: Final = frozenset({"final", "amended", "corrected"})
_REFUSED_REQUEST_STATUSES: Final = frozenset({"revoked", "entered-in-error"})
_RING_FIELDS: Final = {c.PROXIMAL_RING: "proximal", c.DISTAL_RING: "distal"}
_OUTPUT_DEVICES: Final = frozenset({c.FRAME, c.STRUT, c.SOFTWARE})
#: Errors of a measurement that are about the Observation being there at all, not its value.
_CASE_ERRORS: Final = frozenset({"unused_by_case", "ambiguous_for_case", "given_twice"})
#: Observation codes of the fixator system: asked for (mounting case, deformity, frame state)
#: or computed by the plan (read over).
_FIXATOR_OBSERVATIONS: Final = frozenset(
    {c.MOUNTING_CASE, c.DEFORMITY, c.FRAME_STATE, *c.PLAN_FIGURES}
)

Loc = tuple[str | int, ...]
PatientId = tuple[str | None, str]


def _fail(code: str, detail: str, pointer: str) -> FhirInputError:
    return FhirInputError(code, detail, pointer)


def _load(bundle_json: bytes | dict[str, Any]) -> dict[str, Any]:
    if isinstance(bundle_json, dict):
        return bundle_json
    try:
        loaded = json.loads(bundle_json)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail("invalid_json", f"the body is not valid JSON: {exc}", "Bundle") from None
    if not isinstance(loaded, dict):
        raise _fail("invalid_resource", "the body is not a FHIR resource (a JSON object)", "Bundle")
    return loaded


def _precheck(raw: dict[str, Any]) -> None:
    """Refuse what the FHIR models would misreport: a body that is no Bundle, an entry of a
    resource type the service does not read (the models answer an unknown type with a bare
    ``KeyError``, a missing one with errors on every element)."""
    kind = raw.get("resourceType")
    if kind != "Bundle":
        raise _fail(
            "wrong_resource_type",
            f"the body must be a Bundle, not {kind!r}",
            "Bundle.resourceType",
        )
    entries = raw.get("entry")
    if not isinstance(entries, list):
        return
    for i, entry in enumerate(entries):
        resource = entry.get("resource") if isinstance(entry, dict) else None
        if not isinstance(resource, dict):
            continue
        pointer = f"Bundle.entry[{i}].resource.resourceType"
        kind = resource.get("resourceType")
        if not isinstance(kind, str):
            raise _fail("invalid_resource", "a resource needs its resourceType", pointer)
        if kind not in READ | IGNORED:
            raise _fail(
                "wrong_resource_type",
                f"a {kind} is not part of a plan request; the Bundle holds Observation, "
                "Device, ServiceRequest, Patient, Organization and Practitioner resources",
                pointer,
            )


def _validate(raw: dict[str, Any]) -> Bundle:
    try:
        return Bundle.model_validate(raw)
    except ValidationError as exc:
        error = exc.errors()[0]
        raise _fail(
            "invalid_resource", str(error.get("msg", "invalid")), fhirpath(error["loc"])
        ) from None
    except Exception as exc:  # the models raise KeyError, TypeError... on some malformed input
        raise _fail(
            "invalid_resource", f"the Bundle is not valid FHIR R4B ({type(exc).__name__})", "Bundle"
        ) from None


def _value_element(element: BaseModel) -> str | None:
    """The alias of the ``value[x]`` an Observation or Extension carries, if any."""
    for name, info in type(element).model_fields.items():
        if name.startswith("value") and not name.endswith("__ext"):
            if getattr(element, name) is not None:
                return info.alias or name
    return None


def _our_code(
    concept: CodeableConcept | None, systems: Sequence[str], known: frozenset[str], pointer: str
) -> tuple[str, str]:
    """``(system, code)`` of the first coding of one of ``systems``; an unknown code of ours
    or no coding of ours raises ``unknown_code``."""
    for j, coding in enumerate([] if concept is None else concept.coding or []):
        if coding.system in systems:
            if coding.code not in known:
                raise _fail(
                    "unknown_code",
                    f"{coding.code!r} is not a code of {coding.system}",
                    f"{pointer}.coding[{j}].code",
                )
            assert coding.system is not None and coding.code is not None
            return coding.system, coding.code
    raise _fail("unknown_code", f"needs a coding of {' or '.join(systems)}", pointer)


def _quantity(q: Quantity, unit: str, pointer: str) -> float:
    """The value of a quantity in ``unit`` (UCUM), refusing any other unit."""
    if q.value is None:
        raise _fail("missing_value", "the quantity has no value", f"{pointer}.value")
    if q.comparator is not None:
        raise _fail(
            "unsupported_element", "a measurement is exact: no comparator", f"{pointer}.comparator"
        )
    if q.unit is not None and q.unit != unit:
        raise _fail("wrong_unit", f"unit {q.unit!r}: the unit is {unit!r}", f"{pointer}.unit")
    if q.system is not None and q.system != c.UCUM:
        raise _fail("wrong_unit", f"units are UCUM ({c.UCUM})", f"{pointer}.system")
    if q.code is not None:
        if q.code != unit:
            raise _fail(
                "wrong_unit", f"UCUM code {q.code!r}: the unit is {unit!r}", f"{pointer}.code"
            )
        if q.system is None:
            raise _fail("wrong_unit", f"a unit code needs its system {c.UCUM}", f"{pointer}.system")
    if q.code is None and q.unit is None:
        raise _fail("wrong_unit", f"the quantity has no unit (give {unit!r})", pointer)
    return float(q.value)


class _Origins:
    """Where each value of the plan request came from, to point at it when it is refused."""

    def __init__(self) -> None:
        self.value: dict[Loc, str] = {}
        self.resource: dict[Loc, str] = {}

    def add(self, loc: Loc, pointer: str, resource: str | None = None) -> None:
        self.value[loc] = pointer
        if resource is not None:
            self.resource[loc] = resource

    def pointer(self, loc: Loc, kind: str) -> str:
        table = self.resource if kind in _CASE_ERRORS else self.value
        for end in range(len(loc), -1, -1):
            if loc[:end] in table:
                return table[loc[:end]]
        return "Bundle"


class _Reader:
    """One pass over the entries, building the request and the origin of each value."""

    def __init__(self, bundle: Bundle, patient_identifier_system: str | None) -> None:
        self.entries = list(enumerate(bundle.entry or []))
        self.system = patient_identifier_system
        self.origins = _Origins()
        self.patient: PatientId | None = None
        self.patient_pointer = ""
        self.patient_entries: dict[int, PatientId] = {}
        self.by_url = {e.fullUrl: (i, e.resource) for i, e in self.entries if e.fullUrl}
        self.case: int | None = None
        self.measurements: dict[str, float] = {}
        self.seen_codes: set[str] = set()
        self.rings: dict[str, dict[str, Any]] = {}
        self.correction: dict[str, Any] | None = None
        self.sd: dict[str, float] | None = None
        self.deformity: dict[str, Any] | None = None
        self.frame_state: dict[str, Any] | None = None
        self.clinic: dict[str, Any] | None = None
        self.surgeon: str | None = None
        self.surgeon_pointer = ""

    # --- the patient ----------------------------------------------------------------------

    def _patient_of(self, ref: Reference, pointer: str) -> tuple[PatientId, str]:
        """The patient a reference names and the pointer of the identifier that names it."""
        if ref.identifier is not None and ref.identifier.value is not None:
            return (ref.identifier.system, ref.identifier.value), f"{pointer}.identifier"
        if ref.reference is None:
            raise _fail("missing_subject", "the reference names no patient identifier", pointer)
        target = self.by_url.get(ref.reference)
        if target is None:
            raise _fail(
                "unresolved_reference",
                f"{ref.reference!r} is not the fullUrl of an entry of this Bundle",
                f"{pointer}.reference",
            )
        j, resource = target
        if not isinstance(resource, Patient):
            raise _fail(
                "wrong_resource_type", "the subject must be a Patient", f"{pointer}.reference"
            )
        for k, ident in enumerate(resource.identifier or []):
            if ident.value is not None and (self.system is None or ident.system == self.system):
                return (ident.system, ident.value), f"Bundle.entry[{j}].resource.identifier[{k}]"
        raise _fail(
            "patient_identifier_system" if self.system else "missing_subject",
            "the Patient has no identifier" + (f" of system {self.system}" if self.system else ""),
            f"Bundle.entry[{j}].resource.identifier",
        )

    def subject(self, ref: Reference | None, pointer: str, *, required: bool = True) -> None:
        """Check that ``ref`` names the Bundle's one patient (the first subject read)."""
        if ref is None:
            if required:
                raise _fail("missing_subject", "the patient must be named", pointer)
            return
        if ref.type is not None and ref.type != "Patient":
            raise _fail("wrong_resource_type", "the subject must be a Patient", f"{pointer}.type")
        patient, ident_pointer = self._patient_of(ref, pointer)
        if self.system is not None and patient[0] != self.system:
            raise _fail(
                "patient_identifier_system",
                f"patients are identified in {self.system}",
                f"{ident_pointer}.system",
            )
        if self.patient is None:
            self.patient, self.patient_pointer = patient, ident_pointer
            self.origins.add(("patient_ref",), f"{ident_pointer}.value")
        elif patient != self.patient:
            raise _fail(
                "mixed_patients",
                f"names patient {patient[1]!r} ({patient[0]}), the Bundle is about "
                f"{self.patient[1]!r} ({self.patient[0]})",
                pointer,
            )

    def check_patient_entries(self) -> None:
        """Every Patient of the Bundle is the one patient of its subjects."""
        for i, entry in self.entries:
            resource = entry.resource
            if not isinstance(resource, Patient):
                continue
            idents = {(ident.system, ident.value) for ident in resource.identifier or []}
            if self.patient is not None and self.patient not in idents:
                raise _fail(
                    "mixed_patients",
                    f"this Patient is not {self.patient[1]!r} ({self.patient[0]}), whom the "
                    "Bundle is about",
                    f"Bundle.entry[{i}].resource",
                )

    # --- resources ------------------------------------------------------------------------

    def read(self) -> dict[str, Any]:
        for i, entry in self.entries:
            base = f"Bundle.entry[{i}].resource"
            resource = entry.resource
            if resource is None:
                raise _fail("invalid_resource", "an entry without a resource", f"Bundle.entry[{i}]")
            if resource.get_resource_type() in IGNORED or isinstance(resource, Patient):
                continue
            if getattr(resource, "modifierExtension", None):
                raise _fail(
                    "unsupported_element",
                    "the service does not understand modifier extensions",
                    f"{base}.modifierExtension",
                )
            if isinstance(resource, Observation):
                self.observation(resource, base)
            elif isinstance(resource, Device):
                self.device(resource, base)
            elif isinstance(resource, ServiceRequest):
                self.service_request(resource, base)
            elif isinstance(resource, Organization):
                self.organization(resource, base)
            elif isinstance(resource, Practitioner):
                self.practitioner(resource, base)
        self.check_patient_entries()
        return self.request()

    def observation(self, obs: Observation, base: str) -> None:
        if obs.status not in _OBSERVATION_STATUSES:
            raise _fail(
                "invalid_value",
                f"status {obs.status!r}: a measurement is final, amended or corrected",
                f"{base}.status",
            )
        system, code = _our_code(
            obs.code,
            (c.MEASUREMENT_SYSTEM, c.FIXATOR_SYSTEM),
            frozenset(c.MEASUREMENT_CODES) | _FIXATOR_OBSERVATIONS,
            f"{base}.code",
        )
        if (system == c.FIXATOR_SYSTEM) != (code in _FIXATOR_OBSERVATIONS):
            raise _fail("unknown_code", f"{code!r} is not a code of {system}", f"{base}.code")
        self.subject(obs.subject, f"{base}.subject")
        if code in c.PLAN_FIGURES:  # what plan_bundle computed: read over
            return
        if code in self.seen_codes:
            raise _fail("duplicate", f"a second Observation of {code!r}", f"{base}.code")
        self.seen_codes.add(code)
        if code == c.MOUNTING_CASE:
            self.mounting_case(obs, base)
            return
        if code == c.DEFORMITY:
            self.read_deformity(obs, base)
            return
        if code == c.FRAME_STATE:
            self.read_frame_state(obs, base)
            return
        field, unit = c.MEASUREMENT_CODES[code]
        if obs.valueQuantity is None:
            other = _value_element(obs)
            if other is not None:
                raise _fail("wrong_value_type", f"{code} is a valueQuantity", f"{base}.{other}")
            raise _fail("missing_value", f"{code} needs its valueQuantity", f"{base}.valueQuantity")
        pointer = f"{base}.valueQuantity"
        self.measurements[field] = _quantity(obs.valueQuantity, unit, pointer)
        self.origins.add(("measurements", field), f"{pointer}.value", f"{base}.code")

    def mounting_case(self, obs: Observation, base: str) -> None:
        concept = obs.valueCodeableConcept
        if concept is None:
            other = _value_element(obs)
            if other is not None:
                raise _fail(
                    "wrong_value_type",
                    "the mounting case is a valueCodeableConcept",
                    f"{base}.{other}",
                )
            raise _fail(
                "missing_value",
                "the mounting case needs its valueCodeableConcept",
                f"{base}.valueCodeableConcept",
            )
        pointer = f"{base}.valueCodeableConcept"
        _, code = _our_code(concept, (c.MOUNTING_CASE_SYSTEM,), frozenset({"1", "2", "3"}), pointer)
        self.case = int(code)
        self.origins.add(("mounting_case",), pointer)

    def _components(
        self, obs: Observation, base: str, system: str, known: frozenset[str]
    ) -> Iterator[tuple[str, ObservationComponent, str]]:
        """``(code, component, pointer)`` of each component, each code at most once."""
        if _value_element(obs) is not None:
            raise _fail(
                "wrong_value_type",
                "the values are in components",
                f"{base}.{_value_element(obs)}",
            )
        seen: set[str] = set()
        for k, part in enumerate(obs.component or []):
            pointer = f"{base}.component[{k}]"
            _, code = _our_code(part.code, (system,), known, f"{pointer}.code")
            if code in seen:
                raise _fail("duplicate", f"a second {code} component", f"{pointer}.code")
            seen.add(code)
            yield code, part, pointer

    def read_deformity(self, obs: Observation, base: str) -> None:
        found: dict[str, Any] = {}
        known = frozenset({*c.DEFORMITY_WORDS, c.A1_ANGLE, *c.DEFORMITY_COMPONENTS})
        self.origins.add(("deformity",), base, f"{base}.code")
        for code, part, pointer in self._components(obs, base, c.DEFORMITY_SYSTEM, known):
            if code in c.DEFORMITY_WORDS:
                words = frozenset(c.DEFORMITY_WORDS[code])
                if part.valueCodeableConcept is None:
                    raise _component_value_error(part, pointer, "valueCodeableConcept")
                at = f"{pointer}.valueCodeableConcept"
                _, word = _our_code(
                    part.valueCodeableConcept, (c.DEFORMITY_TERM_SYSTEM,), words, at
                )
                found[code] = word
                self.origins.add(("deformity", code), at)
                continue
            unit = c.DEG if code == c.A1_ANGLE else c.DEFORMITY_COMPONENTS[code][2]
            if part.valueQuantity is None:
                raise _component_value_error(part, pointer, "valueQuantity")
            value = _quantity(part.valueQuantity, unit, f"{pointer}.valueQuantity")
            if code == c.A1_ANGLE:
                found["a1_angle_deg"] = value
                self.origins.add(("deformity", "a1_angle_deg"), f"{pointer}.valueQuantity.value")
                continue
            field, word, _ = c.DEFORMITY_COMPONENTS[code]
            if field in found:
                raise _fail("duplicate", f"{field} is given by two components", f"{pointer}.code")
            magnitude = "deg" if unit == c.DEG else "mm"
            found[field] = {magnitude: value, "type": word}
            self.origins.add(("deformity", field), pointer)
            self.origins.add(("deformity", field, magnitude), f"{pointer}.valueQuantity.value")
        self.deformity = found

    def read_frame_state(self, obs: Observation, base: str) -> None:
        readings: dict[int, float] = {}
        sizes: dict[int, str] = {}
        known = frozenset({*c.READINGS, *c.SIZES})
        self.origins.add(("frame_state",), base, f"{base}.code")
        for code, part, pointer in self._components(obs, base, c.FIXATOR_SYSTEM, known):
            if code in c.READINGS:
                k = c.READINGS.index(code)
                if part.valueQuantity is None:
                    raise _component_value_error(part, pointer, "valueQuantity")
                readings[k] = _quantity(part.valueQuantity, c.MM, f"{pointer}.valueQuantity")
                loc: Loc = ("frame_state", "strut_readings_mm", k)
                self.origins.add(loc, f"{pointer}.valueQuantity.value")
            else:
                k = c.SIZES.index(code)
                if part.valueString is None:
                    raise _component_value_error(part, pointer, "valueString")
                sizes[k] = part.valueString
                self.origins.add(("frame_state", "strut_sizes", k), f"{pointer}.valueString")
        missing = [c.READINGS[k] for k in range(6) if k not in readings]
        missing += [c.SIZES[k] for k in range(6) if k not in sizes]
        if missing:
            raise _fail(
                "missing_value",
                f"the frame state's {', '.join(missing)} missing",
                f"{base}.component",
            )
        self.frame_state = {
            "strut_sizes": [sizes[k] for k in range(6)],
            "strut_readings_mm": [readings[k] for k in range(6)],
        }

    def organization(self, org: Organization, base: str) -> None:
        known = frozenset({c.CLINIC})
        concepts = org.type or []
        if not concepts:
            raise _fail("unknown_code", f"needs a type of {c.FIXATOR_SYSTEM}", f"{base}.type")
        _our_code(concepts[0], (c.FIXATOR_SYSTEM,), known, f"{base}.type[0]")
        if self.clinic is not None:
            raise _fail("duplicate", "a second clinic Organization", base)
        if org.name is None:
            raise _fail("missing_value", "the clinic needs its name", f"{base}.name")
        phones = [
            (t, point)
            for t, point in enumerate(org.telecom or [])
            if point.system == "phone" and point.value is not None
        ]
        if not phones:
            raise _fail("missing_value", "the clinic needs its phone", f"{base}.telecom")
        t, phone = phones[0]
        clinic: dict[str, Any] = {"name": org.name, "phone": phone.value}
        self.origins.add(("clinic",), base)
        self.origins.add(("clinic", "name"), f"{base}.name")
        self.origins.add(("clinic", "phone"), f"{base}.telecom[{t}].value")
        lines: list[str] = []
        for e, ext in enumerate(org.extension or []):
            pointer = f"{base}.extension[{e}]"
            if ext.url == c.EXT_CALL_IF:
                if ext.valueString is None:
                    raise _value_error(ext, pointer, "valueString")
                self.origins.add(("clinic", "call_if", len(lines)), f"{pointer}.valueString")
                lines.append(ext.valueString)
            elif ext.url is not None and ext.url.startswith(c.BASE):
                raise _fail(
                    "unknown_extension",
                    f"{ext.url} is not an extension of the service",
                    f"{pointer}.url",
                )
        if lines:
            clinic["call_if"] = lines
        self.clinic = clinic

    def practitioner(self, practitioner: Practitioner, base: str) -> None:
        if self.surgeon is not None:
            raise _fail("duplicate", "a second Practitioner (the surgeon)", base)
        names = [n.text for n in practitioner.name or [] if n.text is not None]
        if not names:
            raise _fail("missing_value", "the surgeon needs a name with its text", f"{base}.name")
        self.surgeon = names[0]
        self.surgeon_pointer = base
        self.origins.add(("clinic", "surgeon"), f"{base}.name[0].text")

    def device(self, device: Device, base: str) -> None:
        known = frozenset(_RING_FIELDS) | _OUTPUT_DEVICES
        _, kind = _our_code(device.type, (c.FIXATOR_SYSTEM,), known, f"{base}.type")
        self.subject(device.patient, f"{base}.patient", required=False)
        if kind in _OUTPUT_DEVICES:
            return
        ring = _RING_FIELDS[kind]
        if ring in self.rings:
            raise _fail("duplicate", f"a second {kind} Device", f"{base}.type")
        self.rings[ring] = self.ring(device, ring, base)

    def ring(self, device: Device, ring: str, base: str) -> dict[str, Any]:
        """``{<ring>_ring_sides_mm: [...]}`` or ``{<ring>_joints_mm: [[x, y, z] * 6]}``."""
        found: dict[str, Any] = {}
        joints: dict[int, list[float]] = {}
        known = frozenset({c.RING_SIDES, *c.JOINTS})
        for p, prop in enumerate(device.property or []):
            pointer = f"{base}.property[{p}]"
            _, code = _our_code(prop.type, (c.FIXATOR_SYSTEM,), known, f"{pointer}.type")
            values = [
                _quantity(q, c.MM, f"{pointer}.valueQuantity[{k}]")
                for k, q in enumerate(prop.valueQuantity or [])
            ]
            loc: Loc
            if code == c.RING_SIDES:
                field, loc = f"{ring}_ring_sides_mm", ("frame", f"{ring}_ring_sides_mm")
                if field in found:
                    raise _fail("duplicate", f"a second {code} property", f"{pointer}.type")
                found[field] = values
            else:
                k = c.JOINTS.index(code)
                field, loc = f"{ring}_joints_mm", ("frame", f"{ring}_joints_mm", k)
                if k in joints:
                    raise _fail("duplicate", f"a second {code} property", f"{pointer}.type")
                joints[k] = values
                self.origins.add(("frame", field), f"{base}.property")
            self.origins.add(loc, f"{pointer}.valueQuantity")
            for k_value in range(len(values)):
                self.origins.add((*loc, k_value), f"{pointer}.valueQuantity[{k_value}].value")
        if joints:
            missing = [c.JOINTS[k] for k in range(6) if k not in joints]
            if missing:
                raise _fail(
                    "missing_value", f"the ring's {', '.join(missing)} missing", f"{base}.property"
                )
            found[f"{ring}_joints_mm"] = [joints[k] for k in range(6)]
        if not found:
            raise _fail(
                "missing_value",
                f"a ring needs its {c.RING_SIDES} (or {c.JOINTS[0]}..{c.JOINTS[-1]}) property",
                f"{base}.property",
            )
        return found

    def service_request(self, request: ServiceRequest, base: str) -> None:
        if self.correction is not None:
            raise _fail("duplicate", "a second ServiceRequest", base)
        if request.status in _REFUSED_REQUEST_STATUSES:
            raise _fail(
                "invalid_value", f"a {request.status} request is not planned", f"{base}.status"
            )
        _our_code(request.code, (c.FIXATOR_SYSTEM,), frozenset({c.CORRECTION_PLAN}), f"{base}.code")
        self.subject(request.subject, f"{base}.subject")
        correction: dict[str, Any] = {}
        self.origins.add(("correction",), base)
        for name in ("occurrencePeriod", "occurrenceTiming"):
            if getattr(request, name) is not None:
                raise _fail(
                    "unsupported_element", "the start date is occurrenceDateTime", f"{base}.{name}"
                )
        start: object = request.occurrenceDateTime
        if start is not None:
            pointer = f"{base}.occurrenceDateTime"
            if isinstance(start, dt.datetime) or not isinstance(start, dt.date):
                raise _fail(
                    "invalid_value",
                    "the start date is a full date without time (YYYY-MM-DD)",
                    pointer,
                )
            correction["start_date"] = start.isoformat()
            self.origins.add(("correction", "start_date"), pointer)
        seen = False
        for e, ext in enumerate(request.extension or []):
            pointer = f"{base}.extension[{e}]"
            if ext.url == c.EXT_CORRECTION:
                if seen:
                    raise _fail("duplicate", "a second correction-options extension", pointer)
                seen = True
                self.options(ext, pointer, correction)
            elif ext.url == c.EXT_MEASUREMENT_SD:
                self.measurement_sd(ext, pointer)
            elif ext.url is not None and ext.url.startswith(c.BASE):
                raise _fail(
                    "unknown_extension",
                    f"{ext.url} is not an extension of the service",
                    f"{pointer}.url",
                )
        self.correction = correction

    def measurement_sd(self, ext: Extension, base: str) -> None:
        code: str | None = None
        sd: Quantity | None = None
        sd_pointer = ""
        for s, sub in enumerate(ext.extension or []):
            pointer = f"{base}.extension[{s}]"
            if sub.url == c.SUB_MEASUREMENT:
                if code is not None:
                    raise _fail("duplicate", f"a second {sub.url}", pointer)
                if sub.valueCoding is None:
                    raise _value_error(sub, pointer, "valueCoding")
                coding = sub.valueCoding
                at = f"{pointer}.valueCoding"
                if coding.system != c.MEASUREMENT_SYSTEM:
                    raise _fail("unknown_code", f"needs a coding of {c.MEASUREMENT_SYSTEM}", at)
                if coding.code not in c.MEASUREMENT_CODES:
                    raise _fail(
                        "unknown_code",
                        f"{coding.code!r} is not a code of {coding.system}",
                        f"{at}.code",
                    )
                code = coding.code
            elif sub.url == c.SUB_SD:
                if sd is not None:
                    raise _fail("duplicate", f"a second {sub.url}", pointer)
                if sub.valueQuantity is None:
                    raise _value_error(sub, pointer, "valueQuantity")
                sd, sd_pointer = sub.valueQuantity, f"{pointer}.valueQuantity"
            else:
                raise _fail(
                    "unknown_extension",
                    f"{sub.url!r} is not part of a measurement SD",
                    f"{pointer}.url",
                )
        if code is None or sd is None:
            raise _fail(
                "missing_value",
                f"a measurement SD needs its {c.SUB_MEASUREMENT} and {c.SUB_SD}",
                f"{base}.extension",
            )
        field, unit = c.MEASUREMENT_CODES[code]
        self.sd = {} if self.sd is None else self.sd
        if field in self.sd:
            raise _fail("duplicate", f"a second SD of {code}", base)
        self.sd[field] = _quantity(sd, unit, sd_pointer)
        self.origins.add(("uncertainty",), base)
        self.origins.add(("uncertainty", "sd", field), f"{sd_pointer}.value")

    def options(self, ext: Extension, base: str, correction: dict[str, Any]) -> None:
        structures: list[dict[str, Any]] = []
        overrides: list[str] = []
        for s, sub in enumerate(ext.extension or []):
            pointer = f"{base}.extension[{s}]"
            if sub.url == c.SUB_OVERRIDE:
                self.origins.add(
                    ("correction", "overrides", len(overrides)), f"{pointer}.valueCode"
                )
                self.origins.add(("correction", "overrides"), pointer)
                overrides.append(_code(sub, pointer))
                continue
            if sub.url == c.SUB_STRUCTURE:
                self.origins.add(("correction", "structures_at_risk"), pointer)
                structures.append(self.structure(sub, pointer, len(structures)))
                continue
            fields = {
                c.SUB_STEPS: "steps",
                c.SUB_PER_DAY: "adjustments_per_day",
                c.SUB_MAX_RATE: "max_rate_mm_per_day",
                c.SUB_TRAJECTORY: "trajectory",
                c.SUB_LATENCY: "latency_days",
                c.SUB_CHECKUP_EVERY: "checkup_every_days",
                c.SUB_TRIALS: "uncertainty_trials",
            }
            field = fields.get(sub.url or "")
            if field is None:
                raise _fail(
                    "unknown_extension", f"{sub.url!r} is not a correction option", f"{pointer}.url"
                )
            if field in correction:
                raise _fail("duplicate", f"a second {sub.url}", pointer)
            if field in (
                "steps",
                "adjustments_per_day",
                "latency_days",
                "checkup_every_days",
                "uncertainty_trials",
            ):
                value: Any = _integer(sub, pointer)
                element = "valuePositiveInt" if sub.valuePositiveInt is not None else "valueInteger"
            elif field == "trajectory":
                value, element = _code(sub, pointer), "valueCode"
            else:
                value, element = _rate(sub, pointer), "valueQuantity.value"
            correction[field] = value
            self.origins.add(("correction", field), f"{pointer}.{element}")
        if structures:
            correction["structures_at_risk"] = structures
        if overrides:
            correction["overrides"] = overrides

    def structure(self, ext: Extension, base: str, n: int) -> dict[str, Any]:
        found: dict[str, Any] = {}
        position: dict[str, float] = {}
        loc: Loc = ("correction", "structures_at_risk", n)
        self.origins.add(loc, base)
        for t, sub in enumerate(ext.extension or []):
            pointer = f"{base}.extension[{t}]"
            url = sub.url or ""
            if url in found or url in position:
                raise _fail("duplicate", f"a second {url}", pointer)
            if url == c.SUB_NAME:
                if sub.valueString is None:
                    raise _value_error(sub, pointer, "valueString")
                found[url] = sub.valueString
                self.origins.add((*loc, "name"), f"{pointer}.valueString")
            elif url in c.SUB_POSITION:
                if sub.valueQuantity is None:
                    raise _value_error(sub, pointer, "valueQuantity")
                position[url] = _quantity(sub.valueQuantity, c.MM, f"{pointer}.valueQuantity")
                k = c.SUB_POSITION.index(url)
                self.origins.add((*loc, "position_mm", k), f"{pointer}.valueQuantity.value")
            elif url == c.SUB_MAX_RATE:
                found[url] = _rate(sub, pointer)
                self.origins.add((*loc, "max_rate_mm_per_day"), f"{pointer}.valueQuantity.value")
            else:
                raise _fail(
                    "unknown_extension",
                    f"{url!r} is not part of a structure at risk",
                    f"{pointer}.url",
                )
        missing = [
            name
            for name in (c.SUB_NAME, *c.SUB_POSITION)
            if name not in found and name not in position
        ]
        if missing:
            raise _fail(
                "missing_value",
                f"a structure at risk needs {', '.join(missing)}",
                f"{base}.extension",
            )
        structure: dict[str, Any] = {
            "name": found[c.SUB_NAME],
            "position_mm": [position[axis] for axis in c.SUB_POSITION],
        }
        if c.SUB_MAX_RATE in found:
            structure["max_rate_mm_per_day"] = found[c.SUB_MAX_RATE]
        return structure

    # --- the request ----------------------------------------------------------------------

    def request(self) -> dict[str, Any]:
        if self.case is None:
            raise _fail(
                "missing_observation",
                f"no Observation of {c.MOUNTING_CASE} ({c.FIXATOR_SYSTEM})",
                "Bundle.entry",
            )
        for field in _missing(self.case, self.measurements, clinical=self.deformity is not None):
            raise _fail(
                "missing_observation",
                f"mounting case {self.case} needs an Observation of {c.MEASUREMENT_FIELDS[field]} "
                f"({c.MEASUREMENT_SYSTEM})",
                "Bundle.entry",
            )
        for kind, ring in _RING_FIELDS.items():
            if ring not in self.rings:
                raise _fail(
                    "missing_device", f"no Device of {kind} ({c.FIXATOR_SYSTEM})", "Bundle.entry"
                )
        assert self.patient is not None  # every Observation has its subject
        request: dict[str, Any] = {
            "patient_ref": self.patient[1],
            "frame": {**self.rings["proximal"], **self.rings["distal"]},
            "mounting_case": self.case,
            "measurements": dict(self.measurements),
            "correction": {} if self.correction is None else self.correction,
        }
        if self.deformity is not None:
            request["deformity"] = self.deformity
        if self.frame_state is not None:
            request["frame_state"] = self.frame_state
        if self.sd is not None:
            request["uncertainty"] = {"sd": self.sd}
        if self.surgeon is not None and self.clinic is None:
            raise _fail(
                "missing_value",
                "the surgeon (Practitioner) belongs to a clinic Organization the Bundle lacks",
                self.surgeon_pointer,
            )
        if self.clinic is not None:
            request["clinic"] = {
                **self.clinic,
                **({} if self.surgeon is None else {"surgeon": self.surgeon}),
            }
        return request


def _missing(case: int, measurements: dict[str, float], *, clinical: bool) -> Iterator[str]:
    """The measurements ``case`` needs and the Bundle lacks (with a clinical deformity, the six
    deformity measurements come from it)."""
    given = set(measurements) | (set(DEFORMITY_FIELDS) if clinical else set())
    yield from (field for field in REQUIRED[case] if field not in given)
    if case == 3 and "b_mm" not in measurements and "b_L_mm" not in measurements:
        yield "b_L_mm"


def _component_value_error(
    part: ObservationComponent, pointer: str, expected: str
) -> FhirInputError:
    other = _value_element(part)
    if other is not None:
        return _fail("wrong_value_type", f"the component is a {expected}", f"{pointer}.{other}")
    return _fail("missing_value", f"the component needs its {expected}", pointer)


def _value_error(ext: Extension, pointer: str, expected: str) -> FhirInputError:
    other = _value_element(ext)
    if other is not None:
        return _fail("wrong_value_type", f"{ext.url} is a {expected}", f"{pointer}.{other}")
    return _fail("missing_value", f"{ext.url} needs its {expected}", pointer)


def _integer(ext: Extension, pointer: str) -> int:
    for value in (ext.valueInteger, ext.valuePositiveInt):
        if value is not None:
            return int(value)
    raise _value_error(ext, pointer, "valueInteger")


def _code(ext: Extension, pointer: str) -> str:
    if ext.valueCode is None:
        raise _value_error(ext, pointer, "valueCode")
    return str(ext.valueCode)


def _rate(ext: Extension, pointer: str) -> float:
    if ext.valueQuantity is None:
        raise _value_error(ext, pointer, "valueQuantity")
    return _quantity(ext.valueQuantity, c.MM_PER_DAY, f"{pointer}.valueQuantity")


def _check(request: dict[str, Any], origins: _Origins) -> None:
    """Refuse what the plan request refuses, pointing at the element the value came from."""
    try:
        plan_request(request)
    except ValidationError as exc:
        error = exc.errors()[0]
        loc = tuple(error["loc"])
        field = ".".join(str(part) for part in loc) or "the request"
        raise _fail(
            "invalid_value",
            f"{field}: {error.get('msg', 'invalid')}",
            origins.pointer(loc, error["type"]),
        ) from None


def plan_request_from_bundle(
    bundle_json: bytes | dict[str, Any], *, patient_identifier_system: str | None = None
) -> dict[str, Any]:
    """The plan request (a ``PlanRequest`` JSON body) a FHIR R4B Bundle carries.

    ``bundle_json`` is the body as received (bytes of JSON) or already parsed. The Bundle
    (type ``collection``) holds one Observation of the mounting case, one per measurement
    (lengths in mm, angles in deg, UCUM), a Device per ring, at most one ServiceRequest with
    the correction options and optionally Patient resources; CarePlan and Provenance entries
    (as ``plan_bundle`` writes them) are read over. Every resource names the same patient;
    with ``patient_identifier_system`` given, by an identifier of that system.

    The answer passes :func:`~service.schemas.plan_request`; anything else raises
    :class:`~service.fhir.errors.FhirInputError`.
    """
    raw = _load(bundle_json)
    _precheck(raw)
    bundle = _validate(raw)
    if bundle.type != "collection":
        raise _fail(
            "bundle_type", f"type {bundle.type!r}: a plan request is a collection", "Bundle.type"
        )
    reader = _Reader(bundle, patient_identifier_system)
    request = reader.read()
    _check(request, reader.origins)
    return request
