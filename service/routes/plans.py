"""Plans: compute and store (``POST``), fetch (``GET``), list a patient's plans, revise.

Who may: ``integration`` creates plans and revisions and reads (and revises) the plans it
created; another key's plan is 404 to it, exactly as if there were none, so it learns nothing
of plans that are not its own. ``clinician`` reads every plan and lists a patient's plans.
Every creation, replay, read and listing is appended to the audit log before it is answered.
"""

from __future__ import annotations

import base64
import binascii
import json
from datetime import datetime
from typing import Annotated

from fastapi import APIRouter, Depends, Header, Path, Query, Request, Response
from sqlalchemy.orm import Session

from service import audit, creation, keys
from service.auth import Principal, require_roles
from service.compute import plan_content
from service.db.repository import PlanKey, PlanRecord, PlanRepository
from service.deps import PlannerDep, RawBodyDep, RepositoryDep, SessionDep, SettingsDep
from service.idempotency import HEADER, KEY_PATTERN
from service.problems import HTTPProblem, problem_responses
from service.routes.paging import Limit, not_a_cursor, page_size
from service.schemas import Plan, PlanPage, PlanRequest, PlanSummary

router = APIRouter(prefix="/v1/plans", tags=["plans"])

PlanId = Annotated[
    str, Path(max_length=64, pattern=r"^[!-~]+$", description="The plan's id (UUID4).")
]
IdempotencyKey = Annotated[
    str | None,
    Header(
        alias=HEADER,
        pattern=KEY_PATTERN,
        description=(
            "Any 1-255 visible ASCII characters, new for each new request (a UUID4 will do). "
            "Sent again with the same body, the plan it made is answered again (201, the same "
            "document byte for byte, Idempotent-Replayed: true) instead of a second plan; with "
            "another body, 422; while the first is still being served, 409."
        ),
    ),
]
Creator = Annotated[Principal, Depends(require_roles("integration", action="plan.create"))]
Reviser = Annotated[Principal, Depends(require_roles("integration", action="plan.revise"))]
Reader = Annotated[
    Principal, Depends(require_roles("integration", "clinician", action="plan.read"))
]
Lister = Annotated[Principal, Depends(require_roles("clinician", action="plan.list"))]

_CREATED = "The plan as stored; Location names it."


