"""The one pipeline of a correction plan: frame, measurements and options in, the whole
prescription out (:func:`plan_correction`).

The paper stops at n equal steps (Sections 2-3). A prescription also needs: when each adjustment is
made (day, slot, date); which strut size each strut is and when one must be changed; the scale
readings, rounded to the graduation; a number of adjustments such that no point of interest (the
distal fragment end, its cortex, any structure at risk) moves faster than its limit on any day **on
the poses those readings produce** (:mod:`gsfixator_core.planning.pacing`); checks along that path
(bone ends, strut clearance, joint angles, range ends: :mod:`gsfixator_core.planning.path_limits`);
and how many real assembly modes the frame has at each step. Safe is the default: what breaks a
limit is refused unless the surgeon names the override (``CorrectionOptions.overrides``).
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field, replace

import numpy as np

from gsfixator_core.checks.plan_checks import (
    PlanWarning,
    check_conditioning,
    check_reachable,
    condition_warnings,
    measurement_warnings,
)
from gsfixator_core.errors import BoneContactError, InvalidInputError, RateLimitError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.modes import assembly_mode_counts
from gsfixator_core.kinematics.motion import Motion
from gsfixator_core.kinematics.mounting import (
    ASSUMED_BONE_DIAMETER_MM,
    Measurements,
    Mounting,
    mounting_solution,
)
from gsfixator_core.planning.delivery import (
    Delivery,
    PointsOfInterest,
    points_of_interest,
    rounding_errors_mm,
    step_labels,
    step_speeds_mm_per_day,
)
from gsfixator_core.planning.frame_state import MountingConsistency
from gsfixator_core.planning.options import CorrectionOptions, PaceRule, validate_options
from gsfixator_core.planning.pace import Candidate, pace_breach, rate_override_warning, rate_refusal
from gsfixator_core.planning.pacing import (
    Calendar,
    candidate,
    fewest_days,
    straight_line_bound,
)
from gsfixator_core.planning.path_limits import PathReport, path_report, path_verdicts
from gsfixator_core.planning.readings import Start, start_pose
from gsfixator_core.planning.struts import StrutAssignment
from gsfixator_core.planning.trajectory import distance_from_segment_mm
from gsfixator_core.planning.visits import Visit, Visits, clinic_visits
from gsfixator_core.uncertainty import Uncertainty, correction_uncertainty

__all__ = [
    "LENGTHENING_MM",
    "PlanResult",
    "calendar",
    "plan_correction",
]


#: A final gap between the bone ends below minus this presses them together, mm (rounding
#: of the sum of a gap and a correction given to the hundredth).
GAP_SLACK_MM = 1e-6
#: A correction whose distal fragment end moves at least this far distally is a lengthening
#: (its regenerate's pace is watched), mm.
LENGTHENING_MM = 1.0


@dataclass(frozen=True, eq=False)
class PlanResult:
    """A correction as the patient performs it: everything the prescription says.

    Attributes
    ----------
    mounting : Mounting
        The inverse kinematics of the mounting case (Section 2).
    motion : Motion
        Steps 0..n (step 0 is the frame as it stands before the first adjustment).
    day, slot : ndarray of int, shape (n + 1,)
        Day (1 = start date; 0 for step 0) and adjustment of the day (1..k; 0 for step 0).
    date : tuple of date or None, length n + 1
    point_names : tuple of str
        Points of interest: the distal fragment end, its cortex (eight points), the
        structures at risk.
    point_positions_mm : ndarray, shape (P, 3)
        Their positions in the distal fragment frame, mm.
    point_ring_positions_mm : ndarray, shape (P, 3)
        The same points in the distal ring frame ``G1uvw`` (fixed during the correction), mm.
    point_paths_mm : ndarray, shape (n + 1, P, 3)
        Their positions in ``Gxyz`` in the poses the set readings produce, mm.
    point_speed_mm_per_day : ndarray, shape (n + 1, P)
        Each point's speed on the day of each step: the distance it travels over that day's
        adjustments in the delivered poses (0 at step 0), mm/day.
    point_limit_mm_per_day : ndarray, shape (P,)
        Each point's rate limit, mm/day.
    point_worst_window_mean_mm_per_day : ndarray, shape (P,)
        Each point's largest mean over the pace rule's run of consecutive days
        (``options.pace.window_days``), in the delivered poses, mm/day.
    point_mean_mm_per_day : ndarray, shape (P,)
        Each point's whole travel divided by the correction's days, mm/day.
    days : int
        Calendar days of the correction (days without a reading change included).
    exact_days : int or None
        The fewest days of the exact (unrounded) path within every limit, where the planner
        chose the days; ``days - exact_days`` is what the printed readings added.
    planned_adjustments : int
        Adjustments before those that change no reading were left out.
    set_position_mm : ndarray, shape (n + 1, 3)
        The distal ring centre the set readings hold (the planned one without a catalogue).
    set_rotation : ndarray, shape (n + 1, 3, 3)
        The distal ring orientation the set readings hold.
    path : PathReport
        Bone-end separation, strut clearance, joint angles and range ends at every step.
    bone_diameter_mm : float
        Measured, or ``ASSUMED_BONE_DIAMETER_MM`` with a warning.
    overrides : tuple of str
        The checks the surgeon overrode (as asked, sorted).
    deviation_from_line_mm : ndarray, shape (n + 1,)
        Distance of the distal fragment end from the straight segment between its start and
        its target, mm.
    struts : StrutAssignment or None
        Sizes and strut changes (``None`` without a catalogue).
    readings_mm : ndarray, shape (n + 1, 6), or None
        Scale readings rounded to the graduation, mm.
    set_lengths_mm : ndarray, shape (n + 1, 6), or None
        Joint-to-joint lengths those readings set, mm.
    rounding_error_mm : ndarray, shape (n + 1,), or None
        How far the distal fragment end lands from the planned one with the rounded
        readings (direct kinematics), mm.
    rounding_joint_error_mm : ndarray, shape (n + 1,), or None
        Largest distal joint displacement from the planned pose with the rounded readings, mm.
    real_assembly_modes : tuple of (int or None), length n + 1
        Real assembly modes of the frame at each step's strut lengths, mirror images through
        the proximal ring plane included (:func:`gsfixator_core.assembly_mode_counts`);
        ``None`` for a 6-6 frame or when not counted.
    mounting_consistency : MountingConsistency or None
        With ``options.frame_state``: where the readings hold the ring (step 0), how far
        that is from the radiographic mounting, and the deformity the readings imply
        (:mod:`gsfixator_core.planning.frame_state`); ``None`` without.
    uncertainty : Uncertainty or None
        How far from the target the correction may end given the measurements' errors
        (:mod:`gsfixator_core.uncertainty`); ``None`` when ``options.uncertainty_trials`` is
        0.
    warnings : tuple of PlanWarning
    options : CorrectionOptions
    visits : tuple of Visit
        The days the patient comes to the clinic (:mod:`gsfixator_core.planning.visits`): check-ups,
        strut changes, the end of the correction.
    checkup_steps : ndarray of bool, shape (n + 1,)
        The last adjustment of each check-up day.
    """

    mounting: Mounting
    motion: Motion
    day: np.ndarray
    slot: np.ndarray
    date: tuple[dt.date | None, ...]
    point_names: tuple[str, ...]
    point_positions_mm: FloatArray
    point_ring_positions_mm: FloatArray
    point_paths_mm: FloatArray
    point_speed_mm_per_day: FloatArray
    point_limit_mm_per_day: FloatArray
    point_worst_window_mean_mm_per_day: FloatArray
    point_mean_mm_per_day: FloatArray
    days: int
    exact_days: int | None
    planned_adjustments: int
    set_position_mm: FloatArray
    set_rotation: FloatArray
    path: PathReport
    bone_diameter_mm: float
    overrides: tuple[str, ...]
    deviation_from_line_mm: FloatArray
    struts: StrutAssignment | None
    readings_mm: FloatArray | None
    set_lengths_mm: FloatArray | None
    rounding_error_mm: FloatArray | None
    rounding_joint_error_mm: FloatArray | None
    real_assembly_modes: tuple[int | None, ...]
    mounting_consistency: MountingConsistency | None
    uncertainty: Uncertainty | None
    warnings: tuple[PlanWarning, ...]
    options: CorrectionOptions = field(repr=False)
    visits: tuple[Visit, ...] = ()
    checkup_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    @property
    def steps(self) -> int:
        """n, the number of adjustments."""
        return int(self.motion.lengths_mm.shape[0] - 1)


def calendar(
    steps: int, adjustments_per_day: int, start_date: dt.date | None, *, first_day: int = 1
) -> tuple[np.ndarray, np.ndarray, tuple[dt.date | None, ...]]:
    """Day, slot and date of steps 0..n; step 0 is day 0, slot 0, no date.

    Adjustment i (1..n) is on day ``first_day + (i - 1) // k`` in slot ``(i - 1) % k + 1``;
    ``start_date`` is the date of ``first_day``.

    Raises
    ------
    InvalidInputError
        The schedule would run past the last representable date (``start_date``).
    """
    i = np.arange(1, steps + 1)
    day = np.concatenate([[0], first_day + (i - 1) // adjustments_per_day])
    slot = np.concatenate([[0], (i - 1) % adjustments_per_day + 1])
    dates: list[dt.date | None] = [None] * (steps + 1)
    if start_date is not None and steps > 0:
        # A date for each day, not each step; days only grow, so the last one overflows first.
        try:
            by_day = [
                start_date + dt.timedelta(days=d) for d in range(int(day[-1]) - first_day + 1)
            ]
        except OverflowError:
            raise InvalidInputError(
                f"the schedule would run past the last date there is ({dt.date.max.isoformat()})",
                field="start_date",
            ) from None
        dates[1:] = [by_day[d - first_day] for d in day[1:].tolist()]
    return day.astype(np.int64), slot.astype(np.int64), tuple(dates)


def _ring_positions_mm(mounting: Mounting, local_mm: FloatArray) -> FloatArray:
    """Points of the distal fragment frame in the distal ring frame: ``x = (r_u, r_v, 0) -
    c R^T k + R^T x'``, ``R`` the ring-in-bone rotation (eq 33), fixed by eq 36."""
    r_t = mounting.ring_in_bone.T
    out: FloatArray = (
        mounting.bone_offset_mm - mounting.distal_fragment_length_mm * r_t[:, 2] + local_mm @ r_t.T
    )
    return out


