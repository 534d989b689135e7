"""A plan request, the plan returned (and stored), and a page of a patient's plans."""

from __future__ import annotations

import datetime as dt
from datetime import datetime
from typing import Annotated, Final, Literal, Self

from pydantic import (
    BeforeValidator,
    Field,
    StringConstraints,
    ValidationInfo,
    field_validator,
    model_validator,
)

from service.schemas.base import (
    MAX_LENGTH_MM,
    MAX_PATIENT_REF_LENGTH,
    PATIENT_REF_PATTERN,
    FiniteFloat,
    InputModel,
    InputVec3,
    Integer,
    OutputModel,
    SixLengths,
    Vec3,
    integral_as_int,
    integral_literal,
    raise_field_errors,
)
from service.schemas.clinic import Clinic
from service.schemas.deformity import Deformity
from service.schemas.frame import Frame
from service.schemas.frame_offsets import FrameOffsets
from service.schemas.measurements import Measurements, MountingCase, check_case_fields
from service.settings import STEPS_HARD_LIMIT, Weekday

__all__ = [
    "MAX_RATE_MM_PER_DAY",
    "MAX_STRUCTURES",
    "AnatomicalPosition",
    "Correction",
    "PatientRef",
    "Plan",
    "PlanContent",
    "PlanDraft",
    "PlanPage",
    "PlanRequest",
    "PlanSummary",
    "PlanWarning",
    "PointOfInterestOut",
    "ScheduleSummary",
    "Step",
    "StructureAtRisk",
    "StrutChangeOut",
    "StrutSizeOut",
]

#: A hospital's patient reference: printable, no surrounding blanks, at most 128 characters.
PatientRef = Annotated[
    str,
    StringConstraints(min_length=1, max_length=MAX_PATIENT_REF_LENGTH, pattern=PATIENT_REF_PATTERN),
]

#: Highest speed limit accepted, mm/day (an acute correction in one sitting is not scheduled).
MAX_RATE_MM_PER_DAY = 50.0
#: Most structures at risk one plan may name.
MAX_STRUCTURES = 20

_FRAME_DOC = "The fixator frame: ring triangles (3-3 frame) or explicit joints (6-6 frame)."
_CASE_DOC = (
    "How the fragments are fixed to the rings (paper Section 2): 1 = both fragments "
    "perpendicular to their rings (2.1); 2 = proximal fragment perpendicular, distal oblique, "
    "rings parallel at mounting (2.2); 3 = both fragments oblique (2.3)."
)
_MEASUREMENTS_DOC = "Radiographic and clinical measurements; which ones depends on mounting_case."


_Offset = Annotated[float, Field(ge=0, le=MAX_LENGTH_MM, allow_inf_nan=False)] | None

#: The pairs of words of an anatomical position, the first of each positive.
ANATOMICAL_PAIRS: Final = (
    ("lateral_mm", "medial_mm"),
    ("anterior_mm", "posterior_mm"),
    ("distal_mm", "proximal_mm"),
)


class AnatomicalPosition(InputModel):
    """Where a structure lies on the distal fragment, in the patient's words: across from the
    bone axis and along it from the osteotomy (each pair one word or none: zero), mm. Read
    with the deformity's side and A1 direction (and the rotary frame offset)."""

    medial_mm: _Offset = Field(None, description="Medial of the bone axis, mm.")
    lateral_mm: _Offset = Field(None, description="Lateral of the bone axis, mm.")
    anterior_mm: _Offset = Field(None, description="Anterior of the bone axis, mm.")
    posterior_mm: _Offset = Field(None, description="Posterior of the bone axis, mm.")
    proximal_mm: _Offset = Field(None, description="Proximal of the osteotomy, mm.")
    distal_mm: _Offset = Field(None, description="Distal of (below) the osteotomy, mm.")

    @model_validator(mode="after")
    def _one_word_a_pair(self) -> Self:
        raise_field_errors(
            "AnatomicalPosition",
            [
                (
                    (other,),
                    "opposite_words",
                    f"give {first} or {other}, not both: they point opposite ways",
                    {},
                )
                for first, other in ANATOMICAL_PAIRS
                if getattr(self, first) is not None and getattr(self, other) is not None
            ],
        )
        return self

    def signed(self) -> dict[str, float]:
        """``lateral_mm``, ``anterior_mm``, ``distal_mm``, each negative the other way."""
        out = {}
        for first, other in ANATOMICAL_PAIRS:
            plus, minus = getattr(self, first), getattr(self, other)
            out[first] = float(plus) if plus is not None else -float(minus or 0.0)
        return out


