"""The problem document (RFC 9457) as the API sends it: its media type and base, its models, the
exception that carries one (:class:`HTTPProblem`) and :func:`problem`, which builds one."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from http import HTTPStatus
from typing import Any, Final

from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

PROBLEM_JSON: Final = "application/problem+json"
PROBLEM_BASE: Final = "https://gsfixator.example/problems/"
REQUEST_ID_HEADER: Final = "X-Request-ID"


class FieldProblem(BaseModel):
    """One invalid input."""

    model_config = ConfigDict(extra="forbid")

    pointer: str | None = Field(
        None, description="RFC 6901 JSON Pointer into the request body ('' = the whole body)."
    )
    parameter: str | None = Field(None, description="The query or path parameter, if not body.")
    expression: str | None = Field(
        None,
        description=(
            "Where in a FHIR Bundle (FHIRPath, e.g. Bundle.entry[3].resource.valueQuantity.unit), "
            "for a request sent as application/fhir+json."
        ),
    )
    detail: str = Field(..., description="What is wrong with it.")
    code: str = Field(..., description="Machine-readable kind (pydantic's or the core's).")


class Problem(BaseModel):
    """An RFC 9457 problem details object (media type application/problem+json)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(..., description="URI of the kind of problem.")
    title: str = Field(..., description="Short summary of the kind of problem.")
    status: int = Field(..., description="The HTTP status code.")
    detail: str = Field(..., description="What happened in this occurrence.")
    instance: str | None = Field(None, description="The request path of this occurrence.")
    request_id: str | None = Field(None, description="The X-Request-ID of the request.")
    code: str | None = Field(None, description="Machine-readable kind of a domain error.")
    errors: list[FieldProblem] | None = Field(None, description="The invalid inputs, if any.")
    values: dict[str, float | str | list[str]] | None = Field(
        None,
        description=(
            "The values behind the problem: the numbers of a domain error (unit in each key), "
            "or, for a 403, the key's `role` and the `allowed_roles` (a list) of the operation."
        ),
    )


class HTTPProblem(Exception):
    """Raise from a route to answer with a problem (shaped by :func:`problem`)."""

    def __init__(
        self,
        status: int,
        code: str,
        detail: str,
        *,
        title: str | None = None,
        errors: Sequence[Mapping[str, Any]] | None = None,
        values: Mapping[str, float | str | list[str] | None] | None = None,
        headers: Mapping[str, str] | None = None,
    ) -> None:
        super().__init__(detail)
        self.body = problem(
            status, code=code, title=title, detail=detail, errors=errors, values=values
        )
        self.headers = dict(headers or {})


class ProblemResponse(JSONResponse):
    """A JSON response with media type ``application/problem+json``."""

    media_type = PROBLEM_JSON


def problem(
    status: int,
    *,
    code: str | None = None,
    title: str | None = None,
    detail: str,
    errors: Sequence[Mapping[str, Any]] | None = None,
    values: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """A problem body. ``code`` gives the type URI; without it the type is ``about:blank``."""
    body: dict[str, Any] = {
        "type": PROBLEM_BASE + code if code else "about:blank",
        "title": title or HTTPStatus(status).phrase,
        "status": status,
        "detail": detail,
    }
    if code:
        body["code"] = code
    if errors:
        body["errors"] = [dict(error) for error in errors]
    if values:
        body["values"] = finite_values(values)
    return body


def finite_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with each non-finite float as its text, which JSON can hold."""
    # JSON has no NaN: a non-finite number is told as text rather than dropped.
    return {
        key: (str(value) if isinstance(value, float) and not math.isfinite(value) else value)
        for key, value in values.items()
    }
