"""A plan as a page reads it: visible to the caller, or a 404 page (the same either way, as
in the API); its read recorded in the audit log; one of its check-ups, or a 404 page."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.dependencies import request_origin
from service.plans import access
from service.plans.checkups import service as checkups
from service.schemas import Plan
from service.schemas.checkup import CheckupOut
from service.web.access import Caller, PageRefusal, page
from service.web.roles import PLAN_PAGES

__all__ = ["PlanReader", "plan_checkup", "record_read", "visible_plan"]

PlanReader = Annotated[Caller, Depends(page(*PLAN_PAGES, action="plan.read"))]


def _not_found(plan_id: str) -> PageRefusal:
    return PageRefusal(404, "No such plan", "There is no plan with this id.", record=False)


def visible_plan(
    request: Request, caller: Caller, session: Session, plan_id: str, *, action: str
) -> tuple[Plan, str]:
    """The plan and its stored text, if it exists and the caller may read it; else a 404
    (the same either way, as in the API; a plan hidden from its caller is recorded)."""
    origin = request_origin(request, caller.principal)
    record = access.plan_for(caller.principal, session, plan_id, origin=origin, action=action)
    if record is None:
        raise _not_found(plan_id)
    return Plan.model_validate_json(record.plan_json), record.plan_json


def record_read(
    request: Request,
    caller: Caller,
    session: Session,
    plan_id: str,
    text: str,
    *,
    action: str = "plan.read",
) -> None:
    """Audit a page's read of ``text`` (the stored document it shows) of plan ``plan_id``."""
    audit.record(
        session,
        request_origin(request, caller.principal),
        action=action,
        plan_id=plan_id,
        document_sha256=sha256_hex(text),
    )


def plan_checkup(session: Session, plan_id: str, checkup_id: str) -> CheckupOut:
    """The check-up ``checkup_id`` of the plan ``plan_id`` (already found visible); a 404 page
    if the plan has no such check-up (as the API's ``checkup_not_found``)."""
    found = checkups.checkup_of(session, plan_id, checkup_id)
    if found is None:
        raise PageRefusal(
            404, "No such check-up", "This plan has no check-up with this id.", record=False
        )
    return found