class StructureAtRisk(InputModel):
    """A point whose speed the schedule limits (a nerve, a vessel, a skin bridge)."""

    name: Annotated[str, StringConstraints(min_length=1, max_length=64)] = Field(
        ..., description="How the prescription names it, e.g. 'common peroneal nerve'."
    )
    position_mm: InputVec3 | None = Field(
        None,
        description=(
            "The point in the distal fragment frame: origin at the distal fragment end G1' "
            "(the fracture or osteotomy), axes u'v'w' of the distal bone frame, w' along the "
            "fragment axis towards the distal ring (docs/conventions.md), mm. Give this or "
            "position."
        ),
    )
    position: AnatomicalPosition | None = Field(
        None,
        description=(
            "The point in the patient's words (e.g. lateral_mm 20, posterior_mm 15, distal_mm "
            "30: 20 mm lateral and 15 mm posterior of the bone axis, 30 mm below the "
            "osteotomy), with a clinical deformity; the plan gives it in the distal fragment "
            "frame. Give this or position_mm."
        ),
    )
    max_rate_mm_per_day: float | None = Field(
        None,
        gt=0,
        le=MAX_RATE_MM_PER_DAY,
        allow_inf_nan=False,
        description="Its own speed limit, mm/day; default the correction's max_rate_mm_per_day.",
    )

    @model_validator(mode="after")
    def _one_position(self) -> Self:
        if (self.position_mm is None) == (self.position is None):
            raise_field_errors(
                "StructureAtRisk",
                [
                    (
                        ("position_mm",),
                        "structure_position",
                        "give the structure's position_mm (distal fragment frame) or its "
                        "position in anatomical words, exactly one",
                        {},
                    )
                ],
            )
        return self


#: The checks a surgeon may override by name.
Override = Literal["rate_limit", "bone_contact", "measurement_mismatch"]


class Correction(InputModel):
    """How the correction is delivered: calendar, rate limits, trajectory model."""

    steps: (
        Annotated[int, Field(ge=1, le=STEPS_HARD_LIMIT), BeforeValidator(integral_as_int)] | None
    ) = Field(
        None,
        description=(
            "n: number of adjustments from the mounting to the corrected configuration "
            "(paper eqs 56-58); the plan lists steps 0..n. Leave it out (recommended) to get "
            "the fewest days in which no point of interest moves faster than its limit. At "
            "most the service's GSFIXATOR_MAX_STEPS (default 1000). With n given, a schedule "
            "that moves any point faster than its limit is refused, unless overrides holds "
            "rate_limit."
        ),
        examples=[10],
    )
    days: (
        Annotated[int, Field(ge=1, le=STEPS_HARD_LIMIT), BeforeValidator(integral_as_int)] | None
    ) = Field(
        None,
        description=(
            "The correction over this many days (days x adjustments_per_day adjustments); not "
            "with steps. The pace rule (docs/pace.md) still applies: too few days is refused "
            "with the fewest days that keep it, unless overrides holds rate_limit."
        ),
        examples=[21],
    )
    start_date: dt.date | None = Field(
        None,
        strict=False,
        description=(
            "ISO 8601 date of day 1, the first adjustment day; a revision defaults to the day "
            "after its parent's last adjustment. Without it the schedule has days but no dates."
        ),
        examples=["2027-01-04"],
    )
    adjustments_per_day: Annotated[Literal[1, 2, 3, 4], BeforeValidator(integral_literal)] = Field(
        1, description="How many adjustments the patient makes a day (slots 1..k)."
    )
    max_rate_mm_per_day: float = Field(
        1.0,
        gt=0,
        le=MAX_RATE_MM_PER_DAY,
        allow_inf_nan=False,
        description=(
            "Speed limit of the distal fragment end G1', of eight points on its cortex at the "
            "fracture level and of every structure at risk without its own, mm/day (1.0 is the "
            "usual distraction rate). A point's speed on a day is the distance it travels over "
            "that day's adjustments, in the poses the printed, rounded readings produce."
        ),
    )
    overrides: Annotated[list[Override], Field(max_length=3)] = Field(
        default_factory=list,
        description=(
            "Checks the surgeon overrides, by name: rate_limit (an acute or fast correction "
            "faster than the limits), bone_contact (bone ends pressed into each other on the "
            "way), measurement_mismatch (measurements that disagree beyond 5 mm). The plan "
            "records them and every page of the prescription shows them in red."
        ),
    )
    latency_days: Annotated[int, Field(ge=0, le=60), BeforeValidator(integral_as_int)] | None = (
        Field(
            None,
            description=(
                "Days between the surgery and day 1 (printed on the prescription; with start_date "
                "it dates the surgery)."
            ),
        )
    )
    uncertainty_trials: Integer = Field(
        1000,
        ge=0,
        le=10000,
        description=(
            "Monte Carlo trials of the plan's uncertainty (seeded: the same request gives the "
            "same figures); 0 leaves it out."
        ),
    )
    checkup_every_days: (
        Annotated[int, Field(ge=1, le=90), BeforeValidator(integral_as_int)] | None
    ) = Field(
        None,
        description=(
            "A check-up every this many days of the correction: on the clinic day (clinic "
            "weekdays) nearest day N, 2N, ... at or before it; the last adjustment of that day "
            "is marked as a check-up row. Without start_date, days N, 2N, ..."
        ),
    )
    structures_at_risk: Annotated[list[StructureAtRisk], Field(max_length=MAX_STRUCTURES)] = Field(
        default_factory=list, description="Points whose speed is limited besides G1'."
    )
    patient_changes_struts: bool = Field(
        False,
        description=(
            "The patient may change struts at home: the sheet tells the patient how. By "
            "default (false) the clinic changes them at a visit and the sheet says when."
        ),
    )
    trajectory: Literal["equal_strut_increments", "straight_line"] = Field(
        "equal_strut_increments",
        description=(
            "equal_strut_increments: every strut changes by the same amount at each adjustment "
            "(the paper, eqs 56-58). straight_line: the distal fragment end moves along the "
            "straight segment to the proximal fragment end at constant speed while the "
            "fragment's rotation is interpolated uniformly (slerp); strut lengths by inverse "
            "kinematics at every step."
        ),
    )


