"""How many adjustments, and how many a day: the pace the surgeon prescribes (docs/pace.md).

The number of days comes from the **exact** path (the planned, unrounded strut lengths): the
fewest whole days in which no point of interest travels more than its limit on any day. The
search starts from the bound no motion can beat (each point's straight-line distance at its
limit), goes up by the worst speed ratio until every day fits, then down while it still fits
(speeds are not exactly proportional to 1/days).

The readings printed are the nearest graduation to each strut's planned length, so the bone
moves by whole graduations and a day's travel on them scatters about the planned one. They
are judged by the pace rule (:class:`gsfixator_core.planning.options.PaceRule`) on the poses they
produce (direct kinematics): no single day far above the limit, no run of days above it on
average, the whole correction's mean within it. Where the printed readings break the rule a
day is added at a time, up to a bound; beyond it the plan is refused (or planned in the
exact days with the ``rate_limit`` override).

An adjustment whose readings change nothing (no reading changes, no strut is exchanged) is
left out of the sheet: the patient cannot make it. The day keeps its other adjustments.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from gsfixator_core.errors import FixatorError, PlanRefusedError, RateLimitError
from gsfixator_core.geometry.frame import Frame
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.kinematics.motion import (
    Motion,
    equal_strut_steps_mm,
    follow_lengths_many,
    motion_along,
    motion_steps,
    pose_distance_mm,
)
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.delivery import (
    Delivery,
    PointsOfInterest,
    delivered_many,
    point_paths_mm,
)
from gsfixator_core.planning.options import CorrectionOptions, initial_strut_sizes
from gsfixator_core.planning.pace import (
    Candidate,
    StraightLineBound,
    fits,
    pace_breach,
    pace_of,
)
from gsfixator_core.planning.readings import Start
from gsfixator_core.planning.trajectory import straight_line_poses

__all__ = [
    "TRAJECTORY_CHECK_MM",
    "Calendar",
    "StraightLineBound",
    "candidate",
    "candidates",
    "fewest_days",
    "straight_line_bound",
]

#: The straight-line poses must be what the struts produce, to this, mm.
TRAJECTORY_CHECK_MM = 1e-6
#: How many times the adjustments that change nothing are taken out (each pass can only
#: make the next one's strut sizes differ; one pass is the rule).
DROP_PASSES = 3

#: ``calendar(steps, adjustments_per_day) -> (day, slot, dates)`` of steps 0..n.
Calendar = Callable[[int, int], tuple[np.ndarray, np.ndarray, tuple[dt.date | None, ...]]]


def straight_line_bound(
    mounting: Mounting, start: Start, points: PointsOfInterest
) -> StraightLineBound:
    """The :class:`StraightLineBound` of a correction from ``start`` to the corrected pose."""
    ends = point_paths_mm(
        mounting,
        np.stack([start[0], mounting.final_position_mm]),
        np.stack([start[1], mounting.final_rotation]),
        points.local_mm,
    )
    travel = np.linalg.norm(ends[-1] - ends[0], axis=-1)
    with np.errstate(over="ignore", divide="ignore"):
        ratio = travel / points.limits_mm_per_day
    worst = int(np.argmax(ratio))  # a NaN, as np.max has it, wins
    return StraightLineBound(float(ratio[worst]), worst, float(travel[worst]))


def _motions_for(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    steps: Sequence[int],
) -> list[Motion | FixatorError]:
    """The planned motion of each number of adjustments on the options' trajectory
    (eqs 56-74), their paths followed in one batch; for each, the motion or the error its
    path raises."""
    if not steps:
        return []
    p0, r0, l0 = start
    lengths: list[FloatArray] = []
    lines: list[tuple[FloatArray, FloatArray] | None] = []
    for n in steps:
        if options.trajectory == "straight_line":
            pos, rot = straight_line_poses(mounting, n, start_position_mm=p0, start_rotation=r0)
            along = frame.strut_lengths_mm(pos, rot)
            along[0] = l0
            lengths.append(along)
            lines.append((pos, rot))
        else:
            lengths.append(equal_strut_steps_mm(l0, mounting.final_lengths_mm, n))
            lines.append(None)
    paths = follow_lengths_many(
        frame,
        lengths,
        p0,
        r0,
        end_position_mm=mounting.final_position_mm,
        end_rotation=mounting.final_rotation,
    )
    out: list[Motion | FixatorError] = []
    for along, line, path in zip(lengths, lines, paths, strict=True):
        if isinstance(path, FixatorError):
            out.append(path)
            continue
        if line is not None:
            gap = float(np.max(pose_distance_mm(frame, path.position_mm, path.rotation, *line)))
            if gap > TRAJECTORY_CHECK_MM:
                out.append(
                    PlanRefusedError(
                        "turning the struts to the straight-line lengths would not move the "
                        f"ring along the straight line (it strays {gap:.3g} mm onto another "
                        "assembly position)",
                        field="trajectory",
                        values={"trajectory_gap_mm": gap},
                    )
                )
                continue
        out.append(motion_along(frame, mounting, along, path))
    return out


def _kept_steps(steps: int, empty: tuple[int, ...]) -> np.ndarray:
    """Steps 0..n without the adjustments that change nothing; where the last adjustments
    change nothing, the last step is kept (it ends on the planned target) and the first of
    their run is left out instead (it shows the same readings)."""
    drop = set(empty)
    if steps in drop:
        first = steps
        while first - 1 in drop:
            first -= 1
        run_start = first - 1  # the step whose readings the run repeats
        drop.discard(steps)
        if run_start > 0:
            drop.add(run_start)
    return np.array([i for i in range(steps + 1) if i not in drop], dtype=np.int64)


def _slots(day: np.ndarray) -> np.ndarray:
    """Adjustment of the day (1..) of each step; 0 for step 0."""
    slot = np.zeros_like(day)
    for i in range(1, day.shape[0]):
        slot[i] = slot[i - 1] + 1 if i > 1 and day[i] == day[i - 1] else 1
    return slot


def candidate(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    calendar: Calendar,
    steps: int,
    adjustments_per_day: int,
    *,
    planned: Motion | None = None,
) -> Candidate:
    """The schedule of ``steps`` adjustments, ``adjustments_per_day`` a day, as delivered,
    without the adjustments whose readings would change nothing. ``planned`` is the planned
    motion of ``steps`` adjustments when the caller has it already (it does not depend on
    the catalogue)."""
    (out,) = candidates(
        frame,
        mounting,
        options,
        start,
        points,
        calendar,
        [steps],
        adjustments_per_day,
        planned=[planned],
    )
    if isinstance(out, FixatorError):
        raise out
    return out


def candidates(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    calendar: Calendar,
    steps: Sequence[int],
    adjustments_per_day: int,
    *,
    planned: Sequence[Motion | None] | None = None,
) -> list[Candidate | FixatorError]:
    """:func:`candidate` of each number of adjustments in ``steps``, their paths and direct
    kinematics in shared batches (each computed as it would be alone): for each, the
    schedule or the error building it raises. ``planned`` holds the planned motions the
    caller has (``None`` where not)."""
    k = adjustments_per_day
    given = list(planned) if planned is not None else [None] * len(steps)
    missing = [i for i, m in enumerate(given) if m is None]
    made = _motions_for(frame, mounting, options, start, [steps[i] for i in missing])
    motions: list[Motion | FixatorError] = [
        m if m is not None else made[missing.index(i)] for i, m in enumerate(given)
    ]
    out: list[Candidate | FixatorError] = []
    calendars: dict[int, tuple[np.ndarray, np.ndarray, tuple[dt.date | None, ...]]] = {}
    errors: dict[int, FixatorError] = {}
    for i, motion in enumerate(motions):
        if isinstance(motion, FixatorError):
            errors[i] = motion
            continue
        try:
            calendars[i] = calendar(steps[i], k)
        except FixatorError as error:
            errors[i] = error
    initial_sizes = initial_strut_sizes(options)
    initial_readings = (
        None if options.frame_state is None else options.frame_state.strut_readings_mm
    )

    def deliver(
        schedules: list[tuple[Motion, np.ndarray, np.ndarray]],
    ) -> list[Delivery | FixatorError]:
        return delivered_many(
            frame,
            mounting,
            options.catalogue,
            schedules,
            points,
            initial_sizes=initial_sizes,
            initial_readings_mm=initial_readings,
        )

    ready = [i for i in range(len(steps)) if i not in errors]
    firsts = deliver([(_motion(motions[i]), calendars[i][0], calendars[i][1]) for i in ready])
    deliveries = dict(zip(ready, firsts, strict=True))
    for i in range(len(steps)):
        if i in errors:
            out.append(errors[i])
            continue
        motion = _motion(motions[i])
        day, slot, dates = calendars[i]
        first_day, days = int(day[1]), int(day[-1] - day[1] + 1)
        delivery = deliveries[i]
        try:
            for _ in range(DROP_PASSES):
                if isinstance(delivery, FixatorError):
                    raise delivery
                n = motion.lengths_mm.shape[0] - 1
                keep = _kept_steps(n, delivery.empty_steps)
                if keep.shape[0] == n + 1:
                    break
                motion = motion_steps(motion, keep)
                day = day[keep]
                slot = _slots(day)
                dates = tuple(dates[int(j)] for j in keep)
                (delivery,) = deliver([(motion, day, slot)])
            if isinstance(delivery, FixatorError):
                raise delivery
        except FixatorError as error:
            out.append(error)
            continue
        pace = pace_of(delivery.paths_mm, day, first_day, days, options.pace.window_days)
        out.append(
            Candidate(
                motion,
                k,
                day,
                slot,
                dates,
                delivery,
                pace,
                days,
                steps[i],
                planned=_motion(motions[i]),
            )
        )
    return out


def _motion(motion: Motion | FixatorError) -> Motion:
    """A planned motion that was made."""
    assert not isinstance(motion, FixatorError)
    return motion


def fewest_days(
    frame: Frame,
    mounting: Mounting,
    options: CorrectionOptions,
    start: Start,
    points: PointsOfInterest,
    calendar: Calendar,
    adjustments_per_day: int,
) -> Candidate:
    """The schedule of the fewest whole days of ``adjustments_per_day`` adjustments whose
    printed readings keep the pace rule.

    First the fewest days of the exact (unrounded) motion within every point's limit: from
    the bound no motion can beat, up by the worst speed ratio, down while it fits. Then, on
    the printed readings, one day more at a time while the pace rule is broken, at most
    ``options.pace.most_added_days``; where it is still broken the exact days' schedule is
    returned as it is (the caller refuses it, or plans it under the ``rate_limit``
    override). ``exact_days`` of the result holds the exact days.

    Raises
    ------
    RateLimitError
        More than ``max_steps`` adjustments would be needed (``max_rate_mm_per_day``).
    """
    k = adjustments_per_day
    max_days = options.max_steps // k
    planned_only = replace(options, catalogue=None)
    # The search weighs some day counts twice (up, then down; exact, then on the readings):
    # each candidate is built once, and each planned motion once for both.
    made: dict[tuple[int, bool], Candidate | FixatorError] = {}

    def build(many: Sequence[int], o: CorrectionOptions) -> None:
        """Build the candidates of the day counts in ``many`` (1..max_days, those not built
        yet) in one batch; an error is kept, raised only if its candidate is asked for."""
        exact = o.catalogue is None
        todo = [d for d in dict.fromkeys(many) if 1 <= d <= max_days and (d, exact) not in made]
        if not todo:
            return
        twins = [made.get((d, not exact)) for d in todo]
        built = candidates(
            frame,
            mounting,
            o,
            start,
            points,
            calendar,
            [d * k for d in todo],
            k,
            planned=[t.planned if isinstance(t, Candidate) else None for t in twins],
        )
        made.update({(d, exact): one for d, one in zip(todo, built, strict=True)})

    def make(days: int, o: CorrectionOptions = options) -> Candidate:
        build([days], o)
        one = made[(days, o.catalogue is None)]
        if isinstance(one, FixatorError):
            raise one
        return one

    def ratio(c: Candidate) -> float:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            return float(np.max(c.pace.worst_day_mm_per_day / points.limits_mm_per_day))

    bound = straight_line_bound(mounting, start, points)
    least = bound.least_days()
    days = int(least) if least <= max_days else max_days + 1
    too_long = RateLimitError(
        f"within the rate limits this correction needs more than {max_days} days of {k} "
        f"adjustments (limit {options.max_steps} adjustments); raise the limit, or stage the "
        "correction",
        field="max_rate_mm_per_day",
        values={"max_days": float(max_days)},
    )

    too_few = bound.too_few

    # A count not built yet is built with its neighbours in one batch: the search next asks
    # for one of them (the day more, where the count almost fits; the day less, where it
    # fits, unless the bound already rules it out).
    while True:
        if days > max_days:
            raise too_long
        if (days, True) not in made:
            build([d for d in (days, days - 1, days + 1) if not too_few(d)], planned_only)
        cand = make(days, planned_only)
        if fits(cand, points):
            break
        days = max(days + 1, min(math.ceil(days * ratio(cand) - 1e-9), max_days + 1))
    while days > 1 and not too_few(days - 1):
        if (days - 1, True) not in made:
            build([d for d in (days - 1, days - 2) if not too_few(d)], planned_only)
        fewer = make(days - 1, planned_only)
        if not fits(fewer, points):
            break
        days = days - 1
    exact = days
    if options.catalogue is None:
        return replace(make(exact, planned_only), exact_days=exact)
    rule = options.pace
    at_exact = make(exact)
    if pace_breach(at_exact, points, rule) is None:
        return replace(at_exact, exact_days=exact)
    # One day more at a time, built in batches of 1, 2, 4, ... days (the first that keeps
    # the rule is taken, as one at a time would; a batch shares its numpy and kernel calls,
    # and at most half of the last one is built in vain).
    more = list(range(exact + 1, min(exact + rule.most_added_days(exact), max_days) + 1))
    done, size = 0, 1
    while done < len(more):
        batch = more[done : done + size]
        build(batch, options)
        for d in batch:
            one = make(d)
            if pace_breach(one, points, rule) is None:
                return replace(one, exact_days=exact)
        done, size = done + size, 2 * size
    return replace(at_exact, exact_days=exact)
