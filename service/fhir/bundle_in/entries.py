"""The reader's pass over a Bundle's entries (:class:`EntryReader`): what it has read so far,
and the patient every resource must name (by an identifier of the hospital's system, when
one is given)."""

from __future__ import annotations

from typing import Any

from fhir.resources.R4B.bundle import Bundle
from fhir.resources.R4B.patient import Patient
from fhir.resources.R4B.reference import Reference

from service.fhir.bundle_in.elements import (
    Origins,
    PatientId,
    fail,
)


class EntryReader:
    """One pass over the entries, building the request and the origin of each value: the
    state, and the patient the entries name."""

    def __init__(self, bundle: Bundle, patient_identifier_system: str | None) -> None:
        self.entries = list(enumerate(bundle.entry or []))
        self.system = patient_identifier_system
        self.origins = Origins()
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

    def _patient_of(self, ref: Reference, pointer: str) -> tuple[PatientId, str]:
        """The patient a reference names and the pointer of the identifier that names it."""
        if ref.identifier is not None and ref.identifier.value is not None:
            return (ref.identifier.system, ref.identifier.value), f"{pointer}.identifier"
        if ref.reference is None:
            raise fail("missing_subject", "the reference names no patient identifier", pointer)
        target = self.by_url.get(ref.reference)
        if target is None:
            raise fail(
                "unresolved_reference",
                f"{ref.reference!r} is not the fullUrl of an entry of this Bundle",
                f"{pointer}.reference",
            )
        j, resource = target
        if not isinstance(resource, Patient):
            raise fail(
                "wrong_resource_type", "the subject must be a Patient", f"{pointer}.reference"
            )
        for k, ident in enumerate(resource.identifier or []):
            if ident.value is not None and (self.system is None or ident.system == self.system):
                return (ident.system, ident.value), f"Bundle.entry[{j}].resource.identifier[{k}]"
        raise fail(
            "patient_identifier_system" if self.system else "missing_subject",
            "the Patient has no identifier" + (f" of system {self.system}" if self.system else ""),
            f"Bundle.entry[{j}].resource.identifier",
        )

    def subject(self, ref: Reference | None, pointer: str, *, required: bool = True) -> None:
        """Check that ``ref`` names the Bundle's one patient (the first subject read)."""
        if ref is None:
            if required:
                raise fail("missing_subject", "the patient must be named", pointer)
            return
        if ref.type is not None and ref.type != "Patient":
            raise fail("wrong_resource_type", "the subject must be a Patient", f"{pointer}.type")
        patient, ident_pointer = self._patient_of(ref, pointer)
        if self.system is not None and patient[0] != self.system:
            raise fail(
                "patient_identifier_system",
                f"patients are identified in {self.system}",
                f"{ident_pointer}.system",
            )
        if self.patient is None:
            self.patient, self.patient_pointer = patient, ident_pointer
            self.origins.add(("patient_ref",), f"{ident_pointer}.value")
        elif patient != self.patient:
            raise fail(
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
                raise fail(
                    "mixed_patients",
                    f"this Patient is not {self.patient[1]!r} ({self.patient[0]}), whom the "
                    "Bundle is about",
                    f"Bundle.entry[{i}].resource",
                )
