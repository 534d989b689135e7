"""The FHIR data types as the Bundles written here fill them: decimals, quantities, codes,
the patient's reference and the plan's identifier, entry URNs derived from the plan id,
instants, dates and periods, and the list of a Bundle's entries."""

from __future__ import annotations

import datetime as dt
import uuid
from decimal import Decimal
from typing import cast

from fhir.resources.R4B.bundle import BundleEntry
from fhir.resources.R4B.codeableconcept import CodeableConcept
from fhir.resources.R4B.coding import Coding
from fhir.resources.R4B.identifier import Identifier
from fhir.resources.R4B.period import Period
from fhir.resources.R4B.quantity import Quantity
from fhir.resources.R4B.reference import Reference
from fhir.resources.R4B.resource import Resource

from service.fhir import codes as c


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


def reference_to(url: str, kind: str, display: str | None = None) -> Reference:
    """A reference to the entry of fullUrl ``url``, a resource of type ``kind``."""
    return Reference(reference=url, type=kind, display=display)


def fhir_instant(moment: dt.datetime) -> dt.datetime:
    """A FHIR instant/dateTime: with a time zone (UTC when it has none)."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=dt.UTC)


def fhir_date(day: dt.date) -> dt.datetime:
    """A FHIR dateTime of day precision (written ``YYYY-MM-DD``). The models take a date
    there but are typed ``datetime``, hence the cast."""
    return cast(dt.datetime, day)


def day_period(day: dt.date) -> Period:
    """A period of one day."""
    return Period(start=fhir_date(day), end=fhir_date(day))


class Entries:
    """The Bundle's entries, in order, each with its ``urn:uuid:`` fullUrl."""

    def __init__(self, seed: str) -> None:
        self.seed = seed
        self.items: list[BundleEntry] = []

    def url(self, name: str) -> str:
        return _urn(self.seed, name)

    def add(self, url: str, resource: Resource) -> str:
        self.items.append(BundleEntry(fullUrl=url, resource=resource))
        return url
