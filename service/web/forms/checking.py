"""The request checked as the API checks it (:func:`validate`), its errors as the API's
problem pointers, and each error placed next to the field or fieldset its pointer names
(:func:`place_errors`); the fields a form still needs (:func:`missing_fields`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from pydantic import ValidationError

from gsfixator_core.errors import FixatorError
from service.problems import fixator_problem, validation_problem
from service.schemas import PlanRequest, plan_request
from service.schemas.measurements import DEFORMITY_FIELDS
from service.web.forms.fields import STRUCTURES_POINTER, Field, FieldError, PlanForm


def validate(data: Mapping[str, Any]) -> tuple[PlanRequest | None, list[FieldError]]:
    """The request, checked by the API's model; or its errors, at the API's pointers.

    When the request gives a deformity in clinical terms that is itself refused, the model
    also misses the six paper measurements it would have given; those errors are left out,
    since the form did not offer those fields (the deformity's own errors say what to fix).
    """
    try:
        return plan_request(dict(data)), []
    except ValidationError as exc:
        errors = [{**error, "loc": ("body", *error["loc"])} for error in exc.errors()]
        problem = validation_problem(errors)
        unsent = _unsent_paper_measurements(data)
        return None, [
            FieldError(entry.get("pointer") or "", entry["detail"])
            for entry in problem.get("errors", [])
            if (entry.get("pointer") or "") not in unsent
        ]


def _unsent_paper_measurements(data: Mapping[str, Any]) -> frozenset[str]:
    """The pointers of the paper's six measurements a clinical request does not hold."""
    if "deformity" not in data:
        return frozenset()
    given = data.get("measurements") or {}
    return frozenset(f"/measurements/{name}" for name in DEFORMITY_FIELDS if name not in given)


def fixator_errors(exc: FixatorError) -> list[FieldError]:
    """A domain error of the planning as the API's problem says it (at its field's pointer)."""
    problem = fixator_problem(exc)
    entries = problem.get("errors") or [{"pointer": "", "detail": problem["detail"]}]
    return [FieldError(entry.get("pointer") or "", entry["detail"]) for entry in entries]


def _remap(pointer: str, rows: Mapping[int, int]) -> str:
    prefix = STRUCTURES_POINTER + "/"
    if not pointer.startswith(prefix):
        return pointer
    index, _, rest = pointer[len(prefix) :].partition("/")
    if not index.isdigit() or int(index) not in rows:
        return pointer
    return f"{prefix}{rows[int(index)]}" + (f"/{rest}" if rest else "")


def in_form_rows(errors: Iterable[FieldError], rows: Mapping[int, int]) -> list[FieldError]:
    """The request's errors with each structure at risk named by its form row again (blank
    rows were left out of the request, so its indices may differ)."""
    return [FieldError(_remap(error.pointer, rows), error.detail) for error in errors]


def combined(
    own: Sequence[FieldError], api: Iterable[FieldError], rows: Mapping[int, int]
) -> list[FieldError]:
    """The form's own errors, then the API model's (in form rows), less those the form's own
    explain already (a required value whose text was not a number)."""
    covered = [error.pointer for error in own]
    # an API error at a field the form's own errors name, inside it, or around it (the
    # model's "Field required" of a whole part whose fields the form lists one by one)
    rest = [
        error
        for error in in_form_rows(api, rows)
        if not any(
            error.pointer == c
            or error.pointer.startswith(c + "/")
            or (error.pointer and c.startswith(error.pointer + "/"))
            for c in covered
        )
    ]
    return [*own, *rest]


def place_errors(form: PlanForm, errors: Iterable[FieldError]) -> dict[str, list[str]]:
    """Each error under the pointer of the field or fieldset it is shown at: the longest
    anchor that is its pointer or a parent of it (``/frame/distal_ring_sides_mm/1`` at the
    distal sides field, ``/frame`` at the frame section, anything else at the form's top)."""
    anchors = form.anchors()
    placed: dict[str, list[str]] = {}
    for error in errors:
        pointer = error.pointer
        where = max(
            (a for a in anchors if pointer == a or pointer.startswith(a + "/") or a == ""),
            key=len,
        )
        detail = error.detail
        if pointer != where and where:
            detail = f"{pointer[len(where) + 1 :]}: {detail}"
        placed.setdefault(where, []).append(detail)
    return placed


def _blank(f: Field, posted: Mapping[str, str]) -> bool:
    return not any(posted.get(name, "").strip() for name in f.names())


def _missing_words(f: Field, label: str) -> str:
    verb = "choose" if f.kind in ("choice", "radio") else "enter"
    return f"{verb} the {label[0].lower()}{label[1:]}" + (f" ({f.symbol})" if f.symbol else "")


def missing_fields(form: PlanForm, posted: Mapping[str, str]) -> list[FieldError]:
    """Every value the form needs that ``posted`` leaves blank, each at its field in the
    form's own words (so that one submit lists them all): the fields marked required of the
    options chosen and of the mounting case chosen, where A1 points (a direction or an
    angle), and in case 3 one of the proximal fragment's two lengths."""
    case_text = posted.get("/mounting_case", "").strip()
    case = int(case_text) if case_text in ("1", "2", "3") else None
    errors: list[FieldError] = []
    for section in form.sections:
        for group in section.groups:
            if not section.read(group, posted):
                continue
            by_name = {f.pointer.rsplit("/", 1)[-1]: f for f in group.fields}
            for f in group.fields:
                if f.cases and case not in f.cases:
                    continue
                if f.required_in(case) and _blank(f, posted):
                    errors.append(FieldError(f.pointer, _missing_words(f, f.label)))
            if group.kind == "deformity-clinical":
                direction, angle = by_name["a1_direction"], by_name["a1_angle_deg"]
                if _blank(direction, posted) and _blank(angle, posted):
                    errors.append(
                        FieldError(
                            direction.pointer,
                            "choose where joint A1 points, or give its angle from anterior",
                        )
                    )
                elif not _blank(direction, posted) and not _blank(angle, posted):
                    errors.append(
                        FieldError(
                            direction.pointer,
                            "choose where joint A1 points or give its angle, not both",
                        )
                    )
            lengths = [by_name.get("b_mm"), by_name.get("b_L_mm")]
            if case == 3 and all(lengths) and all(_blank(f, posted) for f in lengths if f):
                errors.append(
                    FieldError(
                        "/measurements/b_mm",
                        "enter the proximal fragment length (b) or its length on the lateral "
                        "film (b_L) for mounting case 3",
                    )
                )
    return errors
