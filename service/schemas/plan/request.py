"""The plan request (:class:`PlanRequest`): patient, frame, mounting case and measurements,
correction, the frame's readings at mounting, the uncertainty trials asked for."""

from __future__ import annotations

from typing import Annotated, Self

from pydantic import (
    Field,
    StringConstraints,
    ValidationInfo,
    field_validator,
    model_validator,
)

from service.schemas.base import (
    ID_PATTERN,
    MAX_ID_LENGTH,
    MAX_PATIENT_REF_LENGTH,
    PATIENT_REF_PATTERN,
    InputModel,
    raise_field_errors,
)
from service.schemas.clinic import Clinic
from service.schemas.deformity import Deformity
from service.schemas.frame import Frame
from service.schemas.frame_offsets import FrameOffsets
from service.schemas.measurements import Measurements, MountingCase, check_case_fields
from service.schemas.plan.correction import Correction

#: A hospital's patient reference: printable, no surrounding blanks, at most 128 characters.
PatientRef = Annotated[
    str,
    StringConstraints(min_length=1, max_length=MAX_PATIENT_REF_LENGTH, pattern=PATIENT_REF_PATTERN),
]


_FRAME_DOC = "The fixator frame: ring triangles (3-3 frame) or explicit joints (6-6 frame)."
_CASE_DOC = (
    "How the fragments are fixed to the rings (paper Section 2): 1 = both fragments "
    "perpendicular to their rings (2.1); 2 = proximal fragment perpendicular, distal oblique, "
    "rings parallel at mounting (2.2); 3 = both fragments oblique (2.3)."
)
_MEASUREMENTS_DOC = "Radiographic and clinical measurements; which ones depends on mounting_case."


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
        max_length=MAX_ID_LENGTH,
        pattern=ID_PATTERN,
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
