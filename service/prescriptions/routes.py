"""A plan's prescription, ``GET /v1/plans/{id}/schedule``: JSON (the default), CSV, a printable
A4 HTML page, or PDF, chosen by ``?format=json|csv|html|pdf`` if given (for links and generated
clients), else by content negotiation on ``Accept``.

Every format is rendered from the stored plan, read back as a :class:`~service.schemas.Plan`,
and computes nothing clinical.
"""

from __future__ import annotations

from typing import Annotated, Any, Final, Literal

from fastapi import APIRouter, Depends, Query, Request, Response
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.dependencies import request_origin, require_roles
from service.auth.principal import Principal
from service.deps import SessionDep
from service.plans.negotiation import negotiate
from service.plans.visibility import PlanId, visible_record
from service.prescriptions import (
    CSV,
    FORMATS,
    HTML,
    JSON,
    PDF,
    plan_checkups,
    plan_printing,
    prescription_response,
)
from service.problems import HTTPProblem, Problem, problem_responses
from service.render.parts import Part
from service.roles import READ_SCHEDULES
from service.schemas import Plan
from service.schemas.schedule import PlanSchedule

__all__ = ["OFFERED", "router"]

router = APIRouter(prefix="/v1/plans", tags=["plans"])

OCTET_STREAM: Final = "application/octet-stream"
#: What the route offers, in its order of preference when the client likes several equally.
OFFERED: Final = (JSON, HTML, PDF, CSV)
Format = Annotated[
    Literal["json", "csv", "html", "pdf"] | None,
    Query(
        description=(
            "The media type to answer with, whatever `Accept` says: json (application/json), "
            "csv (text/csv), html (text/html) or pdf (application/pdf). Without it, `Accept` "
            "chooses."
        )
    ),
]

PartQuery = Annotated[
    Part,
    Query(
        description=(
            "Which part of the printed prescription (HTML and PDF): both (the default: the "
            "patient's sheet, then the clinician's report from a new page), patient (the "
            "patient's sheet alone, to hand over) or clinician (the clinician's report alone). "
            "JSON and CSV ignore it."
        )
    ),
]

_STRING = {"type": "string"}
_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": (
            "The prescription, in the media type `?format=` names or, without it, the one the "
            "`Accept` header asks for: "
            "`application/json` (the default, also for `*/*` or no `Accept`), `text/csv` "
            "(RFC 4180, one row per step, header row with units), `text/html` (a printable A4 "
            "page with SVG plots and sign-off fields) or `application/pdf` (the same, plots as "
            "vector drawings)."
        ),
        "content": {
            JSON: {"schema": {"$ref": "#/components/schemas/PlanSchedule"}},
            CSV: {"schema": _STRING},
            HTML: {"schema": _STRING},
            PDF: {"schema": {"type": "string", "format": "binary"}},
        },
    },
    **problem_responses(404, 422, 500, 503),
    406: {
        "model": Problem,
        "description": (
            "No `?format=` was given and `Accept` names none of application/json, text/csv, "
            "text/html, application/pdf."
        ),
    },
}


@router.get(
    "/{plan_id}/schedule",
    operation_id="get_schedule",
    name="get_schedule",
    summary="A plan's prescription: JSON, CSV, printable A4 HTML or PDF (by ?format= or Accept)",
    response_model=PlanSchedule,
    responses=_RESPONSES,
)
def get_schedule(
    principal: Annotated[
        Principal, Depends(require_roles(*READ_SCHEDULES, action="schedule.read"))
    ],
    request: Request,
    plan_id: PlanId,
    session: SessionDep,
    format: Format = None,
    part: PartQuery = "both",
) -> Response:
    """The stored plan's schedule, one row per step (step 0: the struts as set at mounting),
    with each strut's reading, change since the previous step and size, and the strut changes.
    An integration key reads the schedules of its owner's plans only (another's is 404).

    The media type is the one `?format=` names, else the one `Accept` prefers (see the 200
    response). The HTML page prints on A4 with
    the table header repeated on each page; the PDF holds the same content with the plots as
    vector drawings. Nothing is recomputed: every number is the stored plan's.
    """
    media_type = (
        FORMATS[format] if format is not None else negotiate(request.headers.get("accept"), OFFERED)
    )
    if media_type is None:
        raise HTTPProblem(
            406,
            "not_acceptable",
            "The schedule is available as " + ", ".join(OFFERED) + "; Accept names none of them.",
            title="Not acceptable",
        )
    return _schedule_response(principal, request, plan_id, session, media_type, part)