_Readings = Annotated[
    list[Annotated[float, Field(ge=-100, le=400, allow_inf_nan=False)]],
    Field(min_length=6, max_length=6),
]
_SizeName = Annotated[str, StringConstraints(min_length=1, max_length=32)]


class FrameStateIn(InputModel):
    """The frame as it stands: each strut's size and its scale reading, struts 1-6."""

    strut_sizes: Annotated[list[_SizeName], Field(min_length=6, max_length=6)] = Field(
        ..., description="The size of struts 1-6, as the catalogue names them."
    )
    strut_readings_mm: _Readings = Field(
        ...,
        description=(
            "The readings of struts 1-6 on their scales, mm: on a mark of the size's "
            "graduation, or between its marks to 0.1 mm (warned, and the plan starts from the "
            "reading as given)."
        ),
    )


class UncertaintyIn(InputModel):
    """Standard deviations of the measurement errors, per measurement."""

    sd: dict[
        Annotated[str, StringConstraints(min_length=1, max_length=32)],
        Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)],
    ] = Field(
        default_factory=dict,
        max_length=20,
        description=(
            "Standard deviation per measurement name (as in measurements, with its unit, e.g. "
            '{"delta_Ax_deg": 5, "c_L_mm": 2}); the others keep their defaults (1 deg for '
            "angles, 3 deg for delta_Ax, 1 mm for lengths and offsets)."
        ),
    )


