"""Radiographic and clinical measurements, and which of them each mounting case needs.

Symbols are the paper's (Section 2, Appendix D); the axes are those of the proximal ring frame
Gxyz: origin at the proximal ring centre G, z along the ring normal towards the distal ring, x
through joint A1. The lateral radiograph is projected along x (it shows the yz plane), the AP
radiograph along y (the xz plane), the axial view along z.
"""

from __future__ import annotations

from functools import cache
from typing import Annotated, Final, Literal

from pydantic import BeforeValidator, Field, ValidationInfo

from service.schemas.base import (
    Coordinate,
    FieldError,
    InputModel,
    PositiveLength,
    TiltAngle,
    TurnAngle,
    integral_literal,
    narrowed_model,
    raise_field_errors,
)

__all__ = [
    "B_ALTERNATIVES",
    "DEFORMITY_FIELDS",
    "OFFSET_FIELDS",
    "REQUIRED",
    "Measurements",
    "MountingCase",
    "case_field_errors",
    "case_measurements",
    "check_case_fields",
    "required_fields",
    "variant_name",
]

MountingCase = Annotated[Literal[1, 2, 3], BeforeValidator(integral_literal)]
#: A bone's diameter at the fracture, mm (a finger phalanx to a femoral shaft and beyond).
BoneDiameter = Annotated[float, Field(ge=5, le=80, allow_inf_nan=False)]
#: The gap between the bone ends at mounting: within a fragment length either way, mm.
BoneEndGap = Annotated[float, Field(ge=-100, le=100, allow_inf_nan=False)]
#: The six measurements a clinical ``deformity`` replaces.
DEFORMITY_FIELDS: Final = (
    "beta_AP_deg",
    "beta_L_deg",
    "delta_Ax_deg",
    "e_x_mm",
    "e_y_mm",
    "e_z_mm",
)