def _paced(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    dated: Calendar,
    k: int,
    final_gap_mm: float,
) -> tuple[Candidate, list[PlanWarning]]:
    """The schedule at the pace asked (steps, days, or the fewest days the pace rule allows)
    and the warnings of its pace.

    Raises
    ------
    RateLimitError
        The printed readings break the pace rule (docs/pace.md) and ``rate_limit`` is not
        overridden; too many days would be needed.
    """
    rule = options.pace
    warnings: list[PlanWarning] = []
    given = (
        options.steps
        if options.steps is not None
        else (None if options.days is None else options.days * k)
    )
    if given is not None:
        cand = candidate(frame, mounting, options, start, points, dated, given, k)
        breach = pace_breach(cand, points, rule)
        if breach is not None and "rate_limit" in options.overrides:
            # The surgeon chose this pace: the warning bounds what keeping the pace takes by
            # each point's straight line, no schedule built only to word it.
            message, values = rate_override_warning(
                cand,
                points,
                rule,
                breach,
                straight_line_bound(mounting, start, points),
                options.max_steps // k,
            )
            warnings.append(PlanWarning("rate_limit_overridden", message, values))
        elif breach is not None:
            try:
                best = fewest_days(frame, mounting, options, start, points, dated, k)
                fewest: int | None = best.days if pace_breach(best, points, rule) is None else None
            except RateLimitError:
                fewest = None
            field = "steps" if options.steps is not None else "days"
            raise rate_refusal(cand, points, rule, breach, fewest, field=field)
    else:
        cand = fewest_days(frame, mounting, options, start, points, dated, k)
        breach = pace_breach(cand, points, rule)
        if breach is not None:
            refusal = rate_refusal(cand, points, rule, breach, None, field="max_rate_mm_per_day")
            if "rate_limit" not in options.overrides:
                raise refusal
            warnings.append(PlanWarning("rate_limit_overridden", refusal.reason, refusal.values))
        elif cand.exact_days is not None and cand.days > cand.exact_days:
            added = cand.days - cand.exact_days
            warnings.append(
                PlanWarning(
                    "graduation_lengthens_schedule",
                    f"on the readings the scales can show the correction takes {cand.days} "
                    f"days; turned exactly it would take {cand.exact_days}: the whole "
                    f"graduations of the readings added {added} day{'s' if added > 1 else ''} "
                    "to keep the pace",
                    {"days": float(cand.days), "unrounded_days": float(cand.exact_days)},
                )
            )
    shown = cand.motion.lengths_mm.shape[0] - 1
    if shown < cand.planned_adjustments:
        per_day = np.bincount(cand.day[1:] - cand.pace.first_day, minlength=cand.days)
        warnings.append(
            PlanWarning(
                "fewer_adjustments_shown",
                f"{k} adjustments a day were asked, but the scales' graduation shows a change "
                f"at only {shown} of the {cand.planned_adjustments}: the sheet lists "
                f"{int(per_day.min())} to {int(per_day.max())} a day (every adjustment on it "
                "turns at least one strut)",
                {
                    "planned_adjustments": float(cand.planned_adjustments),
                    "adjustments": float(shown),
                    "fewest_a_day": float(per_day.min()),
                    "most_a_day": float(per_day.max()),
                },
            )
        )
    if options.steps is None:
        warnings += _consolidation_warnings(cand, mounting, points, rule, final_gap_mm)
    return cand, warnings