class PlanRequest(InputModel):
    """A request for a correction plan: the patient, the frame, how it is mounted, the
    measurements, and how the correction is delivered."""

    patient_ref: PatientRef = Field(
        ...,
        description="The hospital's reference of the patient (e.g. an MRN), opaque, 1-128 chars.",
        examples=["MRN-0042"],
    )
    frame: Frame = Field(..., description=_FRAME_DOC)
    mounting_case: MountingCase = Field(..., description=_CASE_DOC)
    deformity: Deformity | None = Field(
        None,
        description=(
            "The deformity in clinical terms (side, bone, where A1 points, angulations, "
            "rotation, translations), in place of the six deformity measurements beta_AP_deg, "
            "beta_L_deg, delta_Ax_deg, e_x_mm, e_y_mm, e_z_mm (docs/conventions.md); giving "
            "both forms is refused."
        ),
    )
    frame_offsets: FrameOffsets | None = Field(
        None,
        description=(
            "Where the proximal ring sits on the proximal fragment as the four frame offsets "
            "(the ring centre relative to the proximal fragment's end at the osteotomy on the "
            "AP view, on the lateral view, along the bone, and the ring's rotary offset from "
            "deformity.a1_direction), in place of b_mm, q_x_mm and q_y_mm (b_L_mm in case 3) "
            "in measurements; needs the deformity in clinical terms, whose side and A1 "
            "direction give the directions (docs/conventions.md); giving both forms is refused."
        ),
    )
    measurements: Measurements = Field(..., description=_MEASUREMENTS_DOC)
    correction: Correction = Field(..., description="How the correction is delivered.")
    clinic: Clinic | None = Field(
        None, description="The clinic block of the patient's sheet (name, phone, surgeon)."
    )
    frame_state: FrameStateIn | None = Field(
        None,
        description=(
            "The struts as mounted, read off their scales after surgery. The mounting pose is "
            "then the direct kinematics of these readings (the assembly mode nearest to the "
            "pose the radiographs give), step 0 of the plan is these readings, and the plan "
            "reports how far the radiographs' pose is from it (mounting_consistency): above "
            "5 mm or 3 deg refused unless overrides holds measurement_mismatch."
        ),
    )
    uncertainty: UncertaintyIn | None = Field(
        None,
        description=(
            "The measurement errors the plan's uncertainty assumes, where they differ from "
            "the defaults (docs/uncertainty.md)."
        ),
    )
    # the radiograph landmarks the measurements came from (service.radiographs, checked there)
    radiograph_landmarks_id: str | None = Field(
        None,
        min_length=1,
        max_length=64,
        pattern=r"^[!-~]+$",
        description=(
            "The landmark set the deformity and measurements were taken from "
            "(POST /v1/radiographs/landmarks): the patient's, visible to the caller; recorded "
            "with the plan, so that a revision reopens the landmarks (docs/radiographs.md)."
        ),
    )

    @field_validator("measurements")
    @classmethod
    def _case_fields(cls, value: Measurements, info: ValidationInfo) -> Measurements:
        return check_case_fields(value, info)

    @model_validator(mode="after")
    def _offsets_need_the_anatomy(self) -> Self:
        if self.deformity is None:
            raise_field_errors(
                "PlanRequest",
                [
                    (
                        ("correction", "structures_at_risk", k, "position"),
                        "needs_deformity",
                        "a position in anatomical words needs the deformity in clinical terms "
                        "(its side and a1_direction say where medial and anterior lie); give "
                        "position_mm in the distal fragment frame instead",
                        {},
                    )
                    for k, s in enumerate(self.correction.structures_at_risk)
                    if s.position is not None
                ],
            )
        if self.frame_offsets is not None and self.deformity is None:
            raise_field_errors(
                "PlanRequest",
                [
                    (
                        ("frame_offsets",),
                        "needs_deformity",
                        "the frame offsets are in the patient's words: give the deformity in "
                        "clinical terms (its side and a1_direction say where medial and "
                        "anterior lie), or give b_mm, q_x_mm and q_y_mm in measurements instead",
                        {},
                    )
                ],
            )
        return self


class PlanWarning(OutputModel):
    """Something the clinician should know about a plan that is nevertheless given."""

    code: str = Field(..., description="Machine-readable kind, e.g. 'fracture_opening_mismatch'.")
    message: str = Field(..., description="What it means, in words a surgeon can act on.")
    values: dict[str, FiniteFloat] = Field(
        ..., description="The numbers behind the message (unit in each key)."
    )


