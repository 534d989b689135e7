"""How many adjustments, and how many a day: the fewest days in which no point of interest
moves faster than its limit, judged on the poses the set readings produce.

A point's speed on a day is the distance it travels over that day's adjustments in the
delivered poses (:mod:`gsfixator_core.delivery`). The search starts from the bound no motion
can beat (each point's straight-line distance at its limit) and adds days until every day
fits, then takes away days while it still fits (speeds are not exactly proportional to
1/days, and rounding makes them uneven).

A schedule must also be one the patient can follow: every adjustment changes at least one
reading (or exchanges a strut). Where the scales' graduation cannot realise ``k`` adjustments
a day, the plan is refused with the largest ``k`` that works.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from gsfixator_core.delivery import Delivery, PointsOfInterest, delivered
from gsfixator_core.errors import GraduationError, PlanRefusedError, RateLimitError
from gsfixator_core.frame import Frame
from gsfixator_core.motion import (
    Motion,
    equal_strut_steps_mm,
    follow_lengths,
    motion_along,
    pose_distance_mm,
)
from gsfixator_core.mounting import Mounting
from gsfixator_core.options import CorrectionOptions, initial_strut_sizes
from gsfixator_core.readings import Start
from gsfixator_core.trajectory import straight_line_poses

__all__ = [
    "TRAJECTORY_CHECK_MM",
    "Calendar",
    "Candidate",
    "candidate",
    "fewest_days",
    "fits",
    "rate_refusal",
    "realisable",
]

#: The straight-line poses must be what the struts produce, to this, mm.
TRAJECTORY_CHECK_MM = 1e-6

#: ``calendar(steps, adjustments_per_day) -> (day, slot, dates)`` of steps 0..n.
Calendar = Callable[[int, int], tuple[np.ndarray, np.ndarray, tuple[dt.date | None, ...]]]


@dataclass(frozen=True, eq=False)
class Candidate:
    """A schedule of some number of adjustments: its planned motion, calendar and delivery.

    Attributes
    ----------
    motion : Motion
        The planned steps 0..n.
    adjustments_per_day : int
    day, slot : ndarray of int, shape (n + 1,)
    dates : tuple of date or None
    delivery : Delivery
        The readings, the poses they produce and the points' speeds on each day.
    """

    motion: Motion
    adjustments_per_day: int
    day: np.ndarray
    slot: np.ndarray
    dates: tuple[dt.date | None, ...]
    delivery: Delivery
    unrounded_days: int | None = None
    """The fewest days of the planned (unrounded) motion, where a search found them."""

    @property
    def days(self) -> int:
        """Adjustment days."""
        return int(self.day[-1] - self.day[1] + 1) if self.day.shape[0] > 1 else 0


def _motion_for(
    frame: Frame, mounting: Mounting, options: CorrectionOptions, start: Start, steps: int
) -> Motion:
    """The planned motion of ``steps`` adjustments on the options' trajectory (eqs 56-74)."""
    p0, r0, l0 = start
    if options.trajectory == "straight_line":
        pos, rot = straight_line_poses(mounting, steps, start_position_mm=p0, start_rotation=r0)
        lengths = frame.strut_lengths_mm(pos, rot)
        lengths[0] = l0
    else:
        lengths = equal_strut_steps_mm(l0, mounting.final_lengths_mm, steps)
    path = follow_lengths(
        frame,
        lengths,
        p0,
        r0,
        end_position_mm=mounting.final_position_mm,
        end_rotation=mounting.final_rotation,
    )
    if options.trajectory == "straight_line":
        gap = float(np.max(pose_distance_mm(frame, path.position_mm, path.rotation, pos, rot)))
        if gap > TRAJECTORY_CHECK_MM:
            raise PlanRefusedError(
                "turning the struts to the straight-line lengths would not move the ring along "
                f"the straight line (it strays {gap:.3g} mm onto another assembly position)",
                field="trajectory",
                values={"trajectory_gap_mm": gap},
            )
    return motion_along(frame, mounting, lengths, path)


