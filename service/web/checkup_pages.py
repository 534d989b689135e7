"""Check-ups in the clinician's pages: record one in a form, read what it shows.

``/app/plans/{id}/checkups/new`` is the form of ``POST /v1/plans/{id}/checkups``: the day or
date, the six readings found (each strut named by its number and clip colour, as the
prescription names it), the sizes where struts were changed, and new radiographic
measurements if taken. The posted fields become the API's request value, checked by the API's
model (:class:`~service.schemas.checkup.CheckupRequest`) and computed by the API's code
(:func:`~service.plans.checkups.service.checkup_document`, stored by
:func:`~service.plans.checkups.service.store_checkup` under the API's audit action,
``checkup.create``); each error is shown at the field its problem pointer names
(:func:`service.web.forms.place_errors`). The roles are the API's (``RECORD_CHECKUPS``; an
integration key only on its owner's plans, any other plan being 404 as in the API).

A double click stores one check-up: the form carries an idempotency key, and the check-up's
id is derived from it (with the caller's key and the plan), so a second post with the same key
meets the check-up the first stored (the database's primary key settles a race) and is
answered with it, recorded as ``checkup.replay``.

After storing, the browser is sent (post/redirect/get) to
``/app/plans/{id}/checkups/{checkup_id}``: the struts against the plan, the likely slip per
strut, where the frame stands against the plan and the deformity left (``checkup.read``).
"""

from __future__ import annotations

import hashlib
import re
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Final
from urllib.parse import quote

from fastapi import APIRouter, Depends, Request, Response
from fastapi.responses import RedirectResponse
from pydantic import ValidationError
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from gsfixator_core.errors import FixatorError
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.auth.dependencies import request_origin
from service.deps import SessionDep, SettingsDep
from service.plans.checkups import service as checkups
from service.plans.checkups.service import checkup_document, checkup_step, store_checkup
from service.plans.core_inputs import strut_catalogue
from service.plans.idempotency import KEY_PATTERN
from service.problems import validation_problem
from service.render.view import css_colour, fmt_fixed, strut_colours
from service.schemas import Plan
from service.schemas.checkup import CheckupMeasurements, CheckupOut, CheckupRequest
from service.settings import Settings
from service.web import csrf, forms
from service.web.access import Caller, FormDep, page
from service.web.pages import PREFIX, render
from service.web.plan_reads import plan_checkup, record_read, visible_plan
from service.web.roles import CHECKUP_IN_PAGES, PLAN_PAGES
from service.web.summaries import CLINICAL_COMPONENT_WORDS, signed_words
from service.web.views import STRUT_COLOURS

__all__ = [
    "CAUSE_WORDS",
    "DEFORMITY_LEFT_KINDS",
    "checkup_data",
    "checkup_form",
    "checkup_id_for",
    "checkup_values",
    "router",
    "strut_rows",
]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

CheckupFormReader = Annotated[Caller, Depends(page(*CHECKUP_IN_PAGES, action="plan.read"))]
CheckupWriter = Annotated[Caller, Depends(page(*CHECKUP_IN_PAGES, action="checkup.create"))]
CheckupReader = Annotated[Caller, Depends(page(*PLAN_PAGES, action="checkup.read"))]

_READINGS: Final = "/strut_readings_mm"
_SIZES: Final = "/strut_sizes"
_MEASUREMENTS: Final = "/measurements"
_IDEMPOTENCY: Final = re.compile(KEY_PATTERN)
#: The posted fields that are not values of the request.
_NOT_VALUES: Final = frozenset({csrf.FIELD, "idempotency_key"})

#: Each likely slip in plain words, as the check-up page says it of a strut.
CAUSE_WORDS: Final = {
    "not_turned": "not turned",
    "turned_wrong_way": "turned the wrong way",
    "turned_twice": "turned twice",
    "exchanged": "exchanged",
}


# --- the form -----------------------------------------------------------------------------------


