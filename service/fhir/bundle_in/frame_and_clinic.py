"""The frame's rings as ``Device`` resources, and the clinic and surgeon as ``Organization``
and ``Practitioner`` (:class:`FrameAndClinicReader`); the Devices a plan Bundle adds (frame,
struts, software) are read over."""

from __future__ import annotations

from typing import Any

from fhir.resources.R4B.device import Device
from fhir.resources.R4B.organization import Organization
from fhir.resources.R4B.practitioner import Practitioner

from service.fhir import codes as c
from service.fhir.bundle_in.elements import (
    OUTPUT_DEVICES,
    RING_FIELDS,
    Loc,
    fail,
    our_code,
    quantity_value,
    value_error,
)
from service.fhir.bundle_in.entries import EntryReader


class FrameAndClinicReader(EntryReader):
    """The Devices, the Organization and the Practitioner of the Bundle."""

    def organization(self, org: Organization, base: str) -> None:
        known = frozenset({c.CLINIC})
        concepts = org.type or []
        if not concepts:
            raise fail("unknown_code", f"needs a type of {c.FIXATOR_SYSTEM}", f"{base}.type")
        our_code(concepts[0], (c.FIXATOR_SYSTEM,), known, f"{base}.type[0]")
        if self.clinic is not None:
            raise fail("duplicate", "a second clinic Organization", base)
        if org.name is None:
            raise fail("missing_value", "the clinic needs its name", f"{base}.name")
        phones = [
            (t, point)
            for t, point in enumerate(org.telecom or [])
            if point.system == "phone" and point.value is not None
        ]
        if not phones:
            raise fail("missing_value", "the clinic needs its phone", f"{base}.telecom")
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
                    raise value_error(ext, pointer, "valueString")
                self.origins.add(("clinic", "call_if", len(lines)), f"{pointer}.valueString")
                lines.append(ext.valueString)
            elif ext.url is not None and ext.url.startswith(c.BASE):
                raise fail(
                    "unknown_extension",
                    f"{ext.url} is not an extension of the service",
                    f"{pointer}.url",
                )
        if lines:
            clinic["call_if"] = lines
        self.clinic = clinic

    def practitioner(self, practitioner: Practitioner, base: str) -> None:
        if self.surgeon is not None:
            raise fail("duplicate", "a second Practitioner (the surgeon)", base)
        names = [n.text for n in practitioner.name or [] if n.text is not None]
        if not names:
            raise fail("missing_value", "the surgeon needs a name with its text", f"{base}.name")
        self.surgeon = names[0]
        self.surgeon_pointer = base
        self.origins.add(("clinic", "surgeon"), f"{base}.name[0].text")

    def device(self, device: Device, base: str) -> None:
        known = frozenset(RING_FIELDS) | OUTPUT_DEVICES
        _, kind = our_code(device.type, (c.FIXATOR_SYSTEM,), known, f"{base}.type")
        self.subject(device.patient, f"{base}.patient", required=False)
        if kind in OUTPUT_DEVICES:
            return
        ring = RING_FIELDS[kind]
        if ring in self.rings:
            raise fail("duplicate", f"a second {kind} Device", f"{base}.type")
        self.rings[ring] = self.ring(device, ring, base)

    def ring(self, device: Device, ring: str, base: str) -> dict[str, Any]:
        """``{<ring>_ring_sides_mm: [...]}`` or ``{<ring>_joints_mm: [[x, y, z] * 6]}``."""
        found: dict[str, Any] = {}
        joints: dict[int, list[float]] = {}
        known = frozenset({c.RING_SIDES, *c.JOINTS})
        for p, prop in enumerate(device.property or []):
            pointer = f"{base}.property[{p}]"
            _, code = our_code(prop.type, (c.FIXATOR_SYSTEM,), known, f"{pointer}.type")
            values = [
                quantity_value(q, c.MM, f"{pointer}.valueQuantity[{k}]")
                for k, q in enumerate(prop.valueQuantity or [])
            ]
            loc: Loc
            if code == c.RING_SIDES:
                field, loc = f"{ring}_ring_sides_mm", ("frame", f"{ring}_ring_sides_mm")
                if field in found:
                    raise fail("duplicate", f"a second {code} property", f"{pointer}.type")
                found[field] = values
            else:
                k = c.JOINTS.index(code)
                field, loc = f"{ring}_joints_mm", ("frame", f"{ring}_joints_mm", k)
                if k in joints:
                    raise fail("duplicate", f"a second {code} property", f"{pointer}.type")
                joints[k] = values
                self.origins.add(("frame", field), f"{base}.property")
            self.origins.add(loc, f"{pointer}.valueQuantity")
            for k_value in range(len(values)):
                self.origins.add((*loc, k_value), f"{pointer}.valueQuantity[{k_value}].value")
        if joints:
            missing = [c.JOINTS[k] for k in range(6) if k not in joints]
            if missing:
                raise fail(
                    "missing_value", f"the ring's {', '.join(missing)} missing", f"{base}.property"
                )
            found[f"{ring}_joints_mm"] = [joints[k] for k in range(6)]
        if not found:
            raise fail(
                "missing_value",
                f"a ring needs its {c.RING_SIDES} (or {c.JOINTS[0]}..{c.JOINTS[-1]}) property",
                f"{base}.property",
            )
        return found
