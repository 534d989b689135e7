"""The FHIR edge of the API: Bundles in on plan creation, Bundles out on plan reads.

- :class:`FhirBodyMiddleware` (pure ASGI): a ``POST /v1/plans`` or ``POST
  /v1/plans/{id}/revisions`` sent as ``application/fhir+json`` is turned into the equivalent
  plan request (:func:`service.fhir.plan_request_from_bundle`) before the route reads it, so
  one path validates, plans, stores and audits both forms (the stored request is the plan
  request the Bundle carried). A Bundle it cannot read is a 422 problem whose
  ``errors[].expression`` is the FHIRPath-style location (``Bundle.entry[3].resource...``),
  answered once the route's key and role checks have passed, like any invalid request.
- :func:`wants_fhir`: whether a read asks for the FHIR form (``Accept`` or ``?format=fhir``).
"""

from __future__ import annotations

import json
import re
from typing import Final

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.body_checks import PARSED_BODY
from service.fhir.bundle_in.request import plan_request_from_bundle
from service.fhir.errors import FhirInputError
from service.problems import problem

__all__ = ["FHIR_JSON", "FhirBodyMiddleware", "wants_fhir"]

FHIR_JSON: Final = "application/fhir+json"
#: The routes that take a plan request, which may come as a Bundle.
_PLAN_BODY: Final = re.compile(r"^/v1/plans(/[^/]+/revisions)?/?$")


def wants_fhir(accept: str | None, format_: str | None) -> bool:
    """Whether a plan read asks for its FHIR Bundle: ``?format=fhir``, or an ``Accept`` that
    names ``application/fhir+json`` (with a non-zero quality)."""
    if format_ is not None:
        return format_ == "fhir"
    for part in (accept or "").split(","):
        media, *params = (p.strip() for p in part.split(";"))
        if media.lower() == FHIR_JSON:
            return not any(p.replace(" ", "") in ("q=0", "q=0.0", "q=0.00") for p in params)
    return False


class FhirBodyMiddleware:
    """Turn a FHIR Bundle posted to a plan route into the plan request it carries."""

    def __init__(self, app: ASGIApp, *, patient_identifier_system: str) -> None:
        self.app = app
        self.system = patient_identifier_system

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or scope["method"] != "POST"
            or not _PLAN_BODY.match(scope["path"])
        ):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        media = (headers.get("content-type") or "").split(";")[0].strip().lower()
        if media != FHIR_JSON:
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        try:
            body = plan_request_from_bundle(b"".join(chunks), patient_identifier_system=self.system)
        except FhirInputError as exc:
            # Answered after the route's key check: the route gets an empty request, fails its
            # validation, and the validation handler answers this problem instead.
            scope.setdefault("state", {})["refused_body"] = problem(
                exc.status,
                code=exc.code,
                title="The FHIR Bundle cannot be read as a plan request",
                detail=f"{exc.pointer}: {exc.detail}",
                errors=[{"expression": exc.pointer, "detail": exc.detail, "code": exc.code}],
            )
            body = {}
        raw = json.dumps(body, ensure_ascii=False).encode("utf-8")
        # the route validates (and the audit log hashes) the plan request, not the Bundle the
        # JSON body check parsed: the document it would read from these bytes
        scope.setdefault("state", {})[PARSED_BODY] = json.loads(raw)
        rewritten = [
            (k, v) for k, v in scope["headers"] if k not in (b"content-type", b"content-length")
        ]
        rewritten += [
            (b"content-type", b"application/json"),
            (b"content-length", str(len(raw)).encode()),
        ]
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": raw, "more_body": False}
            return await receive()

        await self.app({**scope, "headers": rewritten}, replay, send)