def checkup_form(plan: Plan, settings: Settings) -> forms.PlanForm:
    """The check-up form of ``plan``: its fields carry the pointers of the API's request."""
    colours = strut_colours(plan)
    sizes = tuple((s.name, s.name) for s in strut_catalogue(settings).sizes)
    when = forms.Section(
        "Day of the check-up",
        (
            forms.Group(
                "Day or date",
                (
                    forms.Field(
                        "/day",
                        "Day of the plan",
                        kind="integer",
                        help="The plan's day (day 1 is the first adjustment).",
                    ),
                    forms.Field(
                        "/date",
                        "Date",
                        kind="date",
                        help="Or the date, for a plan with dates. Give one of the two.",
                    ),
                    forms.Field(
                        "/read",
                        "Struts read",
                        kind="choice",
                        choices=tuple(READ_WHEN.items()),
                        help="Readings taken before the day's turns are compared with the "
                        "sheet's row of the day before.",
                    ),
                ),
            ),
        ),
    )
    readings = forms.Section(
        "Strut readings found",
        (
            forms.Group(
                "Readings on the scales",
                tuple(
                    forms.Field(
                        f"{_READINGS}/{k}",
                        f"Strut {k + 1} ({colours[k]})",
                        unit="mm",
                    )
                    for k in range(6)
                ),
                pointer=_READINGS,
                note="The reading of each strut as found on its scale (to 0.1 mm where it "
                "lies between two marks).",
            ),
        ),
    )
    changed = forms.Section(
        "Strut sizes",
        (
            forms.Group(
                "Sizes where struts were changed",
                tuple(
                    forms.Field(
                        f"{_SIZES}/{k}",
                        f"Size of strut {k + 1} ({colours[k]})",
                        kind="choice",
                        choices=(("", "as planned"), *sizes),
                    )
                    for k in range(6)
                ),
                pointer=_SIZES,
                note="Leave a strut as planned unless it was changed for another size.",
            ),
        ),
    )
    return forms.PlanForm((when, readings, changed, _deformity_left(plan)))


#: When on its day the struts were read, as the check-up request's ``read`` names the times.
READ_WHEN: Final = {
    "after_adjustment": "After the day's adjustments",
    "before_adjustment": "Before the day's adjustments",
}

#: How the deformity left is given, as the check-up form's ``deformity_kind`` names the ways.
DEFORMITY_LEFT_KINDS: Final = {
    "clinical": "In clinical terms: angulations, rotation and translations",
    "paper": "As the paper's symbols (beta_AP, beta_L, delta_Ax, e_x, e_y, e_z)",
}


def _deformity_left(plan: Plan) -> forms.Section:
    """The deformity the new radiographs show, in the plan form's clinical block, or in the
    paper's symbols behind the section's choice (the clinical block unless the plan itself
    was given in the paper's symbols)."""
    paper = forms.Group(
        "The paper's radiographic angles and offsets",
        tuple(
            forms.Field(
                f"{_MEASUREMENTS}/{name}",
                name.removesuffix("_mm").removesuffix("_deg"),
                unit="mm" if name.endswith("_mm") else "deg",
                help=info.description or "",
            )
            for name, info in CheckupMeasurements.model_fields.items()
        ),
        pointer=_MEASUREMENTS,
        kind="deformity-paper",
        note="In the proximal ring frame Gxyz (docs/conventions.md); a value left blank is 0.",
        when="paper",
    )
    default = "clinical" if plan.request.deformity is not None else "paper"
    return forms.Section(
        "New radiographs: deformity left (optional)",
        (
            forms.limb_group(),
            *(forms.part_group(name) for name in forms.DEFORMITY_PARTS),
            paper,
        ),
        note="Only if new radiographs were taken: the distal fragment relative to the "
        "proximal one; a part left blank is zero.",
        choice=forms.Choice(
            "deformity_kind", "How the deformity left is given", DEFORMITY_LEFT_KINDS, default
        ),
    )


def checkup_values(plan: Plan) -> dict[str, str]:
    """The field texts of a new check-up's form: the choice of how the deformity left is
    given, and the limb and ring as the plan names them."""
    values = {
        "deformity_kind": "clinical" if plan.request.deformity is not None else "paper",
        "/read": "after_adjustment",
    }
    d = plan.request.deformity
    if d is not None:
        limb: dict[str, str | None] = {
            "side": d.side,
            "bone": d.bone,
            "a1_direction": d.a1_direction,
            "a1_angle_deg": None if d.a1_angle_deg is None else f"{d.a1_angle_deg:g}",
        }
        values.update({f"/deformity/{k}": v for k, v in limb.items() if v is not None})
    return values


