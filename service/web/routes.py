"""The clinician's pages under ``/app/``: sign-in, patients, plans, planning, comparison, the
prescription, the audit log and the keys. Server-rendered (Jinja2), outside the OpenAPI.

Each route declares its roles (:func:`service.web.access.page` with a set of
:mod:`service.web.roles`) and records in the audit log what the API records for the same
read or write, under the same action: ``plan.read`` (with the document's hash), ``plan.list``,
``schedule.read``, ``plan.create`` / ``plan.revise`` (through the API's own store, with an
idempotency key per form), ``key.*``; signing in and out are ``web.sign_in`` and
``web.sign_out``. Plans are read through the repository and shown as they are stored.
"""

from __future__ import annotations

import datetime as dt
import re
import uuid
from typing import Annotated, Any, Final
from urllib.parse import quote

import sqlalchemy as sa
from fastapi import APIRouter, Depends, Request, Response
from fastapi.responses import RedirectResponse
from sqlalchemy.orm import Session

from gsfixator_core.errors import FixatorError
from service.db.models import AuditHeadRow
from service.deps import SessionDep, SettingsDep
from service.plans import access, store
from service.plans.checkups import checkup_revision_start, revision_request
from service.plans.deps import PlannerDep, RepositoryDep
from service.plans.idempotency import KEY_PATTERN
from service.plans.limits import spend_plan_budget
from service.plans.planning import Planner, checked_plan_content, strut_catalogue
from service.prescriptions import (
    HTML,
    PDF,
    plan_checkups,
    plan_printing,
    prescription_response,
    superseded_by,
)
from service.problems import HTTPProblem
from service.radiographs.service import plan_landmarks_problem
from service.render import plot
from service.render.parts import Part
from service.render.view import prescription
from service.roles import ROLES
from service.schemas import Plan, PlanContent, PlanRequest
from service.schemas.base import (
    MAX_PATIENT_REF_LENGTH,
    PATIENT_REF_PATTERN,
)
from service.schemas.checkup import CheckupOut
from service.settings import Settings
from service.trust import audit, keys
from service.trust.auth import request_origin
from service.trust.canonical import sha256_hex
from service.trust.limits import WindowCounter
from service.trust.refusals import client_address, record_refusal
from service.web import forms, frame_forms, sessions, summaries, views
from service.web.access import Caller, FormDep, PageRefusal, page, visitor
from service.web.pages import PREFIX, clear_session_cookie, render, set_session_cookie
from service.web.roles import (
    AUDIT_PAGE,
    KEYS_PAGE,
    PLAN_IN_PAGES,
    PLAN_PAGES,
    PRESCRIPTION_PAGES,
    SEARCH_PAGE,
    SIGNED_IN,
)

__all__ = ["plan_checkup", "prefilled_plan_form", "router", "visible_plan"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

#: Most plans of one patient the timeline shows (newest first).
TIMELINE_LIMIT: Final = 100
#: Audit entries per page.
AUDIT_PAGE_SIZE: Final = 50
_KEY_ID: Final = re.compile(r"^[0-9a-f]{12}$")
_IDEMPOTENCY: Final = re.compile(KEY_PATTERN)
#: The API's patient_ref (:data:`service.schemas.plan.PatientRef`).
_PATIENT: Final = re.compile(PATIENT_REF_PATTERN)

Home = Annotated[Caller, Depends(visitor(action="web.home"))]
SignIn = Annotated[Caller, Depends(visitor(action="web.sign_in"))]
SignOut = Annotated[Caller, Depends(page(*SIGNED_IN, action="web.sign_out"))]
PlanReader = Annotated[Caller, Depends(page(*PLAN_PAGES, action="plan.read"))]
PlanFormReader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="web.plan_form"))]
ReviseFormReader = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.read"))]
Creator = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.create"))]
Reviser = Annotated[Caller, Depends(page(*PLAN_IN_PAGES, action="plan.revise"))]
PrescriptionReader = Annotated[Caller, Depends(page(*PRESCRIPTION_PAGES, action="schedule.read"))]
AuditReader = Annotated[Caller, Depends(page(*AUDIT_PAGE, action="audit.read"))]
KeyLister = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.list"))]
KeyCreator = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.create"))]
KeyRevoker = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.revoke"))]
KeyRotator = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.rotate"))]


def _today() -> dt.date:
    return dt.date.today()