class Step(OutputModel):
    """The fixator at one step of the correction (paper Section 3)."""

    step: int = Field(..., ge=0, description="i: step number, 0 = mounting, n = corrected.")
    strut_lengths_mm: SixLengths = Field(
        ..., description="L1..L6: strut lengths at this step (paper eqs 56-58), mm."
    )
    distal_joints_mm: list[Vec3] = Field(
        ...,
        min_length=3,
        max_length=6,
        description=(
            "B1..B3 (or the six distal joints of a 6-6 frame) as [x, y, z] in the proximal ring "
            "frame Gxyz, mm (direct kinematics)."
        ),
    )
    distal_ring_center_mm: Vec3 = Field(
        ..., description="G1 = [g1x, g1y, g1z]: the distal ring centre in Gxyz, mm."
    )
    rotation_deg: Vec3 = Field(
        ...,
        description=(
            "[gamma, eta, alpha]: the distal ring orientation rot[gamma, eta, alpha] (rotations "
            "about x, then y, then z; paper eq 7) recovered by eqs 66-68, deg."
        ),
    )
    distal_fragment_end_mm: Vec3 = Field(
        ...,
        description=(
            "G1': the distal fragment's fracture end in Gxyz, mm (GG1' = GG1 + G1G1'' - c e_w', "
            "paper eqs 69-73)."
        ),
    )
    fracture_opening_mm: Vec3 = Field(
        ...,
        description="KG1' = G1' - K: the gap between the fragment ends, mm; zero at step n.",
    )
    jacobian_condition_number: FiniteFloat = Field(
        ...,
        ge=1,
        description=(
            "2-norm condition number of the 6x6 strut Jacobian at this pose, dimensionless; "
            "large means near a singular configuration."
        ),
    )
    real_assembly_modes: int | None = Field(
        ...,
        ge=1,
        description=(
            "Number of real assembly modes (direct kinematics solutions, mirror images through "
            "the proximal ring plane included) of a 3-3 frame with these strut lengths; null "
            "for a 6-6 frame, where it is not computed."
        ),
    )
    day: int = Field(..., ge=0, description="Treatment day (1 = start_date); 0 for step 0.")
    slot: int = Field(..., ge=0, le=4, description="Adjustment of the day (1..k); 0 for step 0.")
    date: dt.date | None = Field(
        ..., description="ISO 8601 date of the day; null without start_date."
    )
    strut_sizes: Annotated[list[str], Field(min_length=6, max_length=6)] = Field(
        ..., description="Size of struts 1..6 at this step (after any strut change due at it)."
    )
    strut_readings_mm: SixLengths = Field(
        ...,
        description=(
            "Scale readings of struts 1..6 (length minus the size's offset), rounded to the "
            "size's graduation, mm: what the patient sets."
        ),
    )
    strut_reading_changes_mm: SixLengths = Field(
        ...,
        description=(
            "Change of each strut's set length since the previous step, mm (0 at step 0); "
            "positive lengthens."
        ),
    )
    set_strut_lengths_mm: SixLengths = Field(
        ..., description="Joint-to-joint lengths the rounded readings set, mm."
    )
    rounding_error_mm: FiniteFloat = Field(
        ...,
        ge=0,
        description=(
            "How far the distal fragment end lands from its planned position with the rounded "
            "readings (direct kinematics), mm."
        ),
    )
    deviation_from_line_mm: FiniteFloat = Field(
        ...,
        ge=0,
        description=(
            "Distance of the distal fragment end from the straight segment between its start "
            "and target, mm."
        ),
    )
    point_speeds_mm_per_day: list[FiniteFloat] = Field(
        ...,
        description=(
            "Speed of each point of interest (in the order of the plan's points_of_interest) "
            "on this step's day: the distance it travels over that day's adjustments in the "
            "poses the set readings produce, mm/day; 0 at step 0."
        ),
    )
    bone_end_separation_mm: FiniteFloat | None = Field(
        None,
        description=(
            "The gap between the bone ends: the smallest separation of the two fragment end "
            "discs (diameter bone_diameter_mm) in the pose the set readings produce, mm; "
            "negative where they overlap. With the deformity in clinical terms the ends are "
            "as they are (measurements.bone_end_gap_mm at mounting, 0 touching): a lengthening "
            "opens it."
        ),
    )
    strut_clearance_mm: FiniteFloat | None = Field(
        None,
        description=(
            "Smallest distance between the axes of the bodies of two struts that share no "
            "joint (from the catalogue's joint_length_mm of each joint centre), mm."
        ),
    )
    max_joint_angle_deg: FiniteFloat | None = Field(
        None, description="Largest angle between a strut and its ring's normal, deg."
    )
    near_range_end_struts: list[int] | None = Field(
        None,
        description=(
            "Struts (1-6) whose length lies within 5 mm of the end of their size's range "
            "(marked with an asterisk on the prescription)."
        ),
    )
    checkup: bool | None = Field(
        None, description="The last adjustment of a check-up day (checkup_every_days)."
    )


class StrutSizeOut(OutputModel):
    """A strut size of the catalogue the plan used."""

    name: str = Field(..., description="Size name, as printed on the strut.")
    min_length_mm: FiniteFloat = Field(..., description="Shortest joint-to-joint length, mm.")
    max_length_mm: FiniteFloat = Field(..., description="Longest joint-to-joint length, mm.")
    reading_offset_mm: FiniteFloat = Field(..., description="Length minus scale reading, mm.")
    graduation_mm: FiniteFloat = Field(..., gt=0, description="Scale division, mm.")
    colour: str = Field(..., description="Colour code of the size.")


class StrutChangeOut(OutputModel):
    """A strut to be swapped for another size before an adjustment."""

    strut: int = Field(..., ge=1, le=6, description="Strut number 1-6 (paper's L1..L6).")
    step: int = Field(..., ge=1, description="The adjustment before which the swap is made.")
    day: int = Field(..., ge=1, description="Its day.")
    date: dt.date | None = Field(..., description="Its date, or null without start_date.")
    from_size: str = Field(..., description="Size taken out.")
    to_size: str = Field(..., description="Size put in.")
    set_reading_mm: FiniteFloat = Field(
        ..., description="Reading to set the new strut to before swapping it in, mm."
    )
    instruction: str = Field(..., description="The instruction as printed.")


