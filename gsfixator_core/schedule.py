"""The one pipeline of a correction plan: frame, measurements and options in, the whole
prescription out (:func:`plan_correction`).

The paper stops at n equal steps (Sections 2-3). A prescription also needs: when each
adjustment is made (day, slot, date); which strut size each strut is and when one must be
changed; the scale readings, rounded to the graduation; a number of adjustments such that no
point of interest (the distal fragment end, its cortex, any structure at risk) moves faster
than its limit on any day **on the poses those readings produce**
(:mod:`gsfixator_core.pacing`); checks along that path (bone ends, strut clearance, joint
angles, range ends: :mod:`gsfixator_core.path_limits`); and how many real assembly modes the
frame has at each step. Safe is the default: what breaks a limit is refused unless the
surgeon names the override (``CorrectionOptions.overrides``).
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field, replace

import numpy as np

from gsfixator_core.checks import (
    PlanWarning,
    check_conditioning,
    check_reachable,
    condition_warnings,
    measurement_warnings,
)
from gsfixator_core.delivery import Delivery, points_of_interest
from gsfixator_core.errors import InvalidInputError, RateLimitError
from gsfixator_core.frame import Frame
from gsfixator_core.frame_state import MountingConsistency
from gsfixator_core.modes import assembly_mode_counts
from gsfixator_core.motion import Motion
from gsfixator_core.mounting import (
    ASSUMED_BONE_DIAMETER_MM,
    Measurements,
    Mounting,
    mounting_solution,
)
from gsfixator_core.options import CorrectionOptions, validate_options
from gsfixator_core.pacing import candidate, fewest_days, fits, rate_refusal, realisable
from gsfixator_core.path_limits import PathReport, path_report, path_verdicts
from gsfixator_core.readings import start_pose
from gsfixator_core.rotation import FloatArray
from gsfixator_core.struts import StrutAssignment
from gsfixator_core.trajectory import distance_from_segment_mm
from gsfixator_core.uncertainty import Uncertainty, correction_uncertainty
from gsfixator_core.visits import Visit, Visits, clinic_visits

__all__ = [
    "PlanResult",
    "calendar",
    "plan_correction",
]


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
        (:mod:`gsfixator_core.frame_state`); ``None`` without.
    uncertainty : Uncertainty or None
        How far from the target the correction may end given the measurements' errors
        (:mod:`gsfixator_core.uncertainty`); ``None`` when ``options.uncertainty_trials`` is
        0.
    warnings : tuple of PlanWarning
    options : CorrectionOptions
    visits : tuple of Visit
        The days the patient comes to the clinic (:mod:`gsfixator_core.visits`): check-ups,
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
    dates: list[dt.date | None] = [None]
    try:
        for d in day[1:]:
            dates.append(
                None if start_date is None else start_date + dt.timedelta(days=int(d - first_day))
            )
    except OverflowError:
        raise InvalidInputError(
            f"the schedule would run past the last date there is ({dt.date.max.isoformat()})",
            field="start_date",
        ) from None
    return day.astype(np.int64), slot.astype(np.int64), tuple(dates)


def _step_names(day: np.ndarray, slot: np.ndarray) -> list[str]:
    names = [f"step {i} (day {day[i]}, adjustment {slot[i]})" for i in range(day.shape[0])]
    names[0] = "mounting (step 0)"
    return names


def _ring_positions_mm(mounting: Mounting, local_mm: FloatArray) -> FloatArray:
    """Points of the distal fragment frame in the distal ring frame: ``x = (r_u, r_v, 0) -
    c R^T k + R^T x'``, ``R`` the ring-in-bone rotation (eq 33), fixed by eq 36."""
    r_t = mounting.ring_in_bone.T
    out: FloatArray = (
        mounting.bone_offset_mm - mounting.distal_fragment_length_mm * r_t[:, 2] + local_mm @ r_t.T
    )
    return out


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
    mounting = mounting_solution(frame, measurements)
    check_reachable(frame, mounting)
    check_conditioning(frame, mounting)
    start, warnings, consistency = start_pose(frame, mounting, options)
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
    if options.steps is not None:
        cand = candidate(frame, mounting, options, start, points, dated, options.steps, k)
        if not fits(cand, points):
            try:
                fewest: int | None = fewest_days(
                    frame, mounting, options, start, points, dated, k
                ).days
            except RateLimitError:
                fewest = None
            refusal = rate_refusal(cand, points, fewest)
            if "rate_limit" not in options.overrides:
                raise refusal
            warnings.append(PlanWarning("rate_limit_overridden", refusal.reason, refusal.values))
    else:
        cand = fewest_days(frame, mounting, options, start, points, dated, k)
        if cand.unrounded_days is not None and cand.days > cand.unrounded_days:
            warnings.append(
                PlanWarning(
                    "graduation_lengthens_schedule",
                    f"on the readings the scales can show the correction takes {cand.days} "
                    f"days; turned exactly it would take {cand.unrounded_days}: each "
                    "adjustment moves the struts by whole graduations, which moves the bone "
                    "unevenly (a finer graduation, or a slightly higher limit, shortens it)",
                    {
                        "days": float(cand.days),
                        "unrounded_days": float(cand.unrounded_days),
                    },
                )
            )
    days = max(cand.days, 1)
    realisable(
        cand,
        lambda fewer: candidate(
            frame, mounting, options, start, points, dated, days * fewer, fewer
        ),
        points,
        steps_given=options.steps is not None,
    )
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
    step_names = _step_names(cand.day, cand.slot)
    report = path_report(frame, mounting, delivery, options.catalogue, diameter)
    warnings += path_verdicts(report, options.catalogue, options.overrides, step_names=step_names)
    end = motion.distal_fragment_end_mm
    deviation = distance_from_segment_mm(end, end[0], end[-1])
    warnings += condition_warnings(motion)
    modes: tuple[int | None, ...] = (None,) * (n + 1)
    if options.count_assembly_modes and frame.is_3_3:
        modes = tuple(int(v) for v in assembly_mode_counts(frame, motion.lengths_mm))
    uncertainty = None
    if options.uncertainty_trials > 0:
        uncertainty = correction_uncertainty(
            frame, measurements, trials=options.uncertainty_trials, sd=options.uncertainty_sd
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
        point_speed_mm_per_day=delivery.speed_mm_per_day,
        point_limit_mm_per_day=points.limits_mm_per_day,
        set_position_mm=delivery.position_mm,
        set_rotation=delivery.rotation,
        path=report,
        bone_diameter_mm=float(diameter),
        overrides=tuple(sorted(options.overrides)),
        deviation_from_line_mm=deviation,
        struts=delivery.struts,
        readings_mm=delivery.readings_mm,
        set_lengths_mm=None if delivery.readings_mm is None else delivery.set_lengths_mm,
        rounding_error_mm=None if delivery.readings_mm is None else delivery.rounding_error_mm,
        rounding_joint_error_mm=(
            None if delivery.readings_mm is None else delivery.rounding_joint_error_mm
        ),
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
    change, the lengths they set do not (:func:`gsfixator_core.visits.clinic_visits`)."""
    if visits.struts is None or delivery.readings_mm is None or options.catalogue is None:
        return delivery
    readings = options.catalogue.reading_mm(visits.struts.size_index, motion.lengths_mm)
    readings[0] = delivery.readings_mm[0]  # step 0 as read, if it was
    return replace(delivery, struts=visits.struts, readings_mm=readings)
