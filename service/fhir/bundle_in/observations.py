"""The Observations of a plan request read (:class:`ObservationReader`): one per measurement,
the mounting case, the deformity in clinical terms and the frame's readings at mounting, each
with its components."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from fhir.resources.R4B.observation import Observation, ObservationComponent

from service.fhir import codes as c
from service.fhir.bundle_in.elements import (
    FIXATOR_OBSERVATIONS,
    OBSERVATION_STATUSES,
    Loc,
    component_value_error,
    fail,
    our_code,
    quantity_value,
    value_element,
)
from service.fhir.bundle_in.entries import EntryReader


class ObservationReader(EntryReader):
    """The Observations of the Bundle."""

    def observation(self, obs: Observation, base: str) -> None:
        if obs.status not in OBSERVATION_STATUSES:
            raise fail(
                "invalid_value",
                f"status {obs.status!r}: a measurement is final, amended or corrected",
                f"{base}.status",
            )
        system, code = our_code(
            obs.code,
            (c.MEASUREMENT_SYSTEM, c.FIXATOR_SYSTEM),
            frozenset(c.MEASUREMENT_CODES) | FIXATOR_OBSERVATIONS,
            f"{base}.code",
        )
        if (system == c.FIXATOR_SYSTEM) != (code in FIXATOR_OBSERVATIONS):
            raise fail("unknown_code", f"{code!r} is not a code of {system}", f"{base}.code")
        self.subject(obs.subject, f"{base}.subject")
        if code in c.PLAN_FIGURES:  # what plan_bundle computed: read over
            return
        if code in self.seen_codes:
            raise fail("duplicate", f"a second Observation of {code!r}", f"{base}.code")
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
            other = value_element(obs)
            if other is not None:
                raise fail("wrong_value_type", f"{code} is a valueQuantity", f"{base}.{other}")
            raise fail("missing_value", f"{code} needs its valueQuantity", f"{base}.valueQuantity")
        pointer = f"{base}.valueQuantity"
        self.measurements[field] = quantity_value(obs.valueQuantity, unit, pointer)
        self.origins.add(("measurements", field), f"{pointer}.value", f"{base}.code")

    def mounting_case(self, obs: Observation, base: str) -> None:
        concept = obs.valueCodeableConcept
        if concept is None:
            other = value_element(obs)
            if other is not None:
                raise fail(
                    "wrong_value_type",
                    "the mounting case is a valueCodeableConcept",
                    f"{base}.{other}",
                )
            raise fail(
                "missing_value",
                "the mounting case needs its valueCodeableConcept",
                f"{base}.valueCodeableConcept",
            )
        pointer = f"{base}.valueCodeableConcept"
        _, code = our_code(concept, (c.MOUNTING_CASE_SYSTEM,), frozenset({"1", "2", "3"}), pointer)
        self.case = int(code)
        self.origins.add(("mounting_case",), pointer)

    def _components(
        self, obs: Observation, base: str, system: str, known: frozenset[str]
    ) -> Iterator[tuple[str, ObservationComponent, str]]:
        """``(code, component, pointer)`` of each component, each code at most once."""
        if value_element(obs) is not None:
            raise fail(
                "wrong_value_type",
                "the values are in components",
                f"{base}.{value_element(obs)}",
            )
        seen: set[str] = set()
        for k, part in enumerate(obs.component or []):
            pointer = f"{base}.component[{k}]"
            _, code = our_code(part.code, (system,), known, f"{pointer}.code")
            if code in seen:
                raise fail("duplicate", f"a second {code} component", f"{pointer}.code")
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
                    raise component_value_error(part, pointer, "valueCodeableConcept")
                at = f"{pointer}.valueCodeableConcept"
                _, word = our_code(part.valueCodeableConcept, (c.DEFORMITY_TERM_SYSTEM,), words, at)
                found[code] = word
                self.origins.add(("deformity", code), at)
                continue
            unit = c.DEG if code == c.A1_ANGLE else c.DEFORMITY_COMPONENTS[code][2]
            if part.valueQuantity is None:
                raise component_value_error(part, pointer, "valueQuantity")
            value = quantity_value(part.valueQuantity, unit, f"{pointer}.valueQuantity")
            if code == c.A1_ANGLE:
                found["a1_angle_deg"] = value
                self.origins.add(("deformity", "a1_angle_deg"), f"{pointer}.valueQuantity.value")
                continue
            field, word, _ = c.DEFORMITY_COMPONENTS[code]
            if field in found:
                raise fail("duplicate", f"{field} is given by two components", f"{pointer}.code")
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
                    raise component_value_error(part, pointer, "valueQuantity")
                readings[k] = quantity_value(part.valueQuantity, c.MM, f"{pointer}.valueQuantity")
                loc: Loc = ("frame_state", "strut_readings_mm", k)
                self.origins.add(loc, f"{pointer}.valueQuantity.value")
            else:
                k = c.SIZES.index(code)
                if part.valueString is None:
                    raise component_value_error(part, pointer, "valueString")
                sizes[k] = part.valueString
                self.origins.add(("frame_state", "strut_sizes", k), f"{pointer}.valueString")
        missing = [c.READINGS[k] for k in range(6) if k not in readings]
        missing += [c.SIZES[k] for k in range(6) if k not in sizes]
        if missing:
            raise fail(
                "missing_value",
                f"the frame state's {', '.join(missing)} missing",
                f"{base}.component",
            )
        self.frame_state = {
            "strut_sizes": [sizes[k] for k in range(6)],
            "strut_readings_mm": [readings[k] for k in range(6)],
        }
