"""The plan request as the schema publishes it: one variant per mounting case and form; and
the inverse kinematics request the same way, one variant per mounting case.

:class:`~service.schemas.plan.PlanRequest` reads every measurement as optional and refuses, field
by field, what ``mounting_case`` does not allow (:func:`~service.schemas.measurements.
case_field_errors`). Its variants here say the same thing in their JSON schema: each requires
exactly the measurements of its case and form and allows no other (an unused one only absent or
null, which the service reads as not given). They are built from
:data:`~service.schemas.measurements.REQUIRED`, so the rule is written once, and combined into
one union chosen by ``mounting_case``, then by the form of the deformity (measured or clinical)
and in case 3 by which of ``b_mm`` / ``b_L_mm`` is given. Inside each, the frame and the
clinical deformity are the unions of their own forms (ring triangles or joints; A1 by direction
or by angle), for the same reason.

The union decides the schema; :func:`plan_request` decides what is accepted, and the union must
agree with it. It validates with :class:`PlanRequest` first, so a refused request gets the very
errors it always got (``missing_for_case`` at ``/measurements/e_x_mm``, never a union tag in a
pointer), then with the union, whose variant (a :class:`PlanRequest` subclass) it answers.
:func:`inverse_request` does the same for :class:`~service.schemas.kinematics.InverseRequest`,
whose measurements are always measured (the inverse kinematics has no clinical form).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from functools import cache
from typing import Annotated, Any, Final, Literal, cast

from pydantic import BeforeValidator, Field, PlainValidator, TypeAdapter, ValidationError

from service.schemas.base import integral_as_int, integral_literal, narrowed_model, tagged_union
from service.schemas.deformity import deformity_union
from service.schemas.frame import frame_union
from service.schemas.kinematics import InverseRequest
from service.schemas.measurements import (
    B_ALTERNATIVES,
    REQUIRED,
    case_measurements,
    variant_name,
)
from service.schemas.plan import PlanRequest
from service.schemas.plan.correction import MAX_STRUCTURES, Correction, StructureAtRisk

__all__ = [
    "INVERSE_REQUEST_VARIANTS",
    "PLAN_REQUEST_VARIANTS",
    "InverseRequestBody",
    "PlanRequestBody",
    "VariantKey",
    "inverse_request",
    "inverse_request_variant",
    "plan_request",
    "plan_request_variant",
    "variant_keys",
]

#: ``offsets``: the deformity in clinical terms and the proximal ring by its frame offsets.
Form = Literal["measured", "clinical", "offsets"]
#: One variant: ``(mounting_case, form, b_field)``; ``b_field`` is ``None`` but in case 3
#: (and there ``None`` too in the ``offsets`` form, which gives neither length).
VariantKey = tuple[int, Form, str | None]

_log = logging.getLogger(__name__)
_FORMS: Final[tuple[Form, ...]] = ("measured", "clinical", "offsets")
_MEASURED_DEFORMITY_DOC: Final = (
    "Not in this form (the six deformity measurements are in measurements): leave it out."
)
_NO_OFFSETS_DOC: Final = (
    "Not in this form (the proximal ring is placed by b_mm, q_x_mm and q_y_mm in "
    "measurements): leave it out."
)


def variant_keys(case: int) -> tuple[VariantKey, ...]:
    """The variants of mounting ``case``: each form, and in case 3 each of ``b_mm`` /
    ``b_L_mm`` (but in the ``offsets`` form, which gives neither)."""
    lengths: tuple[str | None, ...] = B_ALTERNATIVES if case == 3 else (None,)
    return tuple(
        (case, form, b_field)
        for form in _FORMS
        for b_field in (lengths if form != "offsets" else (None,))
    )


def _tag(key: VariantKey) -> str:
    """The union tag of a variant (internal: tags never reach a problem's pointer)."""
    case, form, b_field = key
    return " ".join(str(part) for part in (case, form, b_field) if part is not None)


def _literal(value: int) -> Any:
    """``Literal[value]`` of a value known at run time only (``2.0`` read as ``2``, as
    :data:`~service.schemas.measurements.MountingCase` reads it)."""
    return Annotated[cast(Any, Literal)[value], BeforeValidator(integral_literal)]


@cache
@cache
def measured_correction() -> type[Correction]:
    """The correction of a request whose deformity is measured on the radiographs: its
    structures at risk placed by ``position_mm`` only (anatomical words need the clinical
    deformity's side and A1 direction to say where medial and anterior lie)."""
    structure = narrowed_model(
        StructureAtRisk,
        "StructureAtRiskMeasured",
        "A structure at risk placed in the distal fragment frame (position_mm).",
        required=("position_mm",),
        absent={
            "position": "A position in anatomical words needs the deformity in clinical "
            "terms: give position_mm."
        },
    )
    return narrowed_model(
        Correction,
        "CorrectionMeasured",
        "The correction of a request whose deformity is measured on the radiographs.",
        types_={
            "structures_at_risk": Annotated[
                list[structure],  # type: ignore[valid-type]  # a model made at run time
                Field(max_length=MAX_STRUCTURES),
            ]
        },
    )


def plan_request_variant(key: VariantKey) -> type[PlanRequest]:
    """The :class:`PlanRequest` of one variant: its ``mounting_case``, its ``deformity`` (required
    in the clinical form, absent or null in the measured one), its measurements
    (:func:`~service.schemas.measurements.case_measurements`), and a frame and a deformity that
    are themselves the unions of their forms."""
    case, form, b_field = key
    offsets = form == "offsets"
    clinical = form != "measured"
    absent = {} if offsets else {"frame_offsets": _NO_OFFSETS_DOC}
    if not clinical:
        absent["deformity"] = _MEASURED_DEFORMITY_DOC
    return narrowed_model(
        PlanRequest,
        f"PlanRequest{variant_name(case, clinical=clinical, b_field=b_field, offsets=offsets)}",
        (
            f"A plan request of mounting case {case}, the deformity "
            + ("in clinical terms" if clinical else "measured on the radiographs")
            + (f", the proximal fragment given by {b_field}" if b_field else "")
            + (", the proximal ring placed by its frame offsets" if offsets else "")
            + "."
        ),
        required=("deformity", *(("frame_offsets",) if offsets else ())) if clinical else (),
        absent=absent,
        types_={
            "mounting_case": _literal(case),
            "frame": frame_union(),
            "measurements": case_measurements(
                case, clinical=clinical, b_field=b_field, offsets=offsets
            ),
            **(
                {"deformity": deformity_union()}
                if clinical
                else {"correction": measured_correction()}
            ),
        },
    )


def _get(value: object, name: str) -> object:
    """Field ``name`` of a request as a dict (JSON) or as a model (an instance to serialise)."""
    if isinstance(value, Mapping):
        return value.get(name)
    return getattr(value, name, None)


def _case(value: object) -> int | None:
    """A request's ``mounting_case``, if it is one (``2.0`` is, ``True`` is not)."""
    case = integral_as_int(_get(value, "mounting_case"))
    # bool is an int to Python, not to the schema (strict models refuse True for 1).
    return case if type(case) is int and case in REQUIRED else None


def _case_tag(value: object) -> str | None:
    case = _case(value)
    return None if case is None else str(case)


def _variant_tag(value: object) -> str | None:
    """The tag of a request within its case: its form, and in case 3 its proximal length."""
    form = "clinical" if _get(value, "deformity") is not None else "measured"
    if form == "clinical" and _get(value, "frame_offsets") is not None:
        form = "offsets"
    case = _case(value)
    if case != 3 or form == "offsets":
        return f"{case} {form}"
    measurements = _get(value, "measurements")
    given = [name for name in B_ALTERNATIVES if _get(measurements, name) is not None]
    return f"3 {form} {given[0]}" if len(given) == 1 else None


def _case_union(case: int) -> Any:
    """The variants of one case, chosen by form (and in case 3 by ``b_mm`` / ``b_L_mm``)."""
    return tagged_union(
        {_tag(key): plan_request_variant(key) for key in variant_keys(case)}, _variant_tag
    )


#: The union of every variant, chosen by ``mounting_case`` first.
PLAN_REQUEST_VARIANTS: Final[Any] = tagged_union(
    {str(case): _case_union(case) for case in REQUIRED}, _case_tag
)
_VARIANTS: Final[TypeAdapter[PlanRequest]] = TypeAdapter(PLAN_REQUEST_VARIANTS)


def plan_request(data: object) -> PlanRequest:
    """The plan request ``data`` (a JSON object's value) holds, as its variant.

    Validated once, as its variant (every variant is a :class:`PlanRequest` whose validators
    still run). Only a request no variant accepts is validated again, as :class:`PlanRequest`,
    to be refused with its errors (every field's own, at its own location). A request
    :class:`PlanRequest` accepts and no variant does would be a schema narrower than the
    service: a bug of the schema, not of the request, so the request is still planned (as the
    wide model reads it) and the bug is logged for the operator; the fuzzing tests look for it.
    """
    try:
        return _VARIANTS.validate_python(data)
    except ValueError as exc:
        accepted = PlanRequest.model_validate(data)
        _log.error(
            "the published plan request schema refuses a request the service accepts (%d "
            "errors, first at %s); planned as the service reads it",
            len(exc.errors()) if isinstance(exc, ValidationError) else 1,
            exc.errors()[0]["loc"] if isinstance(exc, ValidationError) and exc.errors() else "?",
        )
        return accepted


#: The body of every operation that takes a plan request: validated by :func:`plan_request`,
#: published as the union of its variants.
PlanRequestBody = Annotated[
    PlanRequest, PlainValidator(plan_request, json_schema_input_type=PLAN_REQUEST_VARIANTS)
]


@cache
def inverse_request_variant(case: int, b_field: str | None = None) -> type[InverseRequest]:
    """The :class:`InverseRequest` of mounting ``case`` (in case 3, with ``b_field``): its
    ``mounting_case``, exactly its measurements, and a frame that is the union of its forms."""
    return narrowed_model(
        InverseRequest,
        f"InverseRequest{variant_name(case, clinical=False, b_field=b_field)}",
        (
            f"An inverse kinematics request of mounting case {case}"
            + (f", the proximal fragment given by {b_field}" if b_field else "")
            + "."
        ),
        types_={
            "mounting_case": _literal(case),
            "frame": frame_union(),
            "measurements": case_measurements(case, clinical=False, b_field=b_field),
        },
    )


def _inverse_tag(value: object) -> str | None:
    """The tag of an inverse request within its case: in case 3 its proximal length."""
    case = _case(value)
    if case != 3:
        return str(case)
    measurements = _get(value, "measurements")
    given = [name for name in B_ALTERNATIVES if _get(measurements, name) is not None]
    return f"3 {given[0]}" if len(given) == 1 else None


def _inverse_case_union(case: int) -> Any:
    if case != 3:
        return tagged_union({str(case): inverse_request_variant(case)}, _inverse_tag)
    return tagged_union(
        {f"3 {b}": inverse_request_variant(3, b) for b in B_ALTERNATIVES}, _inverse_tag
    )


#: The union of the inverse request's variants, chosen by ``mounting_case`` first.
INVERSE_REQUEST_VARIANTS: Final[Any] = tagged_union(
    {str(case): _inverse_case_union(case) for case in REQUIRED}, _case_tag
)
_INVERSE_VARIANTS: Final[TypeAdapter[InverseRequest]] = TypeAdapter(INVERSE_REQUEST_VARIANTS)


def inverse_request(data: object) -> InverseRequest:
    """The inverse kinematics request ``data`` holds, as its variant: refused with the errors
    of :class:`InverseRequest`; one it accepts and no variant does is a bug of the schema,
    logged, and answered as the wide model reads it (validated once on success, as
    :func:`plan_request` is)."""
    try:
        return _INVERSE_VARIANTS.validate_python(data)
    except ValueError as exc:
        accepted = InverseRequest.model_validate(data)
        _log.error(
            "the published inverse kinematics request schema refuses a request the service "
            "accepts (first error at %s); answered as the service reads it",
            exc.errors()[0]["loc"] if isinstance(exc, ValidationError) and exc.errors() else "?",
        )
        return accepted


#: The body of ``POST /v1/kinematics/inverse``: validated by :func:`inverse_request`, published
#: as the union of its variants.
InverseRequestBody = Annotated[
    InverseRequest,
    PlainValidator(inverse_request, json_schema_input_type=INVERSE_REQUEST_VARIANTS),
]
