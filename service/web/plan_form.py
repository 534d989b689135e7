"""The form of a plan, shown (new, revision, or prefilled from elsewhere) and posted: each
field's text checked as the API checks the request, then previewed or created through the
API's own store, its refusals written back beside the fields."""

from __future__ import annotations

import re
import uuid
from typing import Any, Final
from urllib.parse import quote

from fastapi import Request, Response
from sqlalchemy.orm import Session

from gsfixator_core.errors import FixatorError
from service.audit import service as audit
from service.auth.dependencies import request_origin
from service.plans import store
from service.plans.checkups.service import checkup_revision_start
from service.plans.core_inputs import strut_catalogue
from service.plans.idempotency import KEY_PATTERN
from service.plans.limits import spend_plan_budget
from service.plans.service import Planner, checked_plan_content
from service.problems import HTTPProblem
from service.radiographs.service import plan_landmarks_problem
from service.render import plot
from service.render.view import prescription
from service.schemas import Plan, PlanContent, PlanRequest
from service.schemas.checkup import CheckupOut
from service.settings import Settings
from service.web import forms, frame_forms, summaries, views
from service.web.access import Caller
from service.web.pages import PREFIX, redirect, render, today

__all__ = ["form_page", "plan_context", "post_plan_form", "prefilled_plan_form", "size_names"]

_IDEMPOTENCY: Final = re.compile(KEY_PATTERN)


def plan_context(plan: Plan, newer: int | None = None) -> dict[str, Any]:
    """What the plan template shows of ``plan`` (summary, views, plots, schedule); ``newer``
    is the revision superseding it, if any."""
    data = views.scene(plan)
    return {
        "plan": plan,
        "superseded_by": newer,
        "warning_groups": summaries.warning_groups(plan),
        "checkup_days": summaries.checkup_days(plan),
        "p": prescription(plan),
        "facts": summaries.facts(plan, today(), superseded_by=newer),
        "uncertainty": summaries.uncertainty(plan),
        "mounting": summaries.mounting(plan),
        "scene": data,
        "drawings": [views.drawing(data, 0, view) for view in views.plan_views(plan)],
        "figures": (*plot.figures(plan), plot.speed_figure(plan)),
        "strut_colours": views.STRUT_COLOURS,
    }


def size_names(settings: Settings) -> tuple[str, ...]:
    """The strut catalogue's size names, the choices of the form's struts as mounted."""
    return tuple(size.name for size in strut_catalogue(settings).sizes)


def prefilled_plan_form(
    request: Request, caller: Caller, values: dict[str, str], parent: Plan | None = None
) -> Response:
    """The form of a new plan with ``values`` (field texts by pointer) filled in, posting to
    ``/app/plans/new`` as the empty form does; with ``parent``, the form of its revision with
    ``values`` (the whole request's), posting where the revision's form does."""
    if parent is not None:
        sizes = size_names(request.app.state.settings)
        spec = frame_forms.plan_form(revision=True, strut_sizes=sizes)
        return form_page(request, caller, spec, values, parent)
    return form_page(
        request, caller, forms.plan_form(), {**forms.new_plan_values(), **values}, None
    )


def form_page(
    request: Request,
    caller: Caller,
    spec: forms.PlanForm,
    values: dict[str, str],
    parent: Plan | None,
    *,
    errors: dict[str, list[str]] | None = None,
    preview: Plan | None = None,
    idempotency_key: str | None = None,
    status: int = 200,
    checkup: CheckupOut | None = None,
) -> Response:
    """The plan form of ``spec`` with ``values`` (field texts by pointer): a new plan's, or a
    revision's of ``parent`` (from ``checkup`` when given); ``errors`` beside their fields,
    ``preview`` the plan computed from them, ``idempotency_key`` the form's own."""
    if parent is not None:
        values = {**values, "/patient_ref": parent.patient_ref}
    context: dict[str, Any] = {
        "form": spec,
        "anchor_ids": spec.anchor_ids(),
        "labels": spec.labels(),
        "values": values,
        "errors": errors or {},
        "parent": parent,
        "idempotency_key": idempotency_key or str(uuid.uuid4()),
        "preview": None if preview is None else plan_context(preview),
        "action": f"{PREFIX}/plans/new"
        if parent is None
        else f"{PREFIX}/plans/{quote(parent.id, safe='')}/revise"
        + ("" if checkup is None else f"?checkup_id={quote(checkup.id, safe='')}"),
        "checkup": checkup,
    }
    return render(request, "plan_form.html.j2", caller, context, status=status)


