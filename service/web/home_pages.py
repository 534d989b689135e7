"""The front door of the clinician's pages: signing in and out (``/app/sign-in``,
``/app/sign-out``, recorded as ``web.sign_in`` and ``web.sign_out``) and the home page, where
a clinician finds a patient's plans (``plan.list``)."""

from __future__ import annotations

import re
from typing import Annotated, Any, Final

from fastapi import APIRouter, Depends, Request, Response

from service.audit import service as audit
from service.auth.dependencies import request_origin
from service.auth.limits import WindowCounter
from service.deps import SessionDep, SettingsDep
from service.keys import service as keys
from service.plans import access
from service.schemas import Plan
from service.schemas.base import MAX_PATIENT_REF_LENGTH, PATIENT_REF_PATTERN
from service.sessions import service as sessions
from service.settings import Settings
from service.trust.refusals import client_address, record_refusal
from service.web import summaries
from service.web.access import Caller, FormDep, PageRefusal, page, visitor
from service.web.pages import (
    PREFIX,
    clear_session_cookie,
    redirect,
    render,
    set_session_cookie,
    today,
)
from service.web.roles import SEARCH_PAGE, SIGNED_IN

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

Home = Annotated[Caller, Depends(visitor(action="web.home"))]
SignIn = Annotated[Caller, Depends(visitor(action="web.sign_in"))]
SignOut = Annotated[Caller, Depends(page(*SIGNED_IN, action="web.sign_out"))]
#: Most plans of one patient the timeline shows (newest first).
TIMELINE_LIMIT: Final = 100
#: The API's patient_ref (:data:`service.schemas.plan.PatientRef`).
_PATIENT: Final = re.compile(PATIENT_REF_PATTERN)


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


@router.get("/", name="web_home")
def home(
    request: Request,
    caller: Home,
    session: SessionDep,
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
            texts = access.plan_texts_of_patient(
                caller.principal, session, ref, limit=TIMELINE_LIMIT
            )
            plans = [Plan.model_validate_json(text) for text in texts]
            audit.record(session, request_origin(request, caller.principal), action="plan.list")
            context["patient_ref"] = ref
            context["timeline"] = summaries.timeline(plans, today())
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
        return redirect(target)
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
    response = redirect(target)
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
    response = redirect(f"{PREFIX}/?signed_out=1")
    clear_session_cookie(response, settings)
    return response
