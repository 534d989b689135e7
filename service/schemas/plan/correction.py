"""How a correction is to run (:class:`Correction`): its pace, steps or days, start, adjustments
a day and the checks the surgeon overrides; and the structures at risk it must spare (a nerve,
a vessel), each where it lies, by coordinates or by anatomical position, with its own speed
limit."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Final, Literal, Self

from pydantic import (
    BeforeValidator,
    ConfigDict,
    Field,
    StringConstraints,
    model_validator,
)

from service.schemas.base import (
    MAX_LENGTH_MM,
    InputModel,
    InputVec3,
    Integer,
    integral_as_int,
    integral_literal,
    raise_field_errors,
)
from service.settings import STEPS_HARD_LIMIT

#: Highest speed limit accepted, mm/day (an acute correction in one sitting is not scheduled).
MAX_RATE_MM_PER_DAY = 50.0
#: Most structures at risk one plan may name.
MAX_STRUCTURES = 20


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

    # the schema says what _one_word_a_pair refuses: never both words of a pair as numbers
    model_config = ConfigDict(
        json_schema_extra={
            "not": {
                "anyOf": [
                    {
                        "required": [first, other],
                        "properties": {first: {"type": "number"}, other: {"type": "number"}},
                    }
                    for first, other in ANATOMICAL_PAIRS
                ]
            }
        }
    )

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

    # the schema says what _one_position refuses: not both positions, not neither
    model_config = ConfigDict(
        json_schema_extra={
            "not": {
                "anyOf": [
                    {
                        "required": ["position_mm", "position"],
                        "properties": {
                            "position_mm": {"type": "array"},
                            "position": {"type": "object"},
                        },
                    },
                    {"properties": {"position_mm": {"type": "null"}, "position": {"type": "null"}}},
                ]
            }
        }
    )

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
