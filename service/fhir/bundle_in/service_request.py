"""The ``ServiceRequest`` of the correction options read (:class:`ServiceRequestReader`): the
options, the measurements' standard deviations, the structures at risk."""

from __future__ import annotations

import datetime as dt
from typing import Any

from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.quantity import Quantity
from fhir.resources.R4B.servicerequest import ServiceRequest

from service.fhir import codes as c
from service.fhir.bundle_in.elements import (
    REFUSED_REQUEST_STATUSES,
    Loc,
    code_value,
    fail,
    integer_value,
    our_code,
    quantity_value,
    rate_value,
    value_error,
)
from service.fhir.bundle_in.entries import EntryReader


class ServiceRequestReader(EntryReader):
    """The ServiceRequest of the Bundle."""

    def service_request(self, request: ServiceRequest, base: str) -> None:
        if self.correction is not None:
            raise fail("duplicate", "a second ServiceRequest", base)
        if request.status in REFUSED_REQUEST_STATUSES:
            raise fail(
                "invalid_value", f"a {request.status} request is not planned", f"{base}.status"
            )
        our_code(request.code, (c.FIXATOR_SYSTEM,), frozenset({c.CORRECTION_PLAN}), f"{base}.code")
        self.subject(request.subject, f"{base}.subject")
        correction: dict[str, Any] = {}
        self.origins.add(("correction",), base)
        for name in ("occurrencePeriod", "occurrenceTiming"):
            if getattr(request, name) is not None:
                raise fail(
                    "unsupported_element", "the start date is occurrenceDateTime", f"{base}.{name}"
                )
        start: object = request.occurrenceDateTime
        if start is not None:
            pointer = f"{base}.occurrenceDateTime"
            if isinstance(start, dt.datetime) or not isinstance(start, dt.date):
                raise fail(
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
                    raise fail("duplicate", "a second correction-options extension", pointer)
                seen = True
                self.options(ext, pointer, correction)
            elif ext.url == c.EXT_MEASUREMENT_SD:
                self.measurement_sd(ext, pointer)
            elif ext.url is not None and ext.url.startswith(c.BASE):
                raise fail(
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
                    raise fail("duplicate", f"a second {sub.url}", pointer)
                if sub.valueCoding is None:
                    raise value_error(sub, pointer, "valueCoding")
                coding = sub.valueCoding
                at = f"{pointer}.valueCoding"
                if coding.system != c.MEASUREMENT_SYSTEM:
                    raise fail("unknown_code", f"needs a coding of {c.MEASUREMENT_SYSTEM}", at)
                if coding.code not in c.MEASUREMENT_CODES:
                    raise fail(
                        "unknown_code",
                        f"{coding.code!r} is not a code of {coding.system}",
                        f"{at}.code",
                    )
                code = coding.code
            elif sub.url == c.SUB_SD:
                if sd is not None:
                    raise fail("duplicate", f"a second {sub.url}", pointer)
                if sub.valueQuantity is None:
                    raise value_error(sub, pointer, "valueQuantity")
                sd, sd_pointer = sub.valueQuantity, f"{pointer}.valueQuantity"
            else:
                raise fail(
                    "unknown_extension",
                    f"{sub.url!r} is not part of a measurement SD",
                    f"{pointer}.url",
                )
        if code is None or sd is None:
            raise fail(
                "missing_value",
                f"a measurement SD needs its {c.SUB_MEASUREMENT} and {c.SUB_SD}",
                f"{base}.extension",
            )
        field, unit = c.MEASUREMENT_CODES[code]
        self.sd = {} if self.sd is None else self.sd
        if field in self.sd:
            raise fail("duplicate", f"a second SD of {code}", base)
        self.sd[field] = quantity_value(sd, unit, sd_pointer)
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
                overrides.append(code_value(sub, pointer))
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
                raise fail(
                    "unknown_extension", f"{sub.url!r} is not a correction option", f"{pointer}.url"
                )
            if field in correction:
                raise fail("duplicate", f"a second {sub.url}", pointer)
            if field in (
                "steps",
                "adjustments_per_day",
                "latency_days",
                "checkup_every_days",
                "uncertainty_trials",
            ):
                value: Any = integer_value(sub, pointer)
                element = "valuePositiveInt" if sub.valuePositiveInt is not None else "valueInteger"
            elif field == "trajectory":
                value, element = code_value(sub, pointer), "valueCode"
            else:
                value, element = rate_value(sub, pointer), "valueQuantity.value"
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
                raise fail("duplicate", f"a second {url}", pointer)
            if url == c.SUB_NAME:
                if sub.valueString is None:
                    raise value_error(sub, pointer, "valueString")
                found[url] = sub.valueString
                self.origins.add((*loc, "name"), f"{pointer}.valueString")
            elif url in c.SUB_POSITION:
                if sub.valueQuantity is None:
                    raise value_error(sub, pointer, "valueQuantity")
                position[url] = quantity_value(sub.valueQuantity, c.MM, f"{pointer}.valueQuantity")
                k = c.SUB_POSITION.index(url)
                self.origins.add((*loc, "position_mm", k), f"{pointer}.valueQuantity.value")
            elif url == c.SUB_MAX_RATE:
                found[url] = rate_value(sub, pointer)
                self.origins.add((*loc, "max_rate_mm_per_day"), f"{pointer}.valueQuantity.value")
            else:
                raise fail(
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
            raise fail(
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