def _safe_next(target: str | None) -> str:
    """Where to go after signing in: a page of this site only."""
    if (
        target
        and target.startswith(PREFIX + "/")
        and not target.startswith("//")
        and "\\" not in target
        and len(target) <= 512
        and target.isprintable()
    ):
        return target
    return PREFIX + "/"


def _redirect(location: str) -> RedirectResponse:
    return RedirectResponse(location, status_code=303)


# --- sign-in, home, search ----------------------------------------------------------------------


@router.get("/", name="web_home")
def home(
    request: Request,
    caller: Home,
    session: SessionDep,
    repository: RepositoryDep,
    patient_ref: str | None = None,
    next: str | None = None,
    signed_out: str | None = None,
) -> Response:
    """Sign in, or (signed in) the pages of the key's role: the clinician finds a patient."""
    settings: Settings = request.app.state.settings
    if settings.auth == "on" and not caller.signed_in:
        return render(
            request,
            "sign_in.html.j2",
            caller,
            {"next": _safe_next(next), "error": None, "signed_out": signed_out is not None},
        )
    context: dict[str, Any] = {"patient_ref": patient_ref or "", "timeline": None, "error": None}
    if patient_ref is not None:
        request.state.audit.action = "plan.list"
        if not caller.may(SEARCH_PAGE):
            raise PageRefusal(
                403,
                "Not for your role",
                f"A key of role {caller.role} may not search patients; it needs one of: "
                f"{', '.join(SEARCH_PAGE)}.",
            )
        ref = patient_ref.strip()
        if not ref or len(ref) > MAX_PATIENT_REF_LENGTH or not _PATIENT.match(ref):
            context["error"] = "A patient reference is 1-128 printable characters."
        else:
            rows, _ = access.plans_of_patient(caller.principal, session, ref, limit=TIMELINE_LIMIT)
            plans = []
            for row in rows:
                text = repository.get_json(row.id)
                if text is not None:
                    plans.append(Plan.model_validate_json(text))
            audit.record(session, request_origin(request, caller.principal), action="plan.list")
            context["patient_ref"] = ref
            context["timeline"] = summaries.timeline(plans, _today())
    return render(request, "home.html.j2", caller, context)


@router.post("/sign-in", name="web_sign_in")
def sign_in(
    request: Request,
    caller: SignIn,
    form: FormDep,
    session: SessionDep,
    settings: SettingsDep,
) -> Response:
    """Sign in with an API key: a session (cookie) instead of the key on every request."""
    target = _safe_next(form.get("next"))
    if settings.auth == "off":
        return _redirect(target)
    failures: WindowCounter = request.app.state.auth_failures
    client = client_address(request.scope.get("client"))
    if failures.reached(client):
        wait_s = failures.retry_after_s()
        _refused_sign_in(request, client, 429)
        return render(
            request,
            "sign_in.html.j2",
            caller,
            {
                "next": target,
                "error": f"Too many failed sign-ins from this computer: wait {wait_s} s, then "
                "sign in again.",
                "signed_out": False,
            },
            status=429,
            headers={"Retry-After": str(wait_s)},
        )
    text = form.get("api_key", "").strip()
    record, matches = keys.authenticate(session, text) if text else (None, False)
    if record is not None:
        request.state.audit.key_id = record.id
        request.state.key_id = record.id
    if record is None or not matches or record.revoked_at is not None:
        failures.add(client)
        _refused_sign_in(request, client, 401)
        error = (
            "This API key was revoked."
            if record is not None and matches
            else "This is not a valid API key."
        )
        return render(
            request,
            "sign_in.html.j2",
            caller,
            {"next": target, "error": error, "signed_out": False},
            status=401,
            headers={"WWW-Authenticate": 'Cookie realm="gsfixator"'},
        )
    token, expires_at = sessions.begin(session, record, hours=settings.session_hours)
    audit.record(session, request_origin(request), action="web.sign_in", status=303)
    response = _redirect(target)
    set_session_cookie(response, token, expires_at, settings)
    return response


def _refused_sign_in(request: Request, client: str, status: int) -> None:
    """Record a refused sign-in (aggregated per client address, as the API's bad keys)."""
    record_refusal(
        request.app.state.database,
        request.app.state.refusals,
        client,
        request_origin(request),
        action="web.sign_in",
        status=status,
    )