def _consolidation_warnings(
    cand: Candidate,
    mounting: Mounting,
    points: PointsOfInterest,
    rule: PaceRule,
    final_gap_mm: float,
) -> list[PlanWarning]:
    """``premature_consolidation_risk`` when a lengthening's mean rate at the regenerate
    (its lengthening over the days: from the opening at mounting to ``final_gap_mm``) is
    below ``rule.consolidation_factor`` times its limit. Judged where the pace is in days
    (chosen, or ``days`` given); a schedule of given ``steps`` is the paper's treatment, its
    pace the surgeon's own."""
    # A lengthening: the gap between the bone ends grows by at least LENGTHENING_MM, from
    # the opening at mounting along the proximal axis to the gap left at the end (the wedge
    # an angulation opens about its hinge is no lengthening of the regenerate's).
    opening = float(np.dot(cand.motion.fracture_opening_mm[0], mounting.proximal_axis))
    lengthening = final_gap_mm - opening
    if lengthening < LENGTHENING_MM:
        return []
    mean = lengthening / cand.days
    limit = float(points.limits_mm_per_day[0])
    if mean >= rule.consolidation_factor * limit:
        return []
    return [
        PlanWarning(
            "premature_consolidation_risk",
            f"the regenerate is lengthened at {mean:.2f} mm/day on average, under "
            f"{rule.consolidation_factor:g} x the {limit:g} mm/day asked: below about "
            "0.5 mm/day it may consolidate before the lengthening is done; see the bone at "
            "the first check-up",
            {"mean_mm_per_day": mean, "limit_mm_per_day": limit},
        )
    ]


