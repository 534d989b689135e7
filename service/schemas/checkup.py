"""A check-up: the strut readings found on the patient's frame, and what they show."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Final, Literal, Self

from pydantic import BeforeValidator, ConfigDict, Field, StringConstraints, model_validator
from pydantic.config import JsonDict

from service.schemas.base import FiniteFloat, InputModel, OutputModel, Vec3, integral_as_int
from service.schemas.deformity import Deformity

__all__ = ["CheckupOut", "CheckupPage", "CheckupRequest", "ResidualDeformity", "StrutFindingOut"]

_Reading = Annotated[float, Field(ge=-100, le=400, allow_inf_nan=False)]
_SizeName = Annotated[str, StringConstraints(min_length=1, max_length=32)]
_Tilt = Annotated[float, Field(gt=-90, lt=90, allow_inf_nan=False)]
_Turn = Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)]
_Offset = Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)]


class CheckupMeasurements(InputModel):
    """New radiographic measurements of the deformity left, in the paper's symbols."""

    beta_AP_deg: _Tilt = Field(0.0, description="beta_AP left, deg.")
    beta_L_deg: _Tilt = Field(0.0, description="beta_L left, deg.")
    delta_Ax_deg: _Turn = Field(0.0, description="delta_Ax left, deg.")
    e_x_mm: _Offset = Field(0.0, description="e_x left, mm.")
    e_y_mm: _Offset = Field(0.0, description="e_y left, mm.")
    e_z_mm: _Offset = Field(0.0, description="e_z left, mm.")


#: The day or the date of a check-up, one of them, as the schema says it: exactly one of the two
#: is given and not null (:meth:`CheckupRequest._one_when` says the same to the service).
_DAY_OR_DATE: Final[JsonDict] = {
    "oneOf": [
        {"required": [name], "properties": {name: {"not": {"type": "null"}}}}
        for name in ("day", "date")
    ]
}


class CheckupRequest(InputModel):
    """What the nurse found at a check-up: the day (or date) and the six strut readings."""

    model_config = ConfigDict(json_schema_extra=_DAY_OR_DATE)

    day: Annotated[int, Field(ge=0, le=100_000), BeforeValidator(integral_as_int)] | None = Field(
        None, description="The plan's day of the check-up (or give date)."
    )
    date: dt.date | None = Field(
        None, strict=False, description="The date of the check-up (plans with dates)."
    )
    strut_readings_mm: Annotated[list[_Reading], Field(min_length=6, max_length=6)] = Field(
        ..., description="The readings of struts 1-6 as found on their scales, mm."
    )
    strut_sizes: Annotated[list[_SizeName], Field(min_length=6, max_length=6)] | None = Field(
        None,
        description="The sizes of struts 1-6 where struts were changed; default the plan's.",
    )
    read: Literal["after_adjustment", "before_adjustment"] = Field(
        "after_adjustment",
        description=(
            "When on its day the struts were read: after_adjustment (the default: the day's "
            "adjustments done, so the readings are compared with the day's row of the sheet, "
            "as the patient's sheet prints it) or before_adjustment (before the day's first "
            "adjustment: compared with the row of the day before)."
        ),
    )
    measurements: CheckupMeasurements | None = Field(
        None, description="New radiographic measurements of the deformity left."
    )
    deformity: Deformity | None = Field(
        None, description="The deformity left, in clinical terms (instead of measurements)."
    )

    @model_validator(mode="after")
    def _one_when(self) -> Self:
        if (self.day is None) == (self.date is None):
            raise ValueError("give the day or the date of the check-up, one of them")
        if self.measurements is not None and self.deformity is not None:
            raise ValueError("give the deformity left as measurements or in clinical terms")
        return self


Cause = Literal["not_turned", "turned_wrong_way", "turned_twice", "exchanged"]