class Measurements(InputModel):
    """The measured inputs of one mounting case (which ones: see ``mounting_case``)."""

    e_x_mm: Coordinate | None = Field(
        None,
        description=(
            "e_x: translation of the distal fragment end G1' relative to the proximal fragment "
            "end K along x (KG1' = e_x i + e_y j + e_z k, paper eq 13), AP radiograph, mm. "
            "Cases 1-3 (in cases 2 and 3 only compared with the opening the model predicts at "
            "step 0, a warning if they differ)."
        ),
    )
    e_y_mm: Coordinate | None = Field(
        None,
        description=(
            "e_y: translation of the distal fragment end G1' relative to the proximal fragment "
            "end K along y (paper eq 13), lateral radiograph, mm. Cases 1-3."
        ),
    )
    e_z_mm: Coordinate | None = Field(
        None,
        description=(
            "e_z: translation of the distal fragment end G1' relative to the proximal fragment "
            "end K along z (paper eq 13), lateral and AP radiographs, mm. Cases 1-3."
        ),
    )
    b_mm: PositiveLength | None = Field(
        None,
        description=(
            "b: length of the proximal fragment, from the proximal ring plane to its fracture "
            "end K (GK = q_x i + q_y j + b k, paper eq 12), mm, > 0. Cases 1 and 2; in case 3 "
            "give either b_mm or b_L_mm."
        ),
    )
    b_L_mm: PositiveLength | None = Field(
        None,
        description=(
            "b_L: projected length of the proximal fragment on the lateral radiograph, mm, > 0 "
            "(b follows from it as c from c_L, paper eq 10, along the proximal fragment's axis). "
            "Case 3 only, instead of b_mm."
        ),
    )
    c_L_mm: PositiveLength | None = Field(
        None,
        description=(
            "c_L: projected length of the distal fragment, from the distal ring plane to its "
            "fracture end G1', on the lateral radiograph, mm, > 0; the true length c follows "
            "from paper eq 10. Cases 1-3."
        ),
    )
    beta_L_deg: TiltAngle | None = Field(
        None,
        description=(
            "beta_L: angle between the z axis and the distal fragment axis projected on the "
            "lateral (yz) radiograph, deg, right-hand sign, -90 < beta_L < 90 "
            "(paper eqs 1-5). Cases 1-3."
        ),
    )
    beta_AP_deg: TiltAngle | None = Field(
        None,
        description=(
            "beta_AP: angle between the z axis and the distal fragment axis projected on the AP "
            "(xz) radiograph, deg, right-hand sign, -90 < beta_AP < 90 (paper eqs 1-5). "
            "Cases 1-3."
        ),
    )
    beta_L_prox_deg: TiltAngle | None = Field(
        None,
        description=(
            "beta'_L: angle between the z axis and the proximal fragment axis projected on the "
            "lateral (yz) radiograph, deg, right-hand sign, -90 < beta'_L < 90 "
            "(paper eqs 48-52). Case 3 only."
        ),
    )
    beta_AP_prox_deg: TiltAngle | None = Field(
        None,
        description=(
            "beta'_AP: angle between the z axis and the proximal fragment axis projected on the "
            "AP (xz) radiograph, deg, right-hand sign, -90 < beta'_AP < 90 (paper eqs 48-52). "
            "Case 3 only."
        ),
    )
    q_x_mm: Coordinate | None = Field(
        None,
        description=(
            "q_x: offset along x of the proximal fragment centre G' from the proximal ring "
            "centre G, in the proximal ring plane (GG' = q_x i + q_y j, paper eqs 12, 42), "
            "axial view, mm. Cases 1-3."
        ),
    )
    q_y_mm: Coordinate | None = Field(
        None,
        description=(
            "q_y: offset along y of the proximal fragment centre G' from the proximal ring "
            "centre G, in the proximal ring plane (paper eqs 12, 42), axial view, mm. Cases 1-3."
        ),
    )
    r_x_mm: Coordinate | None = Field(
        None,
        description=(
            "r_x: offset along x of the distal fragment axis point G1'' from the distal ring "
            "centre G1, in the distal ring plane, seen with the rings parallel (paper eqs 14, "
            "45-46), axial view, mm. Cases 1-3."
        ),
    )
    r_y_mm: Coordinate | None = Field(
        None,
        description=(
            "r_y: offset along y of the distal fragment axis point G1'' from the distal ring "
            "centre G1, in the distal ring plane (paper eqs 14, 45-46), axial view, mm. "
            "Cases 1-3."
        ),
    )
    delta_0_deg: TurnAngle | None = Field(
        None,
        description=(
            "delta_0: rotation of the distal ring relative to the proximal ring about z at "
            "mounting (paper eqs 38-40, 45-46), axial view, deg, -180..180. Cases 1-3."
        ),
    )
    delta_Ax_deg: TurnAngle | None = Field(
        None,
        description=(
            "delta_Ax: projected rotation of the distal fragment relative to the proximal "
            "fragment about the bone axis in the axial view (paper eqs 8-9, 37), clinical "
            "examination, deg, -180..180. Cases 1-3."
        ),
    )
    h_0_mm: PositiveLength | None = Field(
        None,
        description=(
            "h_0: height of the distal ring plane above the proximal ring plane along z at "
            "mounting, rings parallel (paper eqs 38-40), mm, > 0. Cases 2 and 3."
        ),
    )
    bone_diameter_mm: BoneDiameter | None = Field(
        None,
        description=(
            "Diameter of the bone at the level of the fracture or osteotomy, mm (not in the "
            "paper): the fragment end discs that must not run into each other, and the cortex "
            "whose speed is limited. When absent, 30 mm is assumed and the plan warns. All cases."
        ),
    )
    bone_end_gap_mm: BoneEndGap | None = Field(
        None,
        description=(
            "The gap between the bone ends at mounting, along the bone, mm (not in the paper), "
            "only with the deformity in clinical terms: 0 (the default) the ends touch, as "
            "after an osteotomy; negative they overlap, as in a shortened fracture; a revision's "
            "default is the gap its parent's correction left. 'short X' "
            "ends the correction with the ends X mm further apart; 'long X' closes X mm of the "
            "gap and is refused as bone_contact where that presses the ends together."
        ),
    )