def candidate(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    calendar: Calendar,
    steps: int,
    adjustments_per_day: int,
) -> Candidate:
    """The schedule of ``steps`` adjustments, ``adjustments_per_day`` a day, as delivered."""
    motion = _motion_for(frame, mounting, options, start, steps)
    day, slot, dates = calendar(steps, adjustments_per_day)
    delivery = delivered(
        frame,
        mounting,
        options.catalogue,
        motion,
        day,
        slot,
        points,
        initial_sizes=initial_strut_sizes(options),
        initial_readings_mm=(
            None if options.frame_state is None else options.frame_state.strut_readings_mm
        ),
    )
    return Candidate(motion, adjustments_per_day, day, slot, dates, delivery)


def fits(cand: Candidate, points: PointsOfInterest) -> bool:
    """No point moves faster than its limit on any day (to rounding)."""
    return bool(np.all(cand.delivery.speed_mm_per_day <= points.limits_mm_per_day * (1 + 1e-12)))


def rate_refusal(cand: Candidate, points: PointsOfInterest, fewest: int | None) -> RateLimitError:
    """The refusal of a schedule that moves a point too fast: the fastest point, its day and
    speed, and the fewest days that would hold (``fewest``, or ``None`` when none would)."""
    speed = cand.delivery.speed_mm_per_day
    with np.errstate(over="ignore", divide="ignore"):
        ratio = speed / points.limits_mm_per_day
    i, p = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    n = cand.motion.lengths_mm.shape[0] - 1
    instead = (
        f"the fewest days that hold every limit are {fewest} ({fewest * cand.adjustments_per_day}"
        " adjustments); leave steps out to get them"
        if fewest is not None
        else "no schedule within the service's longest holds every limit"
    )
    return RateLimitError(
        f"with {n} adjustments, {cand.adjustments_per_day} a day, {points.names[p]} would move "
        f"{speed[i, p]:.2f} mm on day {int(cand.day[i])}, above its limit of "
        f"{points.limits_mm_per_day[p]:g} mm/day (on the readings as set); {instead}, or "
        "override rate_limit for an acute correction",
        field="steps",
        values={
            "day": float(cand.day[i]),
            "speed_mm_per_day": float(speed[i, p]),
            "limit_mm_per_day": float(points.limits_mm_per_day[p]),
            **({} if fewest is None else {"fewest_days": float(fewest)}),
        },
    )


