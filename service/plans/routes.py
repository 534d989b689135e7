"""Plans: compute and store (``POST``), fetch (``GET``), list a patient's plans, revise (a
plan's check-ups are served by :mod:`service.plans.checkups.routes`).

Who may: ``integration`` creates plans and revisions, and reads, revises and lists by patient
the plans its owner's keys created (its own, and those of the keys it replaced by rotation);
another owner's plan is 404 to it, exactly as if there were none, and absent from its
listings, so it learns nothing of plans that are not its owner's. ``clinician`` reads every
plan and lists every patient's plans.
Every creation, replay, read and listing is appended to the audit log before it is answered.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, Header, Query, Request, Response

from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.dependencies import request_origin, require_roles
from service.auth.principal import Principal
from service.body_checks import ParsedBodyRoute
from service.deps import RawBodyDep, SessionDep, SettingsDep
from service.fhir import FHIR_JSON, FHIR_JSON_R4B, plan_bundle
from service.fhir.edge import wants_fhir
from service.paging import Limit, page_size
from service.plans import access, store
from service.plans.capacity import planning_slot
from service.plans.checkups import service as checkups
from service.plans.checkups.service import checkup_revision_start
from service.plans.cursor import cursor_of, key_of
from service.plans.deps import PlannerDep
from service.plans.idempotency import HEADER, KEY_PATTERN
from service.plans.limits import spend_plan_budget
from service.plans.service import checked_plan_content
from service.plans.visibility import PlanId, visible_record
from service.problems import HTTPProblem, problem_responses
from service.radiographs.service import check_plan_landmarks
from service.roles import CREATE_PLANS, LIST_PLANS, READ_PLANS
from service.schemas import Plan, PlanPage, PlanRequestBody, PlanSummary
from service.schemas.base import (
    ID_PATTERN,
    MAX_ID_LENGTH,
    MAX_PATIENT_REF_LENGTH,
    PATIENT_REF_PATTERN,
)

__all__ = ["router"]

# JSON bodies are validated as the body check parsed them (not parsed twice)
router = APIRouter(prefix="/v1/plans", tags=["plans"], route_class=ParsedBodyRoute)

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
Creator = Annotated[Principal, Depends(require_roles(*CREATE_PLANS, action="plan.create"))]
Reviser = Annotated[Principal, Depends(require_roles(*CREATE_PLANS, action="plan.revise"))]
Reader = Annotated[Principal, Depends(require_roles(*READ_PLANS, action="plan.read"))]
Lister = Annotated[Principal, Depends(require_roles(*LIST_PLANS, action="plan.list"))]

_CREATED = "The plan as stored; Location names it."


@router.post(
    "",
    operation_id="create_plan",
    dependencies=[Depends(planning_slot)],
    status_code=201,
    summary="Compute a correction plan and store it",
    response_model=Plan,
    response_description=_CREATED,
    responses=problem_responses(400, 409, 413, 422, 429, 500, 503),
)
def create_plan(
    principal: Creator,
    request: Request,
    body: PlanRequestBody,
    raw_body: RawBodyDep,
    settings: SettingsDep,
    session: SessionDep,
    planner: PlannerDep,
    idempotency_key: IdempotencyKey = None,
) -> Response:
    """Validate the request, compute the plan, store it (insert only) and return it."""
    spend_plan_budget(request.app.state.plan_requests, principal.key_id)
    origin = request_origin(request, principal)
    check_plan_landmarks(principal, origin, session, body, action="plan.create")
    stored = store.store(
        session,
        origin,
        action="plan.create",
        request_path=request.url.path,
        raw_body=raw_body,
        idempotency_key=idempotency_key,
        parent=None,
        compute=lambda: checked_plan_content(planner, body, settings),
    )
    return _created(request, stored)


@router.post(
    "/{plan_id}/revisions",
    operation_id="create_revision",
    dependencies=[Depends(planning_slot)],
    status_code=201,
    summary="Compute a revision of a plan (e.g. after a check-up X-ray) and store it",
    response_model=Plan,
    response_description=_CREATED,
    responses=problem_responses(400, 404, 409, 413, 422, 429, 500, 503),
)
def create_revision(
    principal: Reviser,
    request: Request,
    plan_id: PlanId,
    body: PlanRequestBody,
    raw_body: RawBodyDep,
    settings: SettingsDep,
    session: SessionDep,
    planner: PlannerDep,
    idempotency_key: IdempotencyKey = None,
    checkup_id: Annotated[
        str | None,
        Query(
            max_length=MAX_ID_LENGTH,
            pattern=ID_PATTERN,
            description=(
                "A check-up of this plan: the revision then starts from its readings, on its "
                "day (mid-course included), instead of from the parent's last step."
            ),
        ),
    ] = None,
) -> Response:
    """A new plan whose ``parent_id`` is ``plan_id`` and ``revision`` one more than its parent's.

    The parent is never changed (plans are insert-only); it must be for the same patient.
    """
    spend_plan_budget(request.app.state.plan_requests, principal.key_id)
    origin = request_origin(request, principal)
    record = visible_record(principal, origin, session, plan_id, action="plan.revise")
    if record.summary.patient_ref != body.patient_ref:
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
    parent = Plan.model_validate_json(record.plan_json)
    start = None
    if checkup_id is not None:
        found = checkups.checkup_of(session, plan_id, checkup_id)
        if found is None:
            raise HTTPProblem(
                404,
                "checkup_not_found",
                f"Plan {plan_id!r} has no check-up with id {checkup_id!r}.",
                title="No such check-up",
            )
        start = checkup_revision_start(found, settings)
    check_plan_landmarks(principal, origin, session, body, action="plan.revise")
    stored = store.store(
        session,
        origin,
        action="plan.revise",
        request_path=request.url.path,
        raw_body=raw_body,
        idempotency_key=idempotency_key,
        parent=parent,
        compute=lambda: checked_plan_content(planner, body, settings, parent, start=start),
    )
    return _created(request, stored)


@router.get(
    "/{plan_id}",
    operation_id="get_plan",
    name="get_plan",
    summary="A stored plan, exactly as it was returned when it was created",
    response_model=Plan,
    responses={
        **problem_responses(404, 422, 500, 503),
        200: {
            "description": (
                "The plan: application/json (the stored document) or application/fhir+json "
                "(an HL7 FHIR R4B Bundle)."
            ),
            "content": {FHIR_JSON: {"schema": {"type": "object"}}},
        },
    },
)
def get_plan(
    principal: Reader,
    request: Request,
    plan_id: PlanId,
    session: SessionDep,
    settings: SettingsDep,
    format: Annotated[
        Literal["json", "fhir"] | None,
        Query(description="json (the stored document) or fhir (an HL7 FHIR R4B Bundle)."),
    ] = None,
) -> Response:
    """The stored plan document, byte for byte what ``POST /v1/plans`` returned; or, with
    ``Accept: application/fhir+json`` or ``?format=fhir``, the plan as a FHIR Bundle
    (CarePlan, Devices, Observations, Provenance: docs/fhir.md)."""
    origin = request_origin(request, principal)
    record = visible_record(principal, origin, session, plan_id, action="plan.read")
    digest = sha256_hex(record.plan_json)
    fhir = wants_fhir(request.headers.get("accept"), format)
    body = record.plan_json
    if fhir:
        bundle = plan_bundle(
            Plan.model_validate_json(record.plan_json),
            patient_identifier_system=settings.fhir_patient_system,
            created_by_key_id=record.created_by,
            document_sha256=digest,
            checkups=checkups.checkups_of(session, plan_id),
        )
        body = bundle.model_dump_json(exclude_none=True)
    audit.record(session, origin, action="plan.read", plan_id=plan_id, document_sha256=digest)
    if fhir:
        return Response(body, media_type=FHIR_JSON_R4B)
    return Response(body, media_type="application/json")


@router.get(
    "",
    operation_id="list_plans",
    summary="A patient's plans, newest first, one page at a time (an integration key: its own)",
    response_model=PlanPage,
    responses=problem_responses(422, 500, 503),
)
def list_plans(
    principal: Lister,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    patient_ref: Annotated[
        str,
        Query(
            min_length=1,
            max_length=MAX_PATIENT_REF_LENGTH,
            pattern=PATIENT_REF_PATTERN,
            description="Whose plans (as in the plans' patient_ref).",
        ),
    ],
    limit: Limit = None,
    cursor: Annotated[
        str | None,
        Query(max_length=512, description="next_cursor of the previous page."),
    ] = None,
) -> PlanPage:
    """Summaries of the patient's plans; follow ``next_cursor`` until it is null.

    An integration key lists only the plans created by its owner's keys (its own, and those of
    the keys it replaced by rotation); a clinician key lists every plan of the patient.
    """
    size = page_size(limit, settings)
    rows, next_key = access.plans_of_patient(
        principal,
        session,
        patient_ref,
        limit=size,
        after=None if cursor is None else key_of(cursor),
    )
    audit.record(session, request_origin(request, principal), action="plan.list")
    return PlanPage(
        items=[PlanSummary.model_validate(row._asdict()) for row in rows],
        next_cursor=None if next_key is None else cursor_of(next_key),
    )


def _created(request: Request, stored: store.Stored) -> Response:
    location = request.app.url_path_for("get_plan", plan_id=stored.plan_id)
    headers = {"Location": location}
    if stored.replayed:
        headers["Idempotent-Replayed"] = "true"
    return Response(stored.text, status_code=201, media_type="application/json", headers=headers)
