"""A plan's steps and what each names: the strut readings and sizes of a step, the strut
changes, the points of interest and their speeds, the clinic visits."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Literal

from pydantic import (
    Field,
)

from service.schemas.base import (
    FiniteFloat,
    OutputModel,
    SixLengths,
    Vec3,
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