class PointOfInterestOut(OutputModel):
    """A point whose speed the schedule kept within its limit."""

    name: str = Field(..., description="Its name; the first is always the distal fragment end.")
    position_mm: Vec3 = Field(..., description="In the distal fragment frame, mm.")
    position_ring_mm: Vec3 | None = Field(
        None,
        description="In the distal ring frame G1uvw (fixed during the correction), mm.",
    )
    max_rate_mm_per_day: FiniteFloat = Field(..., description="Its limit, mm/day.")
    max_speed_mm_per_day: FiniteFloat = Field(
        ..., description="Its highest speed on any adjustment of this plan, mm/day."
    )
    worst_window_mean_mm_per_day: FiniteFloat | None = Field(
        None,
        description=(
            "Its highest mean speed over the pace rule's run of consecutive days "
            "(schedule.pace_window_days, 3 by default), on the printed readings, mm/day."
        ),
    )
    mean_speed_mm_per_day: FiniteFloat | None = Field(
        None, description="Its whole travel divided by the correction's days, mm/day."
    )


class VisitOut(OutputModel):
    """A day the patient comes to the clinic."""

    day: int = Field(..., ge=0, description="The course's day.")
    date: dt.date | None = Field(None, description="Its date, when the plan has dates.")
    reasons: list[Literal["checkup", "strut_change", "end_of_correction"]] = Field(
        ..., description="Why: a check-up, a strut change, the end of the correction."
    )


class ScheduleSummary(OutputModel):
    """The calendar of the correction."""

    adjustments: int = Field(..., ge=1, description="n, the number of adjustments.")
    days: int = Field(..., ge=1, description="Number of treatment days.")
    first_day: int = Field(..., ge=1, description="Day number of the first adjustment.")
    last_day: int = Field(..., ge=1, description="Day number of the last adjustment.")
    adjustments_per_day: int = Field(..., ge=1, le=4, description="k.")
    exact_days: int | None = Field(
        None,
        ge=1,
        description=(
            "The fewest days of the exact (unrounded) path within every rate limit, where the "
            "service chose the days (steps and days not given)."
        ),
    )
    days_added_by_rounding: int | None = Field(
        None,
        ge=0,
        description=(
            "Days the printed readings (whole graduations) added to exact_days to keep the "
            "pace rule: usually 0 or 1."
        ),
    )
    pace_window_days: int | None = Field(
        None, ge=1, description="The pace rule's run of consecutive days whose mean is bounded."
    )
    start_date: dt.date | None = Field(..., description="Date of the first adjustment day.")
    end_date: dt.date | None = Field(..., description="Date of the last adjustment day.")
    trajectory: str = Field(..., description="The trajectory model used.")
    strut_catalogue: str = Field(..., description="Name of the strut catalogue used.")
    strut_catalogue_illustrative: bool | None = Field(
        None,
        description=(
            "The catalogue is the illustrative one shipped with the service (no hospital's "
            "GSFIXATOR_STRUT_CATALOGUE): every page of the prescription says it is not for "
            "clinical use."
        ),
    )
    max_rounding_error_mm: FiniteFloat = Field(
        ..., ge=0, description="Largest rounding_error_mm of any step, mm."
    )
    max_deviation_from_line_mm: FiniteFloat = Field(
        ..., ge=0, description="Largest deviation_from_line_mm of any step, mm."
    )
    latency_days: int | None = Field(None, description="Days between surgery and day 1.")
    surgery_date: dt.date | None = Field(
        None, description="start_date minus latency_days, when both are known."
    )
    checkup_every_days: int | None = Field(None, description="Check-up interval, days.")
    clinic_weekdays: list[Weekday] | None = Field(
        None, description="The weekdays the clinic sees patients, that the visits fall on."
    )
    visits: list[VisitOut] | None = Field(
        None,
        description=(
            "The days the patient comes to the clinic, in order: check-ups, strut changes "
            "(made by the clinic unless correction.patient_changes_struts) and the "
            "end-of-correction visit (the first clinic day on or after the last adjustment)."
        ),
    )
    strut_colours: list[str] | None = Field(
        None, description="Colour of the clip of each strut number 1-6, in words."
    )
    strut_diameter_mm: FiniteFloat | None = Field(
        None, description="Strut body diameter the clearance is judged against, mm."
    )
    max_joint_angle_deg: FiniteFloat | None = Field(
        None, description="The joints' largest angle the path is judged against, deg."
    )