def _schedule_response(
    principal: Principal,
    request: Request,
    plan_id: str,
    session: Session,
    media_type: str,
    part: Part = "both",
) -> Response:
    """The stored plan's schedule as ``media_type``, once the read is admitted and audited."""
    origin = request_origin(request, principal)
    # 404 if there is none, or if it is another owner's and the caller an integration key
    record = visible_record(principal, origin, session, plan_id, action="schedule.read")
    # Recorded before anything is served, so no schedule leaves unrecorded.
    audit.record(session, origin, action="schedule.read", plan_id=plan_id)
    plan = Plan.model_validate_json(record.plan_json)
    response = prescription_response(
        plan,
        plan_checkups(session, plan_id, media_type),
        media_type,
        plan_printing(session, plan_id, media_type, part),
        request.app.state.rendered,
    )
    response.headers["Vary"] = "Accept"
    return response


#: The schedule's fixed-format routes: path suffix, operation id, media types declared (the
#: first is the one served unless ``Accept`` prefers another), and what the 200 holds.
_FIXED: Final = (
    (
        "schedule.pdf",
        "get_schedule_pdf",
        (PDF, OCTET_STREAM),
        "The prescription as a PDF (A4, plots as vector drawings). Declared also as "
        "`application/octet-stream` (the same bytes, sent with that type when `Accept` prefers "
        "it), so that generated clients return it as a file.",
    ),
    (
        "schedule.csv",
        "get_schedule_csv",
        (CSV,),
        "The schedule as CSV (RFC 4180, one row per step, header row with units).",
    ),
    (
        "schedule.html",
        "get_schedule_html",
        (HTML,),
        "The prescription as a printable A4 HTML page with SVG plots and sign-off fields.",
    ),
)


def _fixed_route(suffix: str, operation_id: str, types: tuple[str, ...], what: str) -> None:
    """Register ``GET /v1/plans/{plan_id}/<suffix>``: the schedule in one format, for links
    and for generated clients (which type a response by its first declared media type)."""
    binary = types[0] == PDF
    schema = {"type": "string", "format": "binary"} if binary else _STRING

    def route(
        principal: Annotated[
            Principal, Depends(require_roles(*READ_SCHEDULES, action="schedule.read"))
        ],
        request: Request,
        plan_id: PlanId,
        session: SessionDep,
        part: PartQuery = "both",
    ) -> Response:
        media_type = negotiate(request.headers.get("accept"), types) or types[0]
        rendered = PDF if media_type == OCTET_STREAM else media_type
        response = _schedule_response(principal, request, plan_id, session, rendered, part)
        if media_type != rendered:
            response.headers["Content-Type"] = media_type
        return response

    route.__doc__ = (
        f"{what} The same as `GET /v1/plans/{{id}}/schedule?format={suffix.split('.')[-1]}`; "
        "an integration key reads its owner's plans only (another's is 404)."
    )
    router.add_api_route(
        f"/{{plan_id}}/{suffix}",
        route,
        methods=["GET"],
        operation_id=operation_id,
        name=operation_id,
        summary=f"A plan's prescription as {suffix.split('.')[-1].upper()}",
        response_class=Response,
        responses={
            200: {"description": what, "content": {t: {"schema": schema} for t in types}},
            **problem_responses(404, 422, 500, 503),
        },
    )


for _suffix, _operation_id, _types, _what in _FIXED:
    _fixed_route(_suffix, _operation_id, _types, _what)