def checkup_data(
    form: forms.PlanForm, posted: Mapping[str, str]
) -> tuple[dict[str, Any], list[str], list[forms.FieldError]]:
    """The request's JSON value of a posted check-up form (without the sizes), the sizes given
    (``""`` for "as planned"), and the form's own errors (a number that is not one, a
    reading left blank), at the fields' pointers."""
    data: dict[str, Any] = {}
    errors: list[forms.FieldError] = []
    readings: list[Any] = []
    sizes: list[str] = []
    left = form.sections[-1]
    for f in forms.PlanForm(form.sections[:-1]).fields():
        text = posted.get(f.pointer, "").strip()
        if f.pointer.startswith(_SIZES + "/"):
            sizes.append(text)
            continue
        if not text:
            if f.pointer.startswith(_READINGS + "/"):
                strut = int(f.pointer.rsplit("/", 1)[1]) + 1
                errors.append(forms.FieldError(f.pointer, f"enter the reading of strut {strut}"))
                readings.append(None)
            continue
        value, problem = forms.parse_field(f.kind, text)
        if problem is not None:
            errors.append(forms.FieldError(f.pointer, problem))
            # the text stays in the value, where the model refuses it at the same pointer (an
            # error the form's own covers); a day not read is still a day given
            value = text
        if f.pointer.startswith(_READINGS + "/"):
            readings.append(value)
        else:
            data[f.pointer.lstrip("/")] = value
    data["strut_readings_mm"] = readings
    measured, own, _ = forms.request_data(forms.PlanForm((left,)), posted)
    errors.extend(own)
    deformity = measured.get("deformity")
    # the limb and ring are filled in from the plan: a deformity is given by its parts
    if isinstance(deformity, dict) and any(part in deformity for part in forms.DEFORMITY_PARTS):
        data["deformity"] = deformity
    if measured.get("measurements"):
        data["measurements"] = measured["measurements"]
    return data, sizes, errors


def _validated(data: Mapping[str, Any]) -> tuple[CheckupRequest | None, list[forms.FieldError]]:
    """The check-up request, checked by the API's model; or its errors, at the API's
    pointers (as :func:`service.web.forms.validate` does for a plan)."""
    try:
        return CheckupRequest.model_validate(dict(data)), []
    except ValidationError as exc:
        errors = [{**error, "loc": ("body", *error["loc"])} for error in exc.errors()]
        problem = validation_problem(errors)
        return None, [
            forms.FieldError(entry.get("pointer") or "", entry["detail"])
            for entry in problem.get("errors", [])
        ]


def _with_sizes(
    plan: Plan, checkup: CheckupRequest, data: dict[str, Any], sizes: Sequence[str]
) -> dict[str, Any]:
    """``data`` with the six sizes when any strut was changed: the others keep the size the
    plan gives them on the check-up's day (the API takes six sizes or none)."""
    if not any(sizes):
        return data
    step, _, _ = checkup_step(plan, checkup)
    planned = plan.steps[step].strut_sizes
    return {**data, "strut_sizes": [given or planned[k] for k, given in enumerate(sizes)]}


def checkup_request(
    plan: Plan, form: forms.PlanForm, posted: Mapping[str, str]
) -> tuple[CheckupRequest | None, list[forms.FieldError]]:
    """The check-up request a posted form gives, or every error found in it: the form's own,
    then the API model's, then the API's own check of the day (:func:`checkup_step`)."""
    data, sizes, own = checkup_data(form, posted)
    checked, api = _validated(data)
    errors = forms.combined(own, api, {})
    if errors or checked is None:
        return None, errors
    try:
        data = _with_sizes(plan, checked, data, sizes)
    except FixatorError as exc:
        return None, forms.fixator_errors(exc)
    if "strut_sizes" not in data:
        return checked, []
    return _validated(data)


def checkup_id_for(key_id: str | None, plan_id: str, idempotency_key: str) -> str:
    """The id of the check-up a form's idempotency key stores (a UUID4 in form): the same for
    the same caller, plan and key, so that a form posted twice meets what it stored."""
    text = "\x00".join((key_id or "", plan_id, idempotency_key))
    digest = hashlib.sha256(text.encode("utf-8")).digest()
    return str(uuid.UUID(bytes=digest[:16], version=4))