_COMMON: Final = (
    "e_x_mm",
    "e_y_mm",
    "e_z_mm",
    "c_L_mm",
    "beta_L_deg",
    "beta_AP_deg",
    "q_x_mm",
    "q_y_mm",
    "r_x_mm",
    "r_y_mm",
    "delta_0_deg",
    "delta_Ax_deg",
)
#: The measurements each case requires (case 3 also needs one of b_mm / b_L_mm).
REQUIRED: Final[dict[int, tuple[str, ...]]] = {
    1: (*_COMMON, "b_mm"),
    2: (*_COMMON, "b_mm", "h_0_mm"),
    3: (*_COMMON, "beta_L_prox_deg", "beta_AP_prox_deg", "h_0_mm"),
}
#: Case 3's alternative proximal fragment lengths: exactly one of them is given.
B_ALTERNATIVES: Final = ("b_mm", "b_L_mm")
#: Measurements every case allows and none requires.
_OPTIONAL: Final = ("bone_diameter_mm",)
#: The measurements request's ``frame_offsets`` replaces: where the proximal ring sits on the
#: proximal fragment (in case 3 ``b_L_mm`` too, as the alternative of ``b_mm``).
OFFSET_FIELDS: Final = ("b_mm", "b_L_mm", "q_x_mm", "q_y_mm")
#: The measurements of each case the frame offsets give (case 3: ``b_mm``, never ``b_L_mm``).
_OFFSET_REPLACES: Final[dict[int, tuple[str, ...]]] = {
    case: ("b_mm", "q_x_mm", "q_y_mm") for case in REQUIRED
}
#: Measurements only the deformity in clinical terms allows.
CLINICAL_ONLY: Final = ("bone_end_gap_mm",)


def case_field_errors(
    case: int,
    measurements: Measurements,
    *,
    clinical_deformity: bool = False,
    frame_offsets: bool = False,
) -> list[FieldError]:
    """The errors of ``measurements`` for mounting ``case``: missing, unused or ambiguous fields.

    With ``clinical_deformity`` the six deformity measurements come from the request's
    ``deformity`` and must not be given here too; with ``frame_offsets`` likewise
    :data:`OFFSET_FIELDS` (``b_mm``, ``b_L_mm``, ``q_x_mm``, ``q_y_mm``) come from the
    request's ``frame_offsets``. Locations are relative to the request (``(name,)``).
    """
    given = {name for name in Measurements.model_fields if getattr(measurements, name) is not None}
    if frame_offsets:
        twice: list[FieldError] = [
            (
                (name,),
                "given_twice",
                f"{name} is given by the frame offsets too; give one form",
                {"mounting_case": case},
            )
            for name in OFFSET_FIELDS
            if name in given
        ]
        if twice:
            return twice
        given |= set(_OFFSET_REPLACES[case])
    if clinical_deformity:
        both: list[FieldError] = [
            (
                (name,),
                "given_twice",
                f"{name} is given by the deformity in clinical terms too; give one form",
                {"mounting_case": case},
            )
            for name in DEFORMITY_FIELDS
            if name in given
        ]
        if both:
            return both
        given |= set(DEFORMITY_FIELDS)
    allowed = (
        set(REQUIRED[case])
        | (set(B_ALTERNATIVES) if case == 3 else set())
        | {"bone_diameter_mm"}
        | (set(CLINICAL_ONLY) if clinical_deformity else set())
    )
    if not clinical_deformity:
        clinical_only: list[FieldError] = [
            (
                (name,),
                "clinical_form_only",
                f"{name} goes with the deformity in clinical terms; with the paper's "
                "measurements the fracture opening e_x_mm, e_y_mm, e_z_mm gives the bone ends",
                {"mounting_case": case},
            )
            for name in CLINICAL_ONLY
            if name in given
        ]
        if clinical_only:
            return clinical_only
    errors: list[FieldError] = [
        (
            (name,),
            "missing_for_case",
            f"{name} is required for mounting case {case}",
            {"mounting_case": case},
        )
        for name in REQUIRED[case]
        if name not in given
    ]
    if case == 3 and not frame_offsets:
        either = [name for name in B_ALTERNATIVES if name in given]
        if not either:
            errors.append(
                (
                    ("b_L_mm",),
                    "missing_for_case",
                    "b_L_mm (or b_mm) is required for mounting case 3",
                    {"mounting_case": case},
                )
            )
        elif len(either) == 2:
            errors.append(
                (
                    ("b_mm",),
                    "ambiguous_for_case",
                    "give b_L_mm or b_mm for mounting case 3, not both",
                    {"mounting_case": case},
                )
            )
    errors.extend(
        (
            (name,),
            "unused_by_case",
            f"{name} is not used by mounting case {case}; remove it",
            {"mounting_case": case},
        )
        for name in Measurements.model_fields
        if name in given and name not in allowed
    )
    return errors


