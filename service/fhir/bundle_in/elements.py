"""The readers of one FHIR element of a plan request Bundle: a ``value[x]``, a code of ours, a
quantity in its one documented unit, an extension's integer, code or rate; the refusals they
raise, each naming the element at fault; and where each value of the request came from
(:class:`Origins`), to point at it when the plan request refuses it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.observation import ObservationComponent
from fhir.resources.R4B.quantity import Quantity
from pydantic import BaseModel

from service.fhir import codes as c
from service.fhir.errors import FhirInputError

#: Resource types a plan request Bundle may hold. CarePlan and Provenance are what
#: ``plan_bundle`` adds to a request; they are read over, so a plan Bundle reads as its request.
READ: Final = frozenset(
    {"Observation", "Device", "ServiceRequest", "Patient", "Organization", "Practitioner"}
)
IGNORED: Final = frozenset({"CarePlan", "Provenance"})

OBSERVATION_STATUSES: Final = frozenset({"final", "amended", "corrected"})
REFUSED_REQUEST_STATUSES: Final = frozenset({"revoked", "entered-in-error"})
RING_FIELDS: Final = {c.PROXIMAL_RING: "proximal", c.DISTAL_RING: "distal"}
OUTPUT_DEVICES: Final = frozenset({c.FRAME, c.STRUT, c.SOFTWARE})
#: Errors of a measurement that are about the Observation being there at all, not its value.
CASE_ERRORS: Final = frozenset({"unused_by_case", "ambiguous_for_case", "given_twice"})
#: Observation codes of the fixator system: asked for (mounting case, deformity, frame state)
#: or computed by the plan (read over).
FIXATOR_OBSERVATIONS: Final = frozenset(
    {c.MOUNTING_CASE, c.DEFORMITY, c.FRAME_STATE, *c.PLAN_FIGURES}
)

Loc = tuple[str | int, ...]
PatientId = tuple[str | None, str]


def fail(code: str, detail: str, pointer: str) -> FhirInputError:
    """The refusal of the Bundle: ``code``, what is wrong (``detail``) and the element at fault
    (``pointer``, FHIRPath-style)."""
    return FhirInputError(code, detail, pointer)


def value_element(element: BaseModel) -> str | None:
    """The alias of the ``value[x]`` an Observation or Extension carries, if any."""
    for name, info in type(element).model_fields.items():
        if name.startswith("value") and not name.endswith("__ext"):
            if getattr(element, name) is not None:
                return info.alias or name
    return None


def our_code(
    concept: CodeableConcept | None, systems: Sequence[str], known: frozenset[str], pointer: str
) -> tuple[str, str]:
    """``(system, code)`` of the first coding of one of ``systems``; an unknown code of ours
    or no coding of ours raises ``unknown_code``."""
    for j, coding in enumerate([] if concept is None else concept.coding or []):
        if coding.system in systems:
            if coding.code not in known:
                raise fail(
                    "unknown_code",
                    f"{coding.code!r} is not a code of {coding.system}",
                    f"{pointer}.coding[{j}].code",
                )
            assert coding.system is not None and coding.code is not None
            return coding.system, coding.code
    raise fail("unknown_code", f"needs a coding of {' or '.join(systems)}", pointer)


def quantity_value(q: Quantity, unit: str, pointer: str) -> float:
    """The value of a quantity in ``unit`` (UCUM), refusing any other unit."""
    if q.value is None:
        raise fail("missing_value", "the quantity has no value", f"{pointer}.value")
    if q.comparator is not None:
        raise fail(
            "unsupported_element", "a measurement is exact: no comparator", f"{pointer}.comparator"
        )
    if q.unit is not None and q.unit != unit:
        raise fail("wrong_unit", f"unit {q.unit!r}: the unit is {unit!r}", f"{pointer}.unit")
    if q.system is not None and q.system != c.UCUM:
        raise fail("wrong_unit", f"units are UCUM ({c.UCUM})", f"{pointer}.system")
    if q.code is not None:
        if q.code != unit:
            raise fail(
                "wrong_unit", f"UCUM code {q.code!r}: the unit is {unit!r}", f"{pointer}.code"
            )
        if q.system is None:
            raise fail("wrong_unit", f"a unit code needs its system {c.UCUM}", f"{pointer}.system")
    if q.code is None and q.unit is None:
        raise fail("wrong_unit", f"the quantity has no unit (give {unit!r})", pointer)
    return float(q.value)


def component_value_error(
    part: ObservationComponent, pointer: str, expected: str
) -> FhirInputError:
    """The refusal of an Observation component that lacks its ``expected`` value element, or
    holds another one (then pointed at)."""
    other = value_element(part)
    if other is not None:
        return fail("wrong_value_type", f"the component is a {expected}", f"{pointer}.{other}")
    return fail("missing_value", f"the component needs its {expected}", pointer)


def value_error(ext: Extension, pointer: str, expected: str) -> FhirInputError:
    """The refusal of an extension that lacks its ``expected`` value element, or holds another
    one (then pointed at)."""
    other = value_element(ext)
    if other is not None:
        return fail("wrong_value_type", f"{ext.url} is a {expected}", f"{pointer}.{other}")
    return fail("missing_value", f"{ext.url} needs its {expected}", pointer)


def integer_value(ext: Extension, pointer: str) -> int:
    """An extension's integer (``valueInteger`` or ``valuePositiveInt``)."""
    for value in (ext.valueInteger, ext.valuePositiveInt):
        if value is not None:
            return int(value)
    raise value_error(ext, pointer, "valueInteger")


def code_value(ext: Extension, pointer: str) -> str:
    """An extension's ``valueCode``."""
    if ext.valueCode is None:
        raise value_error(ext, pointer, "valueCode")
    return str(ext.valueCode)


def rate_value(ext: Extension, pointer: str) -> float:
    """An extension's rate, mm/day (its ``valueQuantity`` in ``mm/d``)."""
    if ext.valueQuantity is None:
        raise value_error(ext, pointer, "valueQuantity")
    return quantity_value(ext.valueQuantity, c.MM_PER_DAY, f"{pointer}.valueQuantity")


class Origins:
    """Where each value of the plan request came from, to point at it when it is refused."""

    def __init__(self) -> None:
        self.value: dict[Loc, str] = {}
        self.resource: dict[Loc, str] = {}

    def add(self, loc: Loc, pointer: str, resource: str | None = None) -> None:
        self.value[loc] = pointer
        if resource is not None:
            self.resource[loc] = resource

    def pointer(self, loc: Loc, kind: str) -> str:
        table = self.resource if kind in CASE_ERRORS else self.value
        for end in range(len(loc), -1, -1):
            if loc[:end] in table:
                return table[loc[:end]]
        return "Bundle"