class PaperMeasurements(OutputModel):
    """The six deformity measurements in the paper's symbols (Gxyz; docs/conventions.md)."""

    beta_AP_deg: FiniteFloat = Field(..., description="beta_AP (paper eqs 1-5), deg.")
    beta_L_deg: FiniteFloat = Field(..., description="beta_L (paper eqs 1-5), deg.")
    delta_Ax_deg: FiniteFloat = Field(..., description="delta_Ax (paper eqs 8-9), deg.")
    e_x_mm: FiniteFloat | None = Field(..., description="e_x, fracture opening (eq 13), mm.")
    e_y_mm: FiniteFloat | None = Field(..., description="e_y, mm.")
    e_z_mm: FiniteFloat | None = Field(..., description="e_z, mm.")


class PaperMountingOut(OutputModel):
    """Where the frame offsets put the proximal ring, in the paper's symbols (Gxyz)."""

    b_mm: FiniteFloat = Field(
        ..., description="b, proximal fragment length from the ring plane to K (eq 12), mm."
    )
    q_x_mm: FiniteFloat = Field(
        ..., description="q_x, proximal fragment centre G' from the ring centre G along x, mm."
    )
    q_y_mm: FiniteFloat = Field(..., description="q_y, the same along y, mm.")
    a1_angle_deg: FiniteFloat = Field(
        ...,
        description=(
            "Where A1 points with the rotary offset applied: from anterior, positive towards "
            "lateral, deg (the deformity and the structures at risk are read with it)."
        ),
    )


class PercentilesOut(OutputModel):
    """Median and 95th percentile."""

    p50: FiniteFloat = Field(..., description="Median.")
    p95: FiniteFloat = Field(..., description="95th percentile.")


class UncertaintyOut(OutputModel):
    """How sure the correction is, given the measurements' errors (seeded Monte Carlo)."""

    trials: int = Field(..., ge=1, description="Monte Carlo trials drawn.")
    residual_mm: PercentilesOut = Field(
        ..., description="Distance between the fragment ends after the correction, mm."
    )
    residual_deg: PercentilesOut = Field(
        ...,
        description="Angle between where the distal fragment ends up and where it should, deg.",
    )
    sd: dict[str, FiniteFloat] = Field(..., description="Standard deviation per measurement.")
    share_mm: dict[str, FiniteFloat] = Field(
        ..., description="Each measurement's share of the residual_mm variance (sums to 1)."
    )
    share_deg: dict[str, FiniteFloat] = Field(
        ..., description="Each measurement's share of the residual_deg variance."
    )
    largest_mm: list[str] = Field(..., description="The three largest shares of residual_mm.")
    largest_deg: list[str] = Field(..., description="The three largest shares of residual_deg.")
    failed_trials: int = Field(..., ge=0, description="Trials left out (no pose found).")


class MountingConsistencyOut(OutputModel):
    """How the strut readings at mounting and the radiographs agree."""

    distance_mm: FiniteFloat = Field(
        ...,
        description=(
            "Distance between the distal fragment end in the pose the readings hold and in the "
            "pose the radiographs give, mm."
        ),
    )
    angle_deg: FiniteFloat = Field(
        ..., description="Angle between the two distal ring orientations, deg."
    )
    implied_measurements: PaperMeasurements = Field(
        ..., description="The six deformity measurements the readings imply (paper's symbols)."
    )
    implied_deformity: dict[str, FiniteFloat] | None = Field(
        None,
        description=(
            "The deformity the readings imply in clinical terms (signed: varus, procurvatum, "
            "internal rotation, medial, anterior, short positive), when the request gave one."
        ),
    )


class PatientOut(OutputModel):
    """The limb, as the clinical deformity named it."""

    side: str = Field(..., description="left or right.")
    bone: str = Field(..., description="tibia, femur, humerus, radius, ulna or other.")


class CheckupDay(OutputModel):
    """The day (and date) of a check-up."""

    day: int = Field(..., ge=0, description="The course's day of the check-up.")
    date: dt.date | None = Field(None, description="Its date, when the plan has dates.")