class StrutFindingOut(OutputModel):
    """One strut at the check-up."""

    strut: int = Field(..., ge=1, le=6, description="Strut number 1-6.")
    prescribed_mm: FiniteFloat = Field(..., description="The reading the plan prescribes, mm.")
    found_mm: FiniteFloat = Field(..., description="The reading found, mm.")
    difference_mm: FiniteFloat = Field(..., description="found - prescribed, mm.")
    off_plan: bool = Field(..., description="Half a graduation or more off.")
    cause: Cause | None = Field(
        ...,
        description=(
            "The slip that explains the reading: not_turned (still the reading prescribed "
            "missed_adjustments adjustments before), turned_wrong_way (moved by the planned "
            "change with the opposite sign), turned_twice, exchanged (two struts show each "
            "other's readings); null if none fits."
        ),
    )
    exchanged_with: int | None = Field(..., description="With exchanged, the other strut.")
    missed_adjustments: int | None = Field(
        None, ge=1, description="With not_turned, how many adjustments it looks not turned for."
    )


class ResidualDeformity(OutputModel):
    """The deformity the new radiographs show."""

    paper: dict[str, FiniteFloat] = Field(..., description="In the paper's symbols.")
    clinical: dict[str, FiniteFloat] | None = Field(
        ...,
        description=(
            "In clinical terms (signed: varus, procurvatum, internal rotation, medial, anterior "
            "and short positive), when the plan knows the side and where A1 points."
        ),
    )


class CheckupOut(OutputModel):
    """A stored check-up and what it shows."""

    id: str = Field(..., description="The check-up's id (UUID4).")
    plan_id: str = Field(..., description="The plan checked.")
    created_at: dt.datetime = Field(..., description="When it was recorded (UTC).")
    day: int = Field(..., ge=0, description="The plan's day of the check-up.")
    date: dt.date | None = Field(..., description="Its date, when the plan has dates.")
    step: int = Field(
        ...,
        ge=0,
        description=(
            "The plan's step the readings are compared with: the day's last adjustment read "
            "after it, the day before's last read before the day's adjustments."
        ),
    )
    read: Literal["after_adjustment", "before_adjustment"] = Field(
        "after_adjustment", description="When on its day the struts were read."
    )
    strut_sizes: list[str] = Field(..., description="The sizes of struts 1-6.")
    strut_readings_mm: list[FiniteFloat] = Field(..., description="The readings found, mm.")
    prescribed_readings_mm: list[FiniteFloat] = Field(
        ..., description="The readings the plan prescribes for that day, mm."
    )
    differences_mm: list[FiniteFloat] = Field(..., description="found - prescribed, mm.")
    off_plan_struts: list[int] = Field(
        ..., description="Struts half a graduation or more off the plan."
    )
    struts: list[StrutFindingOut] = Field(..., description="Each strut's finding.")
    likely_causes: list[str] = Field(..., description="The slips that fit, in words.")
    readings_between_graduations: list[int] = Field(
        default_factory=list,
        description=(
            "The struts (1-6) whose reading lies between two marks of its scale (read between "
            "the marks, to 0.1 mm, or measured on the strut): accepted and warned; where the "
            "frame stands is computed from the reading as given."
        ),
    )
    distance_mm: FiniteFloat = Field(
        ...,
        description=(
            "Distance at the distal fragment end between where the readings put the frame "
            "(direct kinematics) and where the plan puts it that day, mm."
        ),
    )
    angle_deg: FiniteFloat = Field(
        ..., description="Angle between the two distal ring orientations, deg."
    )
    distal_ring_center_mm: Vec3 = Field(
        ..., description="The distal ring centre the readings hold, in Gxyz, mm."
    )
    residual_deformity: ResidualDeformity | None = Field(
        ..., description="With new measurements, the deformity left."
    )
    deformity_left: ResidualDeformity | None = Field(
        None,
        description=(
            "The deformity the readings hold (the distal fragment where they put it, against "
            "the plan's radiographs): what a revision from this check-up corrects, and what "
            "its request gives as the deformity."
        ),
    )


class CheckupPage(OutputModel):
    """A plan's check-ups, oldest first."""

    items: list[CheckupOut] = Field(..., description="The check-ups, in the order recorded.")
