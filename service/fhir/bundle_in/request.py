"""A FHIR R4B Bundle of measurements, frame and correction options read as a plan request.

:func:`plan_request_from_bundle` answers the dict that :func:`~service.schemas.plan_request`
accepts: the very JSON request that gives the same plan (docs/fhir.md has the mapping). Whatever is
wrong with the Bundle raises :class:`~service.fhir.errors.FhirInputError` naming the element
at fault (``Bundle.entry[3].resource.valueQuantity.unit``): a body that is not JSON, a Bundle
the FHIR models refuse, a resource of a type the service does not read, an unknown code, a
unit other than the documented one, two patients, a measurement or ring the mounting case
needs and the Bundle lacks, or a value the plan request refuses."""

from __future__ import annotations

import json
from typing import Any

from fhir.resources.R4B.bundle import Bundle
from pydantic import ValidationError

from service.fhir.bundle_in.elements import (
    IGNORED,
    READ,
    Origins,
    fail,
)
from service.fhir.bundle_in.reader import Reader
from service.fhir.errors import fhirpath
from service.schemas import plan_request


def _load(bundle_json: bytes | dict[str, Any]) -> dict[str, Any]:
    if isinstance(bundle_json, dict):
        return bundle_json
    try:
        loaded = json.loads(bundle_json)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise fail("invalid_json", f"the body is not valid JSON: {exc}", "Bundle") from None
    if not isinstance(loaded, dict):
        raise fail("invalid_resource", "the body is not a FHIR resource (a JSON object)", "Bundle")
    return loaded


def _precheck(raw: dict[str, Any]) -> None:
    """Refuse what the FHIR models would misreport: a body that is no Bundle, an entry of a
    resource type the service does not read (the models answer an unknown type with a bare
    ``KeyError``, a missing one with errors on every element)."""
    kind = raw.get("resourceType")
    if kind != "Bundle":
        raise fail(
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
            raise fail("invalid_resource", "a resource needs its resourceType", pointer)
        if kind not in READ | IGNORED:
            raise fail(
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
        raise fail(
            "invalid_resource", str(error.get("msg", "invalid")), fhirpath(error["loc"])
        ) from None
    except Exception as exc:  # the models raise KeyError, TypeError... on some malformed input
        raise fail(
            "invalid_resource", f"the Bundle is not valid FHIR R4B ({type(exc).__name__})", "Bundle"
        ) from None


def _check(request: dict[str, Any], origins: Origins) -> None:
    """Refuse what the plan request refuses, pointing at the element the value came from."""
    try:
        plan_request(request)
    except ValidationError as exc:
        error = exc.errors()[0]
        loc = tuple(error["loc"])
        field = ".".join(str(part) for part in loc) or "the request"
        raise fail(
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
        raise fail(
            "bundle_type", f"type {bundle.type!r}: a plan request is a collection", "Bundle.type"
        )
    reader = Reader(bundle, patient_identifier_system)
    request = reader.read()
    _check(request, reader.origins)
    return request