@router.post(
    "",
    status_code=201,
    summary="Compute a correction plan and store it",
    response_model=Plan,
    response_description=_CREATED,
    responses=problem_responses(400, 409, 413, 422, 500, 503),
)
def create_plan(
    principal: Creator,
    request: Request,
    body: PlanRequest,
    raw_body: RawBodyDep,
    settings: SettingsDep,
    session: SessionDep,
    planner: PlannerDep,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """Validate the request, compute the plan, store it (insert only) and return it."""
    stored = creation.store(
        request,
        principal,
        session,
        action="plan.create",
        raw_body=raw_body,
        idempotency_key=idempotency_key,
        parent=None,
        compute=lambda: plan_content(planner, body, settings),
    )
    return _created(request, stored)


@router.post(
    "/{plan_id}/revisions",
    status_code=201,
    summary="Compute a revision of a plan (e.g. after a check-up X-ray) and store it",
    response_model=Plan,
    response_description=_CREATED,
    responses=problem_responses(400, 404, 409, 413, 422, 500, 503),
)
def create_revision(
    principal: Reviser,
    request: Request,
    plan_id: PlanId,
    body: PlanRequest,
    raw_body: RawBodyDep,
    settings: SettingsDep,
    session: SessionDep,
    planner: PlannerDep,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """A new plan whose ``parent_id`` is ``plan_id`` and ``revision`` one more than its parent's.

    The parent is never changed (plans are insert-only); it must be for the same patient.
    """
    parent = _visible(principal, request, session, plan_id, action="plan.revise")
    if parent.summary.patient_ref != body.patient_ref:
        raise HTTPProblem(
            422,
            "patient_mismatch",
            "A revision must be for the patient of the plan it revises.",
            title="Revision for another patient",
            errors=[
                {
                    "pointer": "/patient_ref",
                    "detail": "differs from the revised plan's patient_ref",
                    "code": "patient_mismatch",
                }
            ],
        )
    parent_document = json.loads(parent.plan_json)
    stored = creation.store(
        request,
        principal,
        session,
        action="plan.revise",
        raw_body=raw_body,
        idempotency_key=idempotency_key,
        parent=parent,
        compute=lambda: plan_content(planner, body, settings, parent_document),
    )
    return _created(request, stored)


@router.get(
    "/{plan_id}",
    name="get_plan",
    summary="A stored plan, exactly as it was returned when it was created",
    response_model=Plan,
    responses=problem_responses(404, 422, 500, 503),
)
def get_plan(principal: Reader, request: Request, plan_id: PlanId, session: SessionDep) -> Response:
    """The stored plan document, byte for byte what ``POST /v1/plans`` returned."""
    record = _visible(principal, request, session, plan_id, action="plan.read")
    audit.record(
        session,
        principal,
        action="plan.read",
        request=request,
        plan_id=plan_id,
        document_sha256=audit.sha256_hex(record.plan_json),
    )
    return Response(record.plan_json, media_type="application/json")


@router.get(
    "",
    summary="A patient's plans, newest first, one page at a time",
    response_model=PlanPage,
    responses=problem_responses(422, 500, 503),
)
def list_plans(
    principal: Lister,
    request: Request,
    repository: RepositoryDep,
    session: SessionDep,
    settings: SettingsDep,
    patient_ref: Annotated[
        str,
        Query(
            min_length=1,
            max_length=128,
            pattern=r"^[^\s\x00-\x1f\x7f](?:[^\x00-\x1f\x7f]*[^\s\x00-\x1f\x7f])?$",
            description="Whose plans (as in the plans' patient_ref).",
        ),
    ],
    limit: Limit = None,
    cursor: Annotated[
        str | None,
        Query(max_length=512, description="next_cursor of the previous page."),
    ] = None,
) -> PlanPage:
    """Summaries of the patient's plans; follow ``next_cursor`` until it is null."""
    size = page_size(limit, settings)
    rows, next_key = repository.list(
        patient_ref, limit=size, after=None if cursor is None else _decode_cursor(cursor)
    )
    audit.record(session, principal, action="plan.list", request=request)
    return PlanPage(
        items=[PlanSummary.model_validate(row._asdict()) for row in rows],
        next_cursor=None if next_key is None else _encode_cursor(next_key),
    )


def _visible(
    principal: Principal, request: Request, session: Session, plan_id: str, *, action: str
) -> PlanRecord:
    """The plan, if it exists and ``principal`` may read it; else 404 (the same 404 either
    way; a plan hidden from an integration key is recorded in the audit log)."""
    record = PlanRepository(session).get_record(plan_id)
    if record is None:
        raise _not_found(plan_id)
    if not principal.may_read(record.created_by, lambda key_id: keys.owner_of(session, key_id)):
        audit.record(
            session, principal, action=action, request=request, status=404, plan_id=plan_id
        )
        raise _not_found(plan_id)
    return record


def _created(request: Request, stored: creation.Stored) -> Response:
    location = request.app.url_path_for("get_plan", plan_id=stored.plan_id)
    headers = {"Location": location}
    if stored.replayed:
        headers["Idempotent-Replayed"] = "true"
    return Response(stored.text, status_code=201, media_type="application/json", headers=headers)


def _not_found(plan_id: str) -> HTTPProblem:
    return HTTPProblem(
        404, "plan_not_found", f"There is no plan with id {plan_id!r}.", title="No such plan"
    )


def _encode_cursor(key: PlanKey) -> str:
    raw = json.dumps([key.created_at.isoformat(), key.id], separators=(",", ":"))
    return base64.urlsafe_b64encode(raw.encode()).decode().rstrip("=")


def _decode_cursor(cursor: str) -> PlanKey:
    try:
        padded = cursor + "=" * (-len(cursor) % 4)
        created_at, plan_id = json.loads(base64.urlsafe_b64decode(padded.encode()))
        key = PlanKey(datetime.fromisoformat(created_at), str(plan_id))
    except (ValueError, TypeError, binascii.Error):
        raise not_a_cursor() from None
    if key.created_at.tzinfo is None or "\x00" in key.id:
        raise not_a_cursor()
    return key