def fewest_days(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    calendar: Calendar,
    adjustments_per_day: int,
) -> Candidate:
    """The schedule of the fewest whole days of ``adjustments_per_day`` adjustments within
    every point's limit on the set readings.

    First the fewest days of the planned (unrounded) motion: from the bound no motion can
    beat, up by the worst speed ratio, down while it fits. The set readings move the bone by
    whole graduations, so they can only need more: from there the days grow (by at most a
    quarter at a time) until the delivered speeds fit, and bisection finds the fewest.

    Raises
    ------
    RateLimitError
        More than ``max_steps`` adjustments would be needed (``max_rate_mm_per_day``), or
        the scales' graduation moves a point faster than its limit at any pace.
    """
    k = adjustments_per_day
    max_days = options.max_steps // k
    planned_only = replace(options, catalogue=None)

    def make(days: int, o: CorrectionOptions = options) -> Candidate:
        return candidate(frame, mounting, o, start, points, calendar, days * k, k)

    def ratio(c: Candidate) -> float:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            return float(np.max(c.delivery.speed_mm_per_day / points.limits_mm_per_day))

    first = make(1, planned_only)
    travel = np.linalg.norm(first.delivery.paths_mm[-1] - first.delivery.paths_mm[0], axis=-1)
    with np.errstate(over="ignore", divide="ignore"):
        need = float(np.max(travel / points.limits_mm_per_day))
    days = (
        max_days + 1 if not np.isfinite(need) or need > max_days else max(1, math.ceil(need - 1e-9))
    )
    too_long = RateLimitError(
        f"within the rate limits this correction needs more than {max_days} days of {k} "
        f"adjustments (limit {options.max_steps} adjustments); raise the limit, or stage the "
        "correction",
        field="max_rate_mm_per_day",
        values={"max_days": float(max_days)},
    )
    while True:
        if days > max_days:
            raise too_long
        cand = first if days == 1 else make(days, planned_only)
        if fits(cand, points):
            break
        days = max(days + 1, min(math.ceil(days * ratio(cand) - 1e-9), max_days + 1))
    while days > 1:
        fewer = make(days - 1, planned_only)
        if not fits(fewer, points):
            break
        days = days - 1
    unrounded = days
    if options.catalogue is None:
        return replace(make(days), unrounded_days=unrounded)
    # On the set readings: grow until it fits, then bisect down to the fewest days.
    cap = min(max_days, 4 * days + 20)
    failing, cand = days - 1, make(days)
    while not fits(cand, points):
        failing = days
        if days >= cap:
            if cap == max_days and days >= max_days:
                raise too_long
            i, p = np.unravel_index(
                int(np.argmax(cand.delivery.speed_mm_per_day / points.limits_mm_per_day)),
                cand.delivery.speed_mm_per_day.shape,
            )
            works = None
            for k_fewer in range(k - 1, 0, -1):
                try:
                    slower = fewest_days(frame, mounting, options, start, points, calendar, k_fewer)
                except RateLimitError:
                    continue
                # advised only if it would then plan: no adjustment without a reading change
                if not slower.delivery.empty_steps:
                    works = k_fewer
                    break
            instead = (
                f"{works} adjustment{'s' if works > 1 else ''} a day would hold it"
                if works is not None
                else "raise its limit or use struts with a finer graduation"
            )
            raise RateLimitError(
                f"on the readings the scales can show, {points.names[p]} would still move "
                f"{cand.delivery.speed_mm_per_day[i, p]:.2f} mm on a day (limit "
                f"{points.limits_mm_per_day[p]:g} mm/day) over {days} days of {k} adjustments: "
                f"each adjustment moves the struts by whole graduations; {instead}",
                field="max_rate_mm_per_day",
                values={
                    "speed_mm_per_day": float(cand.delivery.speed_mm_per_day[i, p]),
                    "limit_mm_per_day": float(points.limits_mm_per_day[p]),
                    "days": float(days),
                    **({} if works is None else {"largest_adjustments_per_day": float(works)}),
                },
            )
        days = min(cap, max(days + 1, math.ceil(days * min(ratio(cand), 1.25) - 1e-9)))
        cand = make(days)
    while days - failing > 1:
        mid = (days + failing) // 2
        trial = make(mid)
        if fits(trial, points):
            days, cand = mid, trial
        else:
            failing = mid
    return replace(cand, unrounded_days=unrounded)


def realisable(
    cand: Candidate,
    remake: Callable[[int], Candidate],
    points: PointsOfInterest,
    *,
    steps_given: bool,
) -> None:
    """Refuse a schedule with an adjustment in which no strut changes.

    Parameters
    ----------
    cand : Candidate
    remake : callable
        ``remake(k)``: the same days with ``k`` adjustments a day.
    points : PointsOfInterest
    steps_given : bool
        The request fixed the number of adjustments (fewer of them is then advice it can
        follow); otherwise the schedule is already the fewest days the limits allow.

    Raises
    ------
    GraduationError
        Naming the first such adjustment and the largest number of adjustments a day whose
        schedule has none (and holds every limit), or that none does.
    """
    empty = cand.delivery.empty_steps
    if not empty:
        return
    k = cand.adjustments_per_day
    works = None
    for fewer in range(k - 1, 0, -1):
        other = remake(fewer)
        if not other.delivery.empty_steps and fits(other, points):
            works = fewer
            break
    first = empty[0]
    grad = ""
    if cand.delivery.struts is not None:
        grad = " (the scales read to whole graduations)"
    instead = (
        f"{works} adjustment{'s' if works > 1 else ''} a day work{'' if works > 1 else 's'}"
        if works is not None
        else "even one adjustment a day leaves days on which no strut changes; "
        + (
            "give fewer steps, or raise the rate limit"
            if steps_given
            else "raise the rate limit, or use struts with a finer graduation"
        )
    )
    raise GraduationError(
        f"{len(empty)} of the {cand.motion.lengths_mm.shape[0] - 1} adjustments change no "
        f"strut reading{grad}, the first on day {int(cand.day[first])} (adjustment "
        f"{int(cand.slot[first])} of {k}): the changes are smaller than a graduation; {instead}",
        field="adjustments_per_day",
        values={
            "empty_adjustments": float(len(empty)),
            **({} if works is None else {"largest_adjustments_per_day": float(works)}),
        },
    )