def check_case_fields(measurements: Measurements, info: ValidationInfo) -> Measurements:
    """Field validator of ``measurements``: refuse what ``mounting_case`` (validated before it)
    does not allow, each error at its own field."""
    case = info.data.get("mounting_case")
    if case in REQUIRED:
        clinical = info.data.get("deformity") is not None
        offsets = info.data.get("frame_offsets") is not None
        raise_field_errors(
            "Measurements",
            case_field_errors(
                case, measurements, clinical_deformity=clinical, frame_offsets=offsets
            ),
        )
    return measurements


def required_fields(
    case: int, *, clinical: bool, b_field: str | None = None, offsets: bool = False
) -> frozenset[str]:
    """The measurements a request of mounting ``case`` must give: :data:`REQUIRED`, less the six
    a clinical ``deformity`` gives (``clinical``) and those ``frame_offsets`` give
    (``offsets``), plus case 3's chosen ``b_field`` (one of :data:`B_ALTERNATIVES`; ``None`` in
    cases 1 and 2 and with ``offsets``)."""
    names = set(REQUIRED[case]) | ({b_field} if b_field is not None else set())
    if offsets:
        names -= set(OFFSET_FIELDS)
    return frozenset(names - set(DEFORMITY_FIELDS) if clinical else names)


def _why_absent(name: str, needed: frozenset[str], case: int, *, offsets: bool) -> str:
    """Why a measurement has no place in a variant (its JSON schema's description)."""
    if offsets and name in OFFSET_FIELDS:
        return "Given by the frame offsets"
    if name in CLINICAL_ONLY:
        return "Only with the deformity in clinical terms"
    if name in B_ALTERNATIVES and case == 3:
        (given,) = needed & set(B_ALTERNATIVES)
        return f"{given} is given instead"
    if name in DEFORMITY_FIELDS and name in REQUIRED[case]:
        return "Given by the deformity in clinical terms"
    return f"Not used by mounting case {case}"


def variant_name(case: int, *, clinical: bool, b_field: str | None, offsets: bool = False) -> str:
    """The name of a variant (``Case3ClinicalBL``, ``Case1ClinicalOffsets``), after which its
    models are named."""
    form = "Clinical" if clinical else "Measured"
    length = {None: "", "b_mm": "B", "b_L_mm": "BL"}[b_field]
    return f"Case{case}{form}{length}{'Offsets' if offsets else ''}"


@cache
def case_measurements(
    case: int, *, clinical: bool, b_field: str | None = None, offsets: bool = False
) -> type[Measurements]:
    """The measurements of one variant of a plan request, a :class:`Measurements` whose JSON
    schema requires exactly :func:`required_fields` and allows nothing else but
    ``bone_diameter_mm`` (other fields only absent or null, as the service reads them)."""
    needed = required_fields(case, clinical=clinical, b_field=b_field, offsets=offsets)
    what = "the deformity in clinical terms" if clinical else "the six deformity measurements"
    b_doc = f", {b_field}" if b_field is not None else ""
    offsets_doc = ", the proximal ring placed by its frame offsets" if offsets else ""
    optional = (*_OPTIONAL, *(CLINICAL_ONLY if clinical else ()))
    absent = {
        name: f"{_why_absent(name, needed, case, offsets=offsets)}: leave it out."
        for name in Measurements.model_fields
        if name not in needed and name not in optional
    }
    return narrowed_model(
        Measurements,
        f"Measurements{variant_name(case, clinical=clinical, b_field=b_field, offsets=offsets)}",
        f"The measurements of mounting case {case} with {what}{b_doc}{offsets_doc}.",
        required=sorted(needed, key=list(Measurements.model_fields).index),
        absent=absent,
    )