def _final_gap_warnings(measurements: Measurements, overrides: frozenset[str]) -> list[PlanWarning]:
    """Refuse a correction that ends with the bone ends pressed into each other (a negative
    ``final_gap_mm``), unless ``bone_contact`` is overridden (then a warning)."""
    gap = measurements.final_gap_mm
    if gap >= -GAP_SLACK_MM:
        return []
    message = (
        f"the correction would end with the bone ends pressed {-gap:.1f} mm into each other: "
        "it closes more than the gap between them"
    )
    values = {"final_gap_mm": float(gap)}
    if "bone_contact" not in overrides:
        raise BoneContactError(
            f"{message}; measure the gap between the bone ends (bone_end_gap_mm), correct "
            f"{-gap:.1f} mm less, or override bone_contact for a compression",
            field="final_gap_mm",
            values=values,
        )
    return [PlanWarning("bone_contact_overridden", message, values)]


def plan_correction(
    frame: Frame, measurements: Measurements, options: CorrectionOptions
) -> PlanResult:
    """The prescription of a correction: mounting, motion, calendar, readings, speeds,
    checks along the path, modes.

    Parameters
    ----------
    frame : Frame
        The fixator (3-3 or 6-6).
    measurements : Measurements
        Radiographic and clinical measurements of the mounting case.
    options : CorrectionOptions
        Number of steps (or rate limits that choose it), calendar, trajectory, struts,
        revision or the frame as read, overrides, uncertainty trials.

    Returns
    -------
    PlanResult

    Raises
    ------
    FixatorError
        Bad input (``InvalidInputError`` and subclasses), or a plan that must be refused
        (``PlanRefusedError`` and subclasses, ``SingularConfigurationError``): singularity, a
        point faster than its limit, bone ends pressed together, struts colliding or bent
        past their joints or out of range, measurements that contradict each other, a
        schedule the scales cannot realise, a revision that does not fit its parent, strut
        readings that do not fit the radiographs (``MountingMismatchError``). Each
        error names the quantity it concerns.
    """
    validate_options(options)
    warnings: list[PlanWarning] = []
    warnings += _final_gap_warnings(measurements, options.overrides)
    mounting = mounting_solution(frame, measurements)
    check_reachable(frame, mounting)
    check_conditioning(frame, mounting)
    start, started, consistency = start_pose(frame, mounting, options)
    warnings += started
    warnings += measurement_warnings(frame, mounting, measurements, options.overrides)
    diameter = measurements.bone_diameter_mm
    if diameter is None:
        diameter = ASSUMED_BONE_DIAMETER_MM
        warnings.append(
            PlanWarning(
                "bone_diameter_assumed",
                f"no bone diameter was measured: the cortex speeds and the bone-end check "
                f"assume {ASSUMED_BONE_DIAMETER_MM:g} mm; measure it at the fracture level",
                {"bone_diameter_mm": ASSUMED_BONE_DIAMETER_MM},
            )
        )
    points = points_of_interest(options, diameter)
    first_day = 1 if options.revision_of is None else options.revision_of.last_day + 1
    start_date = options.start_date
    if (
        start_date is None
        and options.revision_of is not None
        and options.revision_of.last_date is not None
    ):
        start_date = options.revision_of.last_date + dt.timedelta(days=1)

    def dated(steps: int, k: int) -> tuple[np.ndarray, np.ndarray, tuple[dt.date | None, ...]]:
        return calendar(steps, k, start_date, first_day=first_day)

    k = options.adjustments_per_day
    cand, paced = _paced(
        frame, mounting, options, start, points, dated, k, measurements.final_gap_mm
    )
    warnings += paced
    motion, delivery = cand.motion, cand.delivery
    calendar_of_clinic = clinic_visits(
        cand.day,
        cand.dates,
        checkup_every_days=options.checkup_every_days,
        clinic_weekdays=options.clinic_weekdays,
        struts=delivery.struts,
        lengths_mm=motion.lengths_mm,
        catalogue=options.catalogue,
    )
    delivery = _at_visits(delivery, calendar_of_clinic, motion, options)
    warnings += _closed_day_warnings(calendar_of_clinic, options)
    n = motion.lengths_mm.shape[0] - 1
    step_names = step_labels(cand.day, cand.slot)
    report = path_report(frame, mounting, delivery, options.catalogue, diameter)
    warnings += path_verdicts(
        report,
        options.catalogue,
        options.overrides,
        step_names=step_names,
        ends_as_cut=mounting.ends_as_cut,
    )
    end = motion.distal_fragment_end_mm
    deviation = distance_from_segment_mm(end, end[0], end[-1])
    warnings += condition_warnings(motion)
    modes: tuple[int | None, ...] = (None,) * (n + 1)
    if options.count_assembly_modes and frame.is_3_3:
        modes = tuple(int(v) for v in assembly_mode_counts(frame, motion.lengths_mm))
    uncertainty = None
    if options.uncertainty_trials > 0:
        uncertainty = correction_uncertainty(
            frame,
            measurements,
            trials=options.uncertainty_trials,
            sd=options.uncertainty_sd,
            truth=mounting,
        )
        if uncertainty.failed_trials:
            warnings.append(
                PlanWarning(
                    "uncertainty_trials_failed",
                    f"in {uncertainty.failed_trials} of {uncertainty.trials} trials the "
                    "measurement errors drawn give final strut lengths that hold the ring "
                    "nowhere near the target; the figures of how sure the correction is "
                    "leave them out (are the standard deviations realistic?)",
                    {
                        "failed_trials": float(uncertainty.failed_trials),
                        "trials": float(uncertainty.trials),
                    },
                )
            )
    rounding = (
        None
        if delivery.readings_mm is None
        else rounding_errors_mm(frame, mounting, motion, delivery)
    )
    return PlanResult(
        mounting=mounting,
        motion=motion,
        day=cand.day,
        slot=cand.slot,
        date=cand.dates,
        point_names=points.names,
        point_positions_mm=points.local_mm,
        point_ring_positions_mm=_ring_positions_mm(mounting, points.local_mm),
        point_paths_mm=delivery.paths_mm,
        point_speed_mm_per_day=step_speeds_mm_per_day(delivery, cand.day),
        point_limit_mm_per_day=points.limits_mm_per_day,
        point_worst_window_mean_mm_per_day=cand.pace.worst_window_mean_mm_per_day,
        point_mean_mm_per_day=cand.pace.mean_mm_per_day,
        days=cand.days,
        exact_days=cand.exact_days,
        planned_adjustments=cand.planned_adjustments,
        set_position_mm=delivery.position_mm,
        set_rotation=delivery.rotation,
        path=report,
        bone_diameter_mm=float(diameter),
        overrides=tuple(sorted(options.overrides)),
        deviation_from_line_mm=deviation,
        struts=delivery.struts,
        readings_mm=delivery.readings_mm,
        set_lengths_mm=None if delivery.readings_mm is None else delivery.set_lengths_mm,
        rounding_error_mm=None if rounding is None else rounding[0],
        rounding_joint_error_mm=None if rounding is None else rounding[1],
        real_assembly_modes=modes,
        mounting_consistency=consistency,
        uncertainty=uncertainty,
        warnings=tuple(warnings),
        options=options,
        visits=calendar_of_clinic.visits,
        checkup_steps=calendar_of_clinic.checkup_steps,
    )


