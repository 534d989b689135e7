"""The printable prescription of a plan, as PDF or as an A4 HTML page, with its check-ups
(recorded as ``schedule.read``, as the API's ``/v1/plans/{id}/schedule.*``)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.dependencies import request_origin
from service.deps import SessionDep
from service.prescriptions import HTML, PDF, plan_checkups, plan_printing, prescription_response
from service.render.parts import Part
from service.schemas import Plan
from service.web.access import Caller, page
from service.web.pages import PREFIX
from service.web.plan_reads import visible_plan
from service.web.roles import PRESCRIPTION_PAGES

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

PrescriptionReader = Annotated[Caller, Depends(page(*PRESCRIPTION_PAGES, action="schedule.read"))]


def _prescription_plan(request: Request, caller: Caller, session: Session, plan_id: str) -> Plan:
    plan, _ = visible_plan(request, caller, session, plan_id, action="schedule.read")
    audit.record(
        session,
        request_origin(request, caller.principal),
        action="schedule.read",
        plan_id=plan_id,
    )
    return plan


@router.get("/plans/{plan_id}/prescription.pdf", name="web_prescription_pdf")
def prescription_pdf(
    request: Request,
    caller: PrescriptionReader,
    plan_id: str,
    session: SessionDep,
    part: Part = "both",
) -> Response:
    """The printable prescription as PDF, with its check-ups: the bytes of
    ``/v1/plans/{id}/schedule.pdf`` (``part`` the patient's sheet, the clinician's report or
    both)."""
    plan = _prescription_plan(request, caller, session, plan_id)
    return prescription_response(
        plan,
        plan_checkups(session, plan_id, PDF),
        PDF,
        plan_printing(session, plan_id, PDF, part),
        request.app.state.rendered,
    )


@router.get("/plans/{plan_id}/prescription.html", name="web_prescription_html")
def prescription_html(
    request: Request,
    caller: PrescriptionReader,
    plan_id: str,
    session: SessionDep,
    part: Part = "both",
) -> Response:
    """The printable prescription as an A4 HTML page, with its check-ups: the page of
    ``/v1/plans/{id}/schedule.html`` (``part`` as for the PDF)."""
    plan = _prescription_plan(request, caller, session, plan_id)
    return prescription_response(
        plan,
        plan_checkups(session, plan_id, HTML),
        HTML,
        plan_printing(session, plan_id, HTML, part),
        request.app.state.rendered,
    )
