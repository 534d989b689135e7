"""The pages of a plan: the form of a new plan and of a revision (preview or create, through
the API's own store), the plan itself, and two plans of a patient compared."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.dependencies import request_origin
from service.deps import SessionDep, SettingsDep
from service.plans.checkups.service import checkups_of, revision_request
from service.plans.deps import PlannerDep
from service.prescriptions import superseded_by
from service.schemas.checkup import CheckupOut
from service.web import forms, frame_forms, summaries, views
from service.web.access import Caller, FormDep, PageRefusal, page
from service.web.pages import PREFIX, render, today
from service.web.plan_form import form_page, plan_context, post_plan_form, size_names
from service.web.plan_reads import PlanReader, plan_checkup, record_read, visible_plan
from service.web.roles import PLAN_IN_PAGES

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

PlanFormReader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="web.plan_form"))]
ReviseFormReader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.read"))]
Creator = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.create"))]
Reviser = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.revise"))]


@router.get("/plans/new", name="web_new_plan")
def new_plan(request: Request, caller: PlanFormReader) -> Response:
    """The form of a new plan."""
    spec = frame_forms.plan_form(strut_sizes=size_names(request.app.state.settings))
    return form_page(request, caller, spec, forms.new_plan_values(), None)


@router.post("/plans/new", name="web_create_plan")
def create_plan(
    request: Request,
    caller: Creator,
    form: FormDep,
    session: SessionDep,
    settings: SettingsDep,
    planner: PlannerDep,
) -> Response:
    """Preview (compute, store nothing) or create (store, as ``POST /v1/plans``) a plan."""
    return post_plan_form(request, caller, form, session, settings, planner, None)


@router.get("/plans/{plan_id}", name="web_plan")
def plan_page(request: Request, caller: PlanReader, plan_id: str, session: SessionDep) -> Response:
    """A plan: summary, views with the day slider, plots, the schedule."""
    plan, text = visible_plan(request, caller, session, plan_id, action="plan.read")
    checkups = _listed_checkups(request, caller, session, plan_id)
    record_read(request, caller, session, plan_id, text)
    context = plan_context(plan, superseded_by(session, plan_id))
    return render(request, "plan.html.j2", caller, {**context, "checkups": checkups})


def _listed_checkups(
    request: Request, caller: Caller, session: Session, plan_id: str
) -> list[CheckupOut]:
    """The plan's check-ups in the order recorded; a page that shows some records their
    listing as ``GET /v1/plans/{id}/checkups`` does (``checkup.list``)."""
    checkups = checkups_of(session, plan_id)
    if checkups:
        audit.record(
            session,
            request_origin(request, caller.principal),
            action="checkup.list",
            plan_id=plan_id,
        )
    return checkups


@router.get("/plans/{plan_id}/revise", name="web_revise_form")
def revise_form(
    request: Request,
    caller: ReviseFormReader,
    plan_id: str,
    session: SessionDep,
    checkup_id: str | None = None,
) -> Response:
    """The form of a revision, filled in with the plan's request (with ``checkup_id``: a
    revision that starts from that check-up's readings, on its day)."""
    parent, text = visible_plan(request, caller, session, plan_id, action="plan.read")
    checkup = None if checkup_id is None else plan_checkup(session, plan_id, checkup_id)
    record_read(request, caller, session, plan_id, text)
    if checkup is None:
        request_value = parent.request.model_dump(mode="json", exclude_unset=True)
        request_value.get("correction", {}).pop("start_date", None)
        # the parent's readings at its mounting are not the frame the revision starts from
        request_value.pop("frame_state", None)
    else:
        # the deformity left at the check-up: the one its readings hold
        request_value = revision_request(parent, checkup)
    values = frame_forms.form_values(request_value)
    spec = frame_forms.plan_form(revision=True, strut_sizes=size_names(request.app.state.settings))
    return form_page(request, caller, spec, values, parent, checkup=checkup)


@router.post("/plans/{plan_id}/revise", name="web_create_revision")
def create_revision(
    request: Request,
    caller: Reviser,
    plan_id: str,
    form: FormDep,
    session: SessionDep,
    settings: SettingsDep,
    planner: PlannerDep,
    checkup_id: str | None = None,
) -> Response:
    """Preview or create a revision (as ``POST /v1/plans/{id}/revisions``, with
    ``checkup_id`` from that check-up)."""
    parent, _ = visible_plan(request, caller, session, plan_id, action="plan.revise")
    checkup = None if checkup_id is None else plan_checkup(session, plan_id, checkup_id)
    return post_plan_form(
        request, caller, form, session, settings, planner, parent, checkup=checkup
    )


@router.get("/plans/{plan_id}/compare/{other_id}", name="web_compare")
def compare(
    request: Request, caller: PlanReader, plan_id: str, other_id: str, session: SessionDep
) -> Response:
    """Two plans of a patient side by side (``other_id`` against ``plan_id``)."""
    first, first_text = visible_plan(request, caller, session, plan_id, action="plan.read")
    second, second_text = visible_plan(request, caller, session, other_id, action="plan.read")
    if first.patient_ref != second.patient_ref:
        raise PageRefusal(
            422,
            "Not one patient's plans",
            "Only plans of the same patient can be compared.",
            record=False,
        )
    record_read(request, caller, session, plan_id, first_text)
    record_read(request, caller, session, other_id, second_text)
    first_scene, second_scene = views.scene(first), views.scene(second)
    context = {
        "first": first,
        "second": second,
        "comparison": summaries.compare(first, second, today()),
        "overlays": [
            views.overlay(first_scene, second_scene, view) for view in views.plan_views(first)
        ],
        "strut_colours": views.STRUT_COLOURS,
    }
    return render(request, "compare.html.j2", caller, context)