def _closed_day_warnings(visits: Visits, options: CorrectionOptions) -> list[PlanWarning]:
    """A warning for each visit the clinic's weekdays could not hold: a strut change whose
    new size holds the strut on no clinic day before it is needed."""
    out = []
    for v in visits.visits:
        if v.date is not None and v.date.weekday() not in options.clinic_weekdays:
            out.append(
                PlanWarning(
                    "visit_on_a_closed_day",
                    f"the strut change of day {v.day} ({v.date.isoformat()}) can be made on no "
                    "clinic day before it: no size holds the strut's lengths from an earlier "
                    "clinic day on; plan a visit that day, or let the patient change it",
                    {"day": float(v.day)},
                )
            )
    return out


def _at_visits(
    delivery: Delivery, visits: Visits, motion: Motion, options: CorrectionOptions
) -> Delivery:
    """The delivery with its strut changes made at the clinic's visits: the sizes and readings
    change, the lengths they set do not (:func:`gsfixator_core.planning.visits.clinic_visits`)."""
    if visits.struts is None or delivery.readings_mm is None or options.catalogue is None:
        return delivery
    readings = options.catalogue.reading_mm(visits.struts.size_index, motion.lengths_mm)
    readings[0] = delivery.readings_mm[0]  # step 0 as read, if it was
    return replace(delivery, struts=visits.struts, readings_mm=readings)