def post_plan_form(
    request: Request,
    caller: Caller,
    form: dict[str, str] | Any,
    session: Session,
    settings: Settings,
    planner: Planner,
    parent: Plan | None,
    *,
    checkup: CheckupOut | None = None,
) -> Response:
    """A posted plan form, checked as the API checks its request: previewed (computed, nothing
    stored), or created through the API's store (``plan.create``, or ``plan.revise`` of
    ``parent``, from ``checkup`` when given), then the plan's page; refused, the form again
    with the refusals beside their fields (a refused creation recorded as the API's 422)."""
    spec = frame_forms.plan_form(revision=parent is not None, strut_sizes=size_names(settings))
    # from a check-up, the revision starts at its readings on its day (as the API's)
    start = None if checkup is None else checkup_revision_start(checkup, settings)
    values = {name: value for name, value in form.items() if name != "csrf_token"}
    if parent is not None:
        values["/patient_ref"] = parent.patient_ref
    key = form.get("idempotency_key", "")
    key = key if _IDEMPOTENCY.match(key) else str(uuid.uuid4())
    data, own, rows = frame_forms.request_data(spec, values)
    # what the form needs and was not given, all at once, in the form's own words
    missing = [
        m
        for m in frame_forms.missing_fields(spec, values)
        if m.pointer not in {o.pointer for o in own}
    ]
    plan_request, api_errors = forms.validate(data)
    errors = forms.combined([*own, *missing], api_errors, rows)
    creating = form.get("action") == "create"
    action = "plan.create" if parent is None else "plan.revise"
    origin = request_origin(request, caller.principal)
    if not errors and plan_request is not None:
        # the landmark set it names: the patient's, visible to the caller (as the API's)
        refused = plan_landmarks_problem(
            caller.principal, origin, session, plan_request, action=action
        )
        if refused is not None:
            errors = [forms.FieldError("", str(refused.body["detail"]))]
    preview: Plan | None = None
    if not errors and plan_request is not None:
        checked: PlanRequest = plan_request

        def compute() -> PlanContent:
            return checked_plan_content(planner, checked, settings, parent, start=start)

        try:
            spend_plan_budget(request.app.state.plan_requests, caller.principal.key_id)
            if not creating:
                preview = store.stamped(compute(), parent)
            else:
                stored = store.store(
                    session,
                    origin,
                    action=action,
                    request_path=request.url.path,
                    raw_body=plan_request.model_dump_json(exclude_unset=True).encode("utf-8"),
                    idempotency_key=key,
                    parent=parent,
                    compute=compute,
                )
                return redirect(f"{PREFIX}/plans/{quote(stored.plan_id, safe='')}")
        except FixatorError as exc:
            errors = forms.fixator_errors(exc)
        except HTTPProblem as exc:
            if exc.body.get("code") == "too_many_requests":
                detail = str(exc.body["detail"])
            elif exc.body.get("code") == "idempotency_key_in_flight":
                detail = "This plan is still being computed: reload the page in a moment."
            elif exc.body.get("code") == "idempotency_key_reused":
                detail = (
                    "This form created a plan already, with other values: open the form again "
                    "for another plan."
                )
                key = str(uuid.uuid4())
            else:
                raise
            errors = [forms.FieldError("", detail)]
    status = 200 if not errors else 422
    if errors and creating:
        # as the API records the 422 of a refused creation
        audit.record(session, origin, action=action, status=422, plan_id=None)
    return form_page(
        request,
        caller,
        spec,
        values,
        parent,
        errors=forms.place_errors(spec, errors),
        preview=preview,
        idempotency_key=key,
        status=status,
        checkup=checkup,
    )
