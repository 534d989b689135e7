"""The plan as computed (:class:`PlanContent`), as stored with its identity and lineage
(:class:`Plan`, :class:`PlanDraft`), and as listed (:class:`PlanSummary`, :class:`PlanPage`);
its warnings."""

from __future__ import annotations

from datetime import datetime

from pydantic import (
    Field,
)

from service.schemas.base import (
    FiniteFloat,
    OutputModel,
    SixLengths,
)
from service.schemas.frame import Frame
from service.schemas.plan.figures import (
    CheckupDay,
    MountingConsistencyOut,
    PaperMeasurements,
    PaperMountingOut,
    PatientOut,
    ScheduleSummary,
    UncertaintyOut,
)
from service.schemas.plan.request import PatientRef, PlanRequest
from service.schemas.plan.steps import PointOfInterestOut, Step, StrutChangeOut, StrutSizeOut


class PlanWarning(OutputModel):
    """Something the clinician should know about a plan that is nevertheless given."""

    code: str = Field(..., description="Machine-readable kind, e.g. 'fracture_opening_mismatch'.")
    message: str = Field(..., description="What it means, in words a surgeon can act on.")
    values: dict[str, FiniteFloat] = Field(
        ..., description="The numbers behind the message (unit in each key)."
    )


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
