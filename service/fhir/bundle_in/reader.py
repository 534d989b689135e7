"""The whole pass over a Bundle (:class:`Reader`): each entry read by its resource type, then
the plan request put together, with the measurements its mounting case needs and the Bundle
lacks refused."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from fhir.resources.R4B.device import Device
from fhir.resources.R4B.observation import Observation
from fhir.resources.R4B.organization import Organization
from fhir.resources.R4B.patient import Patient
from fhir.resources.R4B.practitioner import Practitioner
from fhir.resources.R4B.servicerequest import ServiceRequest

from service.fhir import codes as c
from service.fhir.bundle_in.elements import (
    IGNORED,
    RING_FIELDS,
    fail,
)
from service.fhir.bundle_in.frame_and_clinic import FrameAndClinicReader
from service.fhir.bundle_in.observations import ObservationReader
from service.fhir.bundle_in.service_request import ServiceRequestReader
from service.schemas import REQUIRED
from service.schemas.measurements import DEFORMITY_FIELDS


class Reader(ObservationReader, FrameAndClinicReader, ServiceRequestReader):
    """One pass over the entries, building the request and the origin of each value."""

    def read(self) -> dict[str, Any]:
        for i, entry in self.entries:
            base = f"Bundle.entry[{i}].resource"
            resource = entry.resource
            if resource is None:
                raise fail("invalid_resource", "an entry without a resource", f"Bundle.entry[{i}]")
            if resource.get_resource_type() in IGNORED or isinstance(resource, Patient):
                continue
            if getattr(resource, "modifierExtension", None):
                raise fail(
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

    def request(self) -> dict[str, Any]:
        if self.case is None:
            raise fail(
                "missing_observation",
                f"no Observation of {c.MOUNTING_CASE} ({c.FIXATOR_SYSTEM})",
                "Bundle.entry",
            )
        for field in _missing(self.case, self.measurements, clinical=self.deformity is not None):
            raise fail(
                "missing_observation",
                f"mounting case {self.case} needs an Observation of {c.MEASUREMENT_FIELDS[field]} "
                f"({c.MEASUREMENT_SYSTEM})",
                "Bundle.entry",
            )
        for kind, ring in RING_FIELDS.items():
            if ring not in self.rings:
                raise fail(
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
            raise fail(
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
