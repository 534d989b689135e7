"""How a correction is to be scheduled: the inputs of :func:`gsfixator_core.plan_correction`
besides the frame and the measurements.

Points of interest are given in the distal fragment frame: origin at the distal fragment end
``G1'`` (the fracture or osteotomy), axes ``u' v' w'`` of the distal bone frame, ``w'`` along
the fragment axis towards the distal ring (Section 2.2).
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.planning.struts import StrutCatalogue
from gsfixator_core.planning.trajectory import Trajectory
from gsfixator_core.uncertainty import DEFAULT_TRIALS, MAX_TRIALS, MEASUREMENT_SD

__all__ = [
    "OVERRIDES",
    "READING_RESOLUTION_MM",
    "CorrectionOptions",
    "PaceRule",
    "FrameState",
    "PointOfInterest",
    "RevisionStart",
    "initial_strut_sizes",
    "off_graduation_struts",
    "validate_options",
]


#: How finely a strut's scale is read: between its marks, or measured on the strut, mm.
READING_RESOLUTION_MM = 0.1

#: The checks a surgeon may override, by name.
OVERRIDES = frozenset({"rate_limit", "bone_contact", "measurement_mismatch"})


@dataclass(frozen=True)
class PointOfInterest:
    """A point whose speed is limited, in the distal fragment frame (module docstring).

    Attributes
    ----------
    name : str
        As the prescription names it (``"peroneal nerve"``).
    position_mm : tuple of 3 float
        In the distal fragment frame, mm.
    max_rate_mm_per_day : float or None
        Its own limit, mm/day; ``None`` takes the plan's ``max_rate_mm_per_day``.
    """

    name: str
    position_mm: tuple[float, float, float]
    max_rate_mm_per_day: float | None = None


@dataclass(frozen=True)
class PaceRule:
    """How closely the printed readings must keep the asked rate (docs/pace.md).

    The number of days comes from the exact (unrounded) path; the readings printed are the
    nearest graduation to each strut's planned length, which moves the bone by whole
    graduations, so a day's travel on them scatters about the planned one. What the
    regenerate feels is the mean rate over a few days, so the rule bounds a single day, a run
    of ``window_days`` days and the whole correction, each as a multiple of the point's limit.

    Attributes
    ----------
    day_factor : float
        No single day of a point above this times its limit.
    window_factor : float
        No ``window_days`` consecutive days of a point above this times its limit on average.
    structure_day_factor, structure_window_factor : float
        The same for a structure at risk with its own limit (a nerve tolerates less).
    window_days : int
        Length of the run of days whose mean is bounded, days.
    added_days_fraction : float
        The printed readings may add days one at a time up to ``1 + floor(this * exact
        days)``; beyond that the plan is refused (or, with the ``rate_limit`` override,
        planned in the exact days). Most plans need none or one; a correction dominated by
        axial rotation on coarse scales, whose whole graduations twist the ring unevenly,
        can need a quarter more.
    consolidation_factor : float
        A lengthening whose mean rate at the regenerate is below this times its limit is
        warned ``premature_consolidation_risk``.
    """

    day_factor: float = 1.5
    window_factor: float = 1.1
    structure_day_factor: float = 1.25
    structure_window_factor: float = 1.0
    window_days: int = 3
    added_days_fraction: float = 0.35
    consolidation_factor: float = 0.75

    def most_added_days(self, exact_days: int) -> int:
        """The most days the printed readings may add to ``exact_days``."""
        return 1 + math.floor(self.added_days_fraction * exact_days + 1e-9)


@dataclass(frozen=True)
class RevisionStart:
    """Where a revision starts: its parent's last strut settings and calendar, or the
    readings found at a check-up and its day.

    Attributes
    ----------
    lengths_mm : tuple of 6 float
        The lengths the start's readings set, joint to joint, mm.
    strut_sizes : tuple of 6 str
        The start's strut sizes (names in the catalogue).
    last_day : int
        The start's day: the parent's last adjustment day, or the check-up's day.
    last_date : date or None
        The date of that day.
    described_as : str
        The start in words, for refusals and warnings ("the parent plan's last strut
        settings", "the readings of the check-up of day 12").
    fracture_opening_mm : tuple of 3 float, or None
        The opening ``KG1'`` (eq 11) the start's readings hold in ``Gxyz`` (a check-up's:
        the bone ends as they stand then), mm; ``None``: the parent's last step's.
    """

    lengths_mm: tuple[float, ...]
    strut_sizes: tuple[str, ...]
    last_day: int
    last_date: dt.date | None
    described_as: str = "the parent plan's last strut settings"
    fracture_opening_mm: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class FrameState:
    """The frame as it stands after surgery: what each strut's scale shows.

    Attributes
    ----------
    strut_sizes : tuple of 6 str
        The size of struts 1-6 (names in the plan's catalogue).
    strut_readings_mm : tuple of 6 float
        The readings on their scales, mm: on a mark of the size's graduation, or between its
        marks to ``READING_RESOLUTION_MM`` (warned, not refused). The lengths they set
        (``catalogue.length_of_reading_mm``, as given) are step 0 of the plan
        (:mod:`gsfixator_core.planning.frame_state`).
    """

    strut_sizes: tuple[str, ...]
    strut_readings_mm: tuple[float, ...]


@dataclass(frozen=True)
class CorrectionOptions:
    """How the correction is scheduled.

    Errors about an option name it as spelt here (``steps``, ``start_date``,
    ``structures_at_risk.0.max_rate_mm_per_day``); one about the revision's start names
    ``revision_start``.

    Attributes
    ----------
    steps : int or None
        The paper's n, adjustments; ``None`` chooses the fewest days within the rate limits.
        With ``steps`` given, a schedule whose printed readings break the pace rule
        (``pace``) is refused, unless ``overrides`` holds ``"rate_limit"``.
    days : int or None
        The correction over this many days (``days * adjustments_per_day`` adjustments);
        not with ``steps``. Too few days for the pace rule is refused with the fewest that
        hold it, unless ``overrides`` holds ``"rate_limit"``.
    overrides : frozenset of str
        The checks the surgeon overrides by name (:data:`OVERRIDES`): ``"rate_limit"`` (an
        acute or fast correction), ``"bone_contact"`` (bone ends running into each other on
        the way), ``"measurement_mismatch"`` (measurements that disagree). Each override
        that changed the outcome is recorded as a warning of the plan.
    max_rate_mm_per_day : float
        Default limit for the distal fragment end and the structures at risk, mm/day.
    adjustments_per_day : int
        1 to 4.
    trajectory : {"equal_strut_increments", "straight_line"}
        See :mod:`gsfixator_core.planning.trajectory`.
    structures_at_risk : tuple of PointOfInterest
    start_date : date or None
        The date of day 1.
    catalogue : StrutCatalogue or None
        Strut sizes; ``None`` skips sizes and readings.
    revision_of : RevisionStart or None
        The plan continues another from its last settings.
    max_steps : int
        Longest schedule allowed, adjustments.
    count_assembly_modes : bool
        Count the real assembly modes at every step (3-3 frames; about three times the cost
        of the motion itself). ``False`` leaves ``None`` for every step.
    frame_state : FrameState or None
        The strut sizes and readings as mounted: the plan starts from them, and the
        radiographs are checked against them (needs ``catalogue``; not with ``revision_of``).
    uncertainty_trials : int
        Monte Carlo trials of how sure the correction is (:mod:`gsfixator_core.uncertainty`),
        0 to ``MAX_TRIALS``; 0 leaves the plan's ``uncertainty`` ``None``.
    uncertainty_sd : mapping of str to float
        Standard deviation of a measurement's error by its name in :class:`Measurements`
        (``"delta_Ax_deg": 5.0``), mm or deg as the name says, 0 or more; the others keep
        ``uncertainty.MEASUREMENT_SD``.
    pace : PaceRule
        How closely the printed readings keep the rate limits.
    checkup_every_days : int or None
        A check-up every this many days of the correction (:mod:`gsfixator_core.planning.visits`).
    clinic_weekdays : frozenset of int
        The weekdays the clinic sees patients, Monday 0 to Sunday 6 (default Monday to
        Friday): check-ups, strut changes and the end-of-correction visit fall on them.
    cortex_names : tuple of 8 str, or None
        The names the plan, its warnings and its refusals give the cortex points at
        ``45 k`` deg from ``u'`` (``k`` = 0..7), e.g. "the anteromedial cortex" where the
        limb's side and A1's direction are known
        (:func:`gsfixator_core.inputs.anatomy.cortex_direction`); ``None`` names them by angle.
    """

    steps: int | None = None
    overrides: frozenset[str] = frozenset()
    max_rate_mm_per_day: float = 1.0
    adjustments_per_day: int = 1
    trajectory: Trajectory = "equal_strut_increments"
    structures_at_risk: tuple[PointOfInterest, ...] = ()
    start_date: dt.date | None = None
    catalogue: StrutCatalogue | None = None
    revision_of: RevisionStart | None = None
    max_steps: int = 1000
    count_assembly_modes: bool = True
    frame_state: FrameState | None = None
    uncertainty_trials: int = DEFAULT_TRIALS
    uncertainty_sd: Mapping[str, float] = field(default_factory=dict)
    days: int | None = None
    pace: PaceRule = PaceRule()
    checkup_every_days: int | None = None
    clinic_weekdays: frozenset[int] = frozenset(range(5))
    cortex_names: tuple[str, ...] | None = None


def initial_strut_sizes(options: CorrectionOptions) -> tuple[str, ...] | None:
    """The sizes the struts start on: the frame state's, a revision's parent's, or ``None``
    (the plan chooses them)."""
    if options.frame_state is not None:
        return options.frame_state.strut_sizes
    if options.revision_of is not None:
        return options.revision_of.strut_sizes
    return None


def _whole_number(value: object) -> bool:
    """An int (numpy's too), not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def validate_options(options: CorrectionOptions) -> None:
    """Refuse options no schedule can have.

    Raises
    ------
    InvalidInputError
        Naming the option: adjustments per day not 1-4, a rate limit that is not positive
        and finite, or ``steps`` outside ``1..max_steps``.
    """
    if options.adjustments_per_day not in (1, 2, 3, 4):
        raise InvalidInputError(
            "adjustments_per_day must be 1, 2, 3 or 4", field="adjustments_per_day"
        )
    if not (np.isfinite(options.max_rate_mm_per_day) and options.max_rate_mm_per_day > 0):
        raise InvalidInputError("max_rate_mm_per_day must be positive", field="max_rate_mm_per_day")
    for k, p in enumerate(options.structures_at_risk):
        if p.max_rate_mm_per_day is not None and not (
            np.isfinite(p.max_rate_mm_per_day) and p.max_rate_mm_per_day > 0
        ):
            raise InvalidInputError(
                "a structure's max_rate_mm_per_day must be positive",
                field=f"structures_at_risk.{k}.max_rate_mm_per_day",
            )
    unknown = sorted(options.overrides - OVERRIDES)
    if unknown:
        raise InvalidInputError(
            f"no check called {unknown[0]!r} can be overridden; the overrides are "
            + ", ".join(sorted(OVERRIDES)),
            field="overrides",
        )
    if options.steps is not None and not (1 <= options.steps <= options.max_steps):
        raise InvalidInputError(f"steps must be between 1 and {options.max_steps}", field="steps")
    if options.days is not None:
        if options.steps is not None:
            raise InvalidInputError(
                "give either the number of adjustments (steps) or the number of days, not both",
                field="days",
            )
        most = options.max_steps // options.adjustments_per_day
        if not _whole_number(options.days) or not 1 <= options.days <= most:
            raise InvalidInputError(
                f"days must be a whole number from 1 to {most} ({options.max_steps} "
                f"adjustments at {options.adjustments_per_day} a day)",
                field="days",
            )
    _validate_pace(options.pace)
    trials = options.uncertainty_trials
    if not _whole_number(trials) or not 0 <= trials <= MAX_TRIALS:
        raise InvalidInputError(
            f"uncertainty_trials must be a whole number from 0 to {MAX_TRIALS}",
            field="uncertainty_trials",
        )
    for name, sd in options.uncertainty_sd.items():
        if name not in MEASUREMENT_SD:
            raise InvalidInputError(
                f"no measurement called {name!r} has an error to give; the measurements are "
                + ", ".join(sorted(MEASUREMENT_SD)),
                field=f"uncertainty_sd.{name}",
            )
        if not (np.isfinite(sd) and sd >= 0):
            raise InvalidInputError(
                "a standard deviation must be finite and 0 or more",
                field=f"uncertainty_sd.{name}",
                values={name: float(sd)},
            )
    if options.frame_state is not None:
        _validate_frame_state(options.frame_state, options)


def _validate_frame_state(state: FrameState, options: CorrectionOptions) -> None:
    """Refuse readings no strut of the catalogue can show."""
    catalogue = options.catalogue
    if catalogue is None:
        raise InvalidInputError(
            "strut readings need the strut catalogue their sizes belong to",
            field="frame_state",
        )
    if options.revision_of is not None:
        raise InvalidInputError(
            "a plan starts either from the frame's readings or from its parent's last "
            "settings, not both",
            field="frame_state",
        )
    if len(state.strut_sizes) != 6 or len(state.strut_readings_mm) != 6:
        raise InvalidInputError(
            "six strut sizes and six readings are needed, one for each strut",
            field="frame_state",
        )
    for k, (name, reading) in enumerate(
        zip(state.strut_sizes, state.strut_readings_mm, strict=True)
    ):
        try:
            size = catalogue.sizes[catalogue.index_of(name)]
        except InvalidInputError:
            raise InvalidInputError(
                f"strut {k + 1}: no size {name!r} in catalogue {catalogue.name!r}",
                field=f"frame_state.strut_sizes.{k}",
            ) from None
        where = f"frame_state.strut_readings_mm.{k}"
        if not np.isfinite(reading):
            raise InvalidInputError(f"strut {k + 1}: the reading must be finite", field=where)
        marks = reading / size.graduation_mm
        tenths = reading / READING_RESOLUTION_MM
        if abs(marks - round(marks)) > 1e-6 and abs(tenths - round(tenths)) > 1e-6:
            raise InvalidInputError(
                f"strut {k + 1}: a reading of {reading:g} mm is finer than a scale can be "
                f"read ({READING_RESOLUTION_MM:g} mm, between its marks); give it to "
                f"{READING_RESOLUTION_MM:g} mm",
                field=where,
                values={"reading_mm": float(reading), "resolution_mm": READING_RESOLUTION_MM},
            )
        length = reading + size.reading_offset_mm
        if not size.holds(length):
            raise InvalidInputError(
                f"strut {k + 1}: a reading of {reading:g} mm is a length of {length:.1f} mm, "
                f"outside size {name!r} ({size.min_length_mm:g}-{size.max_length_mm:g} mm)",
                field=where,
                values={"reading_mm": float(reading), "length_mm": float(length)},
            )


def _validate_pace(rule: PaceRule) -> None:
    """Refuse a pace rule that could not be met or would not bound anything."""
    for name in (
        "day_factor",
        "window_factor",
        "structure_day_factor",
        "structure_window_factor",
        "added_days_fraction",
        "consolidation_factor",
    ):
        value = getattr(rule, name)
        if not (np.isfinite(value) and value >= (0 if name == "added_days_fraction" else 1e-9)):
            raise InvalidInputError(
                f"the pace rule's {name} must be finite and positive", field=f"pace.{name}"
            )
    for low, high in (
        ("window_factor", "day_factor"),
        ("structure_window_factor", "structure_day_factor"),
    ):
        if getattr(rule, low) < 1.0 or getattr(rule, high) < getattr(rule, low):
            raise InvalidInputError(
                f"the pace rule's {low} must be at least 1 and at most its {high}",
                field=f"pace.{low}",
            )
    if not _whole_number(rule.window_days) or not 1 <= rule.window_days <= 14:
        raise InvalidInputError(
            "the pace rule's window_days must be a whole number from 1 to 14",
            field="pace.window_days",
        )


def off_graduation_struts(state: FrameState, catalogue: StrutCatalogue) -> tuple[int, ...]:
    """The struts (1-6) whose reading lies between the marks of its size's graduation."""
    out = []
    for k, (name, reading) in enumerate(
        zip(state.strut_sizes, state.strut_readings_mm, strict=True)
    ):
        grad = catalogue.sizes[catalogue.index_of(name)].graduation_mm
        marks = reading / grad
        if abs(marks - round(marks)) > 1e-6:
            out.append(k + 1)
    return tuple(out)