@router.post("/sign-out", name="web_sign_out")
def sign_out(
    request: Request, caller: SignOut, session: SessionDep, settings: SettingsDep
) -> Response:
    """End the session: its cookie is worthless from now on."""
    token = request.cookies.get(sessions.COOKIE, "")
    if caller.signed_in and sessions.end(session, token):
        audit.record(
            session, request_origin(request, caller.principal), action="web.sign_out", status=303
        )
    response = _redirect(f"{PREFIX}/?signed_out=1")
    clear_session_cookie(response, settings)
    return response


# --- plans --------------------------------------------------------------------------------------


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


def _plan_context(plan: Plan, newer: int | None = None) -> dict[str, Any]:
    data = views.scene(plan)
    return {
        "plan": plan,
        "superseded_by": newer,
        "warning_groups": summaries.warning_groups(plan),
        "checkup_days": summaries.checkup_days(plan),
        "p": prescription(plan),
        "facts": summaries.facts(plan, _today(), superseded_by=newer),
        "uncertainty": summaries.uncertainty(plan),
        "mounting": summaries.mounting(plan),
        "scene": data,
        "drawings": [views.drawing(data, 0, view) for view in views.plan_views(plan)],
        "figures": (*plot.figures(plan), plot.speed_figure(plan)),
        "strut_colours": views.STRUT_COLOURS,
    }


@router.get("/plans/new", name="web_new_plan")
def new_plan(request: Request, caller: PlanFormReader) -> Response:
    """The form of a new plan."""
    spec = frame_forms.plan_form(strut_sizes=_size_names(request.app.state.settings))
    return _form_page(request, caller, spec, forms.new_plan_values(), None)


def _size_names(settings: Settings) -> tuple[str, ...]:
    """The strut catalogue's size names, the choices of the form's struts as mounted."""
    return tuple(size.name for size in strut_catalogue(settings).sizes)


def prefilled_plan_form(
    request: Request, caller: Caller, values: dict[str, str], parent: Plan | None = None
) -> Response:
    """The form of a new plan with ``values`` (field texts by pointer) filled in, posting to
    ``/app/plans/new`` as the empty form does; with ``parent``, the form of its revision with
    ``values`` (the whole request's), posting where the revision's form does."""
    if parent is not None:
        sizes = _size_names(request.app.state.settings)
        spec = frame_forms.plan_form(revision=True, strut_sizes=sizes)
        return _form_page(request, caller, spec, values, parent)
    return _form_page(
        request, caller, forms.plan_form(), {**forms.new_plan_values(), **values}, None
    )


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
    return _post_plan_form(request, caller, form, session, settings, planner, None)


@router.get("/plans/{plan_id}", name="web_plan")
def plan_page(request: Request, caller: PlanReader, plan_id: str, session: SessionDep) -> Response:
    """A plan: summary, views with the day slider, plots, the schedule."""
    plan, text = visible_plan(request, caller, session, plan_id, action="plan.read")
    checkups = _listed_checkups(request, caller, session, plan_id)
    record_read(request, caller, session, plan_id, text)
    context = _plan_context(plan, superseded_by(session, plan_id))
    return render(request, "plan.html.j2", caller, {**context, "checkups": checkups})


def _listed_checkups(
    request: Request, caller: Caller, session: Session, plan_id: str
) -> list[CheckupOut]:
    """The plan's check-ups in the order recorded; a page that shows some records their
    listing as ``GET /v1/plans/{id}/checkups`` does (``checkup.list``)."""
    checkups = access.checkups_of(session, plan_id)
    if checkups:
        audit.record(
            session,
            request_origin(request, caller.principal),
            action="checkup.list",
            plan_id=plan_id,
        )
    return checkups


def plan_checkup(session: Session, plan_id: str, checkup_id: str) -> CheckupOut:
    """The check-up ``checkup_id`` of the plan ``plan_id`` (already found visible); a 404 page
    if the plan has no such check-up (as the API's ``checkup_not_found``)."""
    found = access.checkup_of(session, plan_id, checkup_id)
    if found is None:
        raise PageRefusal(
            404, "No such check-up", "This plan has no check-up with this id.", record=False
        )
    return found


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
    spec = frame_forms.plan_form(revision=True, strut_sizes=_size_names(request.app.state.settings))
    return _form_page(request, caller, spec, values, parent, checkup=checkup)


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
    return _post_plan_form(
        request, caller, form, session, settings, planner, parent, checkup=checkup
    )


def _form_page(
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
        "preview": None if preview is None else _plan_context(preview),
        "action": f"{PREFIX}/plans/new"
        if parent is None
        else f"{PREFIX}/plans/{quote(parent.id, safe='')}/revise"
        + ("" if checkup is None else f"?checkup_id={quote(checkup.id, safe='')}"),
        "checkup": checkup,
    }
    return render(request, "plan_form.html.j2", caller, context, status=status)


