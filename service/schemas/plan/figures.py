"""A plan's figures beyond its steps: the schedule's summary, the paper's measurements and
mounting, the uncertainty percentiles, the consistency of the readings at mounting, the
patient and the check-up day."""

from __future__ import annotations

import datetime as dt

from pydantic import (
    Field,
)

from service.schemas.base import (
    FiniteFloat,
    OutputModel,
)
from service.schemas.plan.steps import VisitOut
from service.settings import Weekday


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