class PlanContent(OutputModel):
    """What the planning computes: the plan without its storage facts (id, time, lineage)."""

    patient_ref: PatientRef = Field(..., description="The hospital's reference of the patient.")
    request: PlanRequest = Field(..., description="The request as received (the fields it gave).")
    proximal_fragment_length_mm: FiniteFloat = Field(
        ...,
        gt=0,
        description=(
            "b: proximal fragment length (paper eq 12; in case 3 taken from b_L as eq 10 takes "
            "c from c_L, along the proximal fragment's axis), mm."
        ),
    )
    distal_fragment_length_mm: FiniteFloat = Field(
        ..., gt=0, description="c: distal fragment length (paper eq 10), mm."
    )
    initial_strut_lengths_mm: SixLengths = Field(
        ..., description="L1..L6 at mounting (paper eq 29), mm."
    )
    final_strut_lengths_mm: SixLengths = Field(
        ..., description="L1s..L6s at the corrected configuration (paper eq 29), mm."
    )
    warnings: list[PlanWarning] = Field(..., description="What the clinician should check.")
    schedule: ScheduleSummary = Field(..., description="The calendar of the correction.")
    strut_sizes: list[StrutSizeOut] = Field(
        ..., description="The strut sizes the plan uses (from its catalogue)."
    )
    strut_changes: list[StrutChangeOut] = Field(
        ..., description="Strut swaps the correction needs, in order."
    )
    points_of_interest: list[PointOfInterestOut] = Field(
        ...,
        description=(
            "The distal fragment end, eight points on its cortex at the fracture level, then "
            "each structure at risk."
        ),
    )
    steps: list[Step] = Field(..., min_length=2, description="Steps 0..n of the correction.")
    paper_measurements: PaperMeasurements | None = Field(
        None,
        description=(
            "The six deformity measurements the plan used, in the paper's symbols: as given, "
            "or as the clinical deformity became."
        ),
    )
    catalogue_frame: Frame | None = Field(
        None,
        description=(
            "The frame the request's catalogue rings and holes became, as it was planned: the "
            "ring triangles' sides (3-3) or the joints (6-6), mm; absent when the request gave "
            "those itself."
        ),
    )
    paper_mounting: PaperMountingOut | None = Field(
        None,
        description=(
            "The b, q_x and q_y (and A1's angle) the request's frame_offsets became; absent "
            "when the request gave b_mm, q_x_mm and q_y_mm."
        ),
    )
    patient: PatientOut | None = Field(
        None, description="Side and bone, when the request described the deformity clinically."
    )
    overrides: list[str] | None = Field(
        None, description="The checks the surgeon overrode (correction.overrides)."
    )
    bone_diameter_mm: FiniteFloat | None = Field(
        None, description="Bone diameter at the fracture used for the cortex and bone ends, mm."
    )
    uncertainty: UncertaintyOut | None = Field(
        None, description="How sure the correction is (correction.uncertainty_trials > 0)."
    )
    mounting_consistency: MountingConsistencyOut | None = Field(
        None, description="Readings at mounting against the radiographs (with frame_state)."
    )
    step_0_from_readings: bool | None = Field(
        None,
        description=(
            "Step 0 is the frame as read after surgery (frame_state); false: computed from the "
            "radiographs, to be checked against the struts before day 1 (the plan is "
            "provisional until they are read)."
        ),
    )
    start_checkup: CheckupDay | None = Field(
        None,
        description=(
            "A revision from a check-up: the check-up whose readings are its step 0 (its day "
            "and date)."
        ),
    )


class _Lineage(OutputModel):
    parent_id: str | None = Field(
        ..., description="The plan this one revises, or null for a first plan."
    )
    revision: int = Field(..., ge=1, description="1 for a first plan, parent's revision + 1.")
    software_version: str = Field(..., description="Version of gsfixator that computed it.")


class _Identity(OutputModel):
    id: str = Field(..., description="The plan's id (UUID4).")
    created_at: datetime = Field(..., description="When the plan was computed (UTC).")


# Pydantic lays out inherited fields from the last base of the MRO to the first, so these
# orders put id, created_at, parent_id, revision, software_version before the content.
class PlanDraft(PlanContent, _Lineage):
    """A plan not stored (``gsfixator plan``): a plan without ``id`` and ``created_at``."""


class Plan(PlanDraft, _Identity):
    """A stored plan, as ``POST /v1/plans`` returns it and ``GET /v1/plans/{id}`` gives it back."""


class PlanSummary(_Lineage, _Identity):
    """A plan in a listing (the steps are fetched with ``GET /v1/plans/{id}``)."""

    patient_ref: str = Field(..., description="The hospital's reference of the patient.")


class PlanPage(OutputModel):
    """One page of a patient's plans, newest first."""

    items: list[PlanSummary] = Field(..., description="The plans of this page, newest first.")
    next_cursor: str | None = Field(
        ...,
        description="Pass as ?cursor= to get the next page; null on the last page.",
    )