def _form_page(
    request: Request,
    caller: Caller,
    plan: Plan,
    spec: forms.PlanForm,
    values: Mapping[str, str],
    *,
    errors: Sequence[forms.FieldError] = (),
    idempotency_key: str | None = None,
    status: int = 200,
) -> Response:
    context = {
        "plan": plan,
        "form": spec,
        "anchor_ids": spec.anchor_ids(),
        "labels": spec.labels(),
        "values": dict(values),
        "errors": forms.place_errors(spec, errors),
        "idempotency_key": idempotency_key or str(uuid.uuid4()),
        "action": f"{PREFIX}/plans/{quote(plan.id, safe='')}/checkups/new",
    }
    return render(request, "checkup_form.html.j2", caller, context, status=status)


def _checkup_location(plan_id: str, checkup_id: str) -> str:
    return f"{PREFIX}/plans/{quote(plan_id, safe='')}/checkups/{quote(checkup_id, safe='')}"


@router.get("/plans/{plan_id}/checkups/new", name="web_new_checkup")
def new_checkup(
    request: Request, caller: CheckupFormReader, plan_id: str, session: SessionDep
) -> Response:
    """The form of a check-up of the plan."""
    plan, text = visible_plan(request, caller, session, plan_id, action="plan.read")
    settings: Settings = request.app.state.settings
    record_read(request, caller, session, plan_id, text)
    return _form_page(request, caller, plan, checkup_form(plan, settings), checkup_values(plan))


@dataclass(frozen=True, slots=True)
class _Earlier:
    """What a form's idempotency key stored already, if anything."""

    same: bool
    """Stored from the very same request."""
    text: str
    """The stored report."""


def _earlier(session: Session, checkup_id: str, plan_id: str, request_json: str) -> _Earlier | None:
    """The check-up stored under ``checkup_id`` before, and whether from this very request."""
    text = checkups.stored_text(session, checkup_id)
    if text is None:
        return None
    stored = CheckupOut.model_validate_json(text)
    same = (
        stored.plan_id == plan_id and checkups.stored_request(session, checkup_id) == request_json
    )
    return _Earlier(same, text)


def _replayed(
    request: Request, caller: Caller, session: Session, plan_id: str, checkup_id: str, text: str
) -> RedirectResponse:
    """The answer to a form posted again: its check-up's page (the read recorded as a
    replay, as a plan's is)."""
    audit.record(
        session,
        request_origin(request, caller.principal),
        action="checkup.replay",
        status=201,
        plan_id=plan_id,
        document_sha256=sha256_hex(text),
    )
    return RedirectResponse(_checkup_location(plan_id, checkup_id), status_code=303)


@router.post("/plans/{plan_id}/checkups/new", name="web_create_checkup")
def create_checkup(
    request: Request,
    caller: CheckupWriter,
    plan_id: str,
    form: FormDep,
    session: SessionDep,
    settings: SettingsDep,
) -> Response:
    """Record a check-up (as ``POST /v1/plans/{id}/checkups``), then show it."""
    plan, _ = visible_plan(request, caller, session, plan_id, action="checkup.create")
    spec = checkup_form(plan, settings)
    values = {name: value for name, value in form.items() if name not in _NOT_VALUES}
    key = form.get("idempotency_key", "")
    key = key if _IDEMPOTENCY.match(key) else str(uuid.uuid4())
    checked, errors = checkup_request(plan, spec, values)
    if checked is not None:
        request_json = checked.model_dump_json(exclude_unset=True)
        checkup_id = checkup_id_for(caller.principal.key_id, plan_id, key)
        earlier = _earlier(session, checkup_id, plan_id, request_json)
        if earlier is not None and earlier.same:
            return _replayed(request, caller, session, plan_id, checkup_id, earlier.text)
        if earlier is not None:
            errors = [_reused_form_error()]
            key = str(uuid.uuid4())
        else:
            try:
                checkup = checkup_document(plan, checked, settings).model_copy(
                    update={"id": checkup_id}
                )
                store_checkup(
                    session,
                    request_origin(request, caller.principal),
                    checkup,
                    request_json=request_json,
                )
                return RedirectResponse(_checkup_location(plan_id, checkup_id), status_code=303)
            except FixatorError as exc:
                errors = forms.fixator_errors(exc)
            except IntegrityError:
                # the same form, posted twice at once: the other post stored it first
                raced = _earlier(session, checkup_id, plan_id, request_json)
                if raced is None or not raced.same:
                    raise
                return _replayed(request, caller, session, plan_id, checkup_id, raced.text)
    return _form_page(
        request, caller, plan, spec, values, errors=errors, idempotency_key=key, status=422
    )