def _post_plan_form(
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
    spec = frame_forms.plan_form(revision=parent is not None, strut_sizes=_size_names(settings))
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
                return _redirect(f"{PREFIX}/plans/{quote(stored.plan_id, safe='')}")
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
    return _form_page(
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
        "comparison": summaries.compare(first, second, _today()),
        "overlays": [
            views.overlay(first_scene, second_scene, view) for view in views.plan_views(first)
        ],
        "strut_colours": views.STRUT_COLOURS,
    }
    return render(request, "compare.html.j2", caller, context)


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


# --- audit log and keys ---------------------------------------------------------------------------


@router.get("/audit", name="web_audit")
def audit_page(
    request: Request, caller: AuditReader, session: SessionDep, after: str | None = None
) -> Response:
    """The audit log, a page at a time (the newest page first)."""
    with session.begin():
        head = session.execute(
            sa.select(AuditHeadRow.last_seq).where(AuditHeadRow.id == 1)
        ).scalar_one_or_none()
    last = int(head or 0)
    start = max(0, last - AUDIT_PAGE_SIZE)
    if after is not None and after.isascii() and after.isdigit() and len(after) <= 18:
        start = min(int(after), last)
    entries, _ = audit.page(session, after=start, limit=AUDIT_PAGE_SIZE)
    context = {
        "entries": list(reversed(entries)),
        "earlier": max(0, start - AUDIT_PAGE_SIZE) if start > 0 else None,
        "later": start + AUDIT_PAGE_SIZE if start + AUDIT_PAGE_SIZE < last else None,
        "last": last,
    }
    return render(request, "audit.html.j2", caller, context)


def _keys_page(
    request: Request,
    caller: Caller,
    session: Session,
    *,
    new_key: keys.NewKey | None = None,
    error: str | None = None,
    status: int = 200,
) -> Response:
    context = {
        "keys": keys.list_keys(session),
        "new_key": new_key,
        "error": error,
        # not "roles": that is the templates' global of who may use what (base.html.j2)
        "key_roles": ROLES,
    }
    return render(request, "keys.html.j2", caller, context, status=status)


@router.get("/keys", name="web_keys")
def keys_page(request: Request, caller: KeyLister, session: SessionDep) -> Response:
    """Every API key (never a secret); create, rotate and revoke."""
    return _keys_page(request, caller, session)


@router.post("/keys", name="web_create_key")
def create_key(
    request: Request, caller: KeyCreator, form: FormDep, session: SessionDep
) -> Response:
    """A new key, shown once on the answer."""
    role = form.get("role", "")
    try:
        name = keys.check_name(form.get("name", ""))
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}")
    except ValueError as exc:
        return _keys_page(request, caller, session, error=str(exc), status=422)
    new = keys.create(
        session,
        role=role,
        name=name,
        origin=request_origin(request, caller.principal),
        status=200,
    )
    return _keys_page(request, caller, session, new_key=new)


@router.post("/keys/{key_id}/revoke", name="web_revoke_key")
def revoke_key(request: Request, caller: KeyRevoker, key_id: str, session: SessionDep) -> Response:
    """Revoke a key at once (its sessions end with it)."""
    record = (
        keys.revoke(session, key_id, origin=request_origin(request, caller.principal), status=303)
        if _KEY_ID.match(key_id)
        else None
    )
    if record is None:
        return _keys_page(request, caller, session, error="There is no such key.", status=404)
    return _redirect(f"{PREFIX}/keys")


@router.post("/keys/{key_id}/rotate", name="web_rotate_key")
def rotate_key(request: Request, caller: KeyRotator, key_id: str, session: SessionDep) -> Response:
    """A successor of a key (same role, name and plans), shown once."""
    try:
        new = (
            keys.rotate(
                session, key_id, origin=request_origin(request, caller.principal), status=200
            )
            if _KEY_ID.match(key_id)
            else None
        )
    except keys.RevokedKeyError:
        error = (
            f"Key {key_id} is revoked, so it gets no successor (the successor would read its "
            "owner's plans). Rotate a key before revoking it, or create a new key."
        )
        return _keys_page(request, caller, session, error=error, status=409)
    if new is None:
        return _keys_page(request, caller, session, error="There is no such key.", status=404)
    return _keys_page(request, caller, session, new_key=new)
