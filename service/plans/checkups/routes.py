"""A plan's check-ups: record one (``POST /v1/plans/{plan_id}/checkups``) and list them.

Who may: a key that may record check-ups records one on a plan it may see; whoever may read
the plan lists its check-ups. A plan hidden from the caller is 404, as for the plan itself.
Every recording and listing is appended to the audit log before it is answered.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response

from service.audit import service as audit
from service.auth.dependencies import request_origin, require_roles
from service.auth.principal import Principal
from service.body_checks import ParsedBodyRoute
from service.deps import RawBodyDep, SessionDep, SettingsDep
from service.plans.checkups.service import checkup_document, checkups_of, store_checkup
from service.plans.visibility import PlanId, visible_record
from service.problems import problem_responses
from service.roles import READ_PLANS, RECORD_CHECKUPS
from service.schemas import Plan
from service.schemas.checkup import CheckupOut, CheckupPage, CheckupRequest

__all__ = ["router"]

# JSON bodies are validated as the body check parsed them (not parsed twice)
router = APIRouter(prefix="/v1/plans", tags=["plans"], route_class=ParsedBodyRoute)

CheckupWriter = Annotated[
    Principal, Depends(require_roles(*RECORD_CHECKUPS, action="checkup.create"))
]
#: Listing a plan's check-ups is a read of the plan (its action is recorded as
#: ``checkup.list``).
Reader = Annotated[Principal, Depends(require_roles(*READ_PLANS, action="plan.read"))]


@router.post(
    "/{plan_id}/checkups",
    status_code=201,
    operation_id="create_checkup",
    summary="Record a check-up: the strut readings found, against the plan",
    response_model=CheckupOut,
    responses=problem_responses(400, 404, 413, 415, 422, 500, 503),
)
def create_checkup(
    principal: CheckupWriter,
    request: Request,
    plan_id: PlanId,
    body: CheckupRequest,
    raw_body: RawBodyDep,
    settings: SettingsDep,
    session: SessionDep,
) -> Response:
    """Compare the readings found with the plan's for that day, name the likely slip per
    strut, and store the check-up (insert-only, audited)."""
    origin = request_origin(request, principal)
    record = visible_record(principal, origin, session, plan_id, action="checkup.create")
    plan = Plan.model_validate_json(record.plan_json)
    checkup = checkup_document(plan, body, settings)
    text = store_checkup(session, origin, checkup, request_json=raw_body.decode("utf-8"))
    return Response(text, status_code=201, media_type="application/json")


@router.get(
    "/{plan_id}/checkups",
    operation_id="list_checkups",
    summary="A plan's check-ups, in the order recorded",
    response_model=CheckupPage,
    responses=problem_responses(404, 422, 500, 503),
)
def list_checkups(
    principal: Reader, request: Request, plan_id: PlanId, session: SessionDep
) -> CheckupPage:
    """Every check-up of the plan (readable by whoever may read the plan)."""
    origin = request_origin(request, principal)
    visible_record(principal, origin, session, plan_id, action="checkup.list")
    items = checkups_of(session, plan_id)
    audit.record(session, origin, action="checkup.list", plan_id=plan_id)
    return CheckupPage(items=items)