def _reused_form_error() -> forms.FieldError:
    return forms.FieldError(
        "",
        "This form recorded a check-up already, with other values: check the values and send "
        "them again to record another check-up.",
    )


# --- the check-up's page ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StrutRow:
    """One strut on the check-up's page."""

    strut: int
    colour: str
    css: str
    size: str
    prescribed: str
    found: str
    difference: str
    off_plan: bool
    cause: str
    """The likely slip in plain words, ``""`` when none fits (or the strut is on plan)."""


def _mm(value: float) -> str:
    return f"{value:.1f}"


def _signed_mm(value: float) -> str:
    text = f"{value:+.1f}"
    return "0.0" if text in ("+0.0", "-0.0") else text


def _cause_words(cause: str | None, exchanged_with: int | None) -> str:
    if cause is None:
        return ""
    if cause == "exchanged":
        return f"exchanged with strut {exchanged_with}"
    return CAUSE_WORDS[cause]


def strut_rows(plan: Plan, checkup: CheckupOut) -> list[StrutRow]:
    """The check-up's struts as its page's table shows them."""
    colours = strut_colours(plan)
    return [
        StrutRow(
            strut=s.strut,
            colour=colours[s.strut - 1],
            css=css_colour(colours[s.strut - 1]) or STRUT_COLOURS[s.strut - 1][1],
            size=checkup.strut_sizes[s.strut - 1],
            prescribed=_mm(s.prescribed_mm),
            found=_mm(s.found_mm),
            difference=_signed_mm(s.difference_mm),
            off_plan=s.off_plan,
            cause=_cause_words(s.cause, s.exchanged_with),
        )
        for s in checkup.struts
    ]


def _paper_quantity(name: str, value: float) -> tuple[str, str]:
    """A paper measurement as the page names it: ``("beta_AP", "2.0 deg")``."""
    unit = "deg" if name.endswith("_deg") else "mm"
    return name.removesuffix("_deg").removesuffix("_mm"), f"{fmt_fixed(value, 1)} {unit}"


def residual_rows(checkup: CheckupOut) -> dict[str, list[tuple[str, str]]]:
    """The deformity left: in clinical terms (when known; each component in its own word,
    "2.0° valgus", never a negative word) and in the paper's symbols."""
    residual = checkup.residual_deformity
    if residual is None:
        return {}
    rows: dict[str, list[tuple[str, str]]] = {}
    if residual.clinical is not None:
        rows["In clinical terms"] = [
            (label, signed_words(key, residual.clinical[key]))
            for key, (label, *_) in CLINICAL_COMPONENT_WORDS.items()
            if key in residual.clinical
        ]
    rows["In the paper's symbols"] = [_paper_quantity(k, v) for k, v in residual.paper.items()]
    return rows


@router.get("/plans/{plan_id}/checkups/{checkup_id}", name="web_checkup")
def checkup_page(
    request: Request, caller: CheckupReader, plan_id: str, checkup_id: str, session: SessionDep
) -> Response:
    """A check-up: each strut against the plan, the likely slips, where the frame stands."""
    plan, _ = visible_plan(request, caller, session, plan_id, action="checkup.read")
    checkup = plan_checkup(session, plan_id, checkup_id)
    text = checkups.stored_text(session, checkup.id) or ""
    record_read(request, caller, session, plan_id, text, action="checkup.read")
    context = {
        "plan": plan,
        "checkup": checkup,
        "rows": strut_rows(plan, checkup),
        "residual": residual_rows(checkup),
        "revise_url": f"{PREFIX}/plans/{quote(plan_id, safe='')}/revise"
        f"?checkup_id={quote(checkup.id, safe='')}",
    }
    return render(request, "checkup.html.j2", caller, context)
