"""The pace of a schedule: how fast each point of interest moves day by day on the poses its
printed readings produce, the schedule weighed with it, and how it breaks the pace rule
(:class:`gsfixator_core.planning.options.PaceRule`, docs/pace.md) in a surgeon's words.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass

import numpy as np

from gsfixator_core import kernels
from gsfixator_core.errors import RateLimitError
from gsfixator_core.kinematics.motion import Motion
from gsfixator_core.planning.delivery import Delivery, PointsOfInterest
from gsfixator_core.planning.options import PaceRule

__all__ = [
    "LIMIT_SLACK",
    "Breach",
    "Candidate",
    "Pace",
    "StraightLineBound",
    "fits",
    "pace_breach",
    "pace_of",
    "rate_override_warning",
    "rate_refusal",
]

#: Relative slack of every comparison with a limit (floating-point rounding only).
LIMIT_SLACK = 1e-9


@dataclass(frozen=True)
class StraightLineBound:
    """The days no path of a correction can beat: each point of interest's straight line
    from where it starts to where the correction leaves it, at its limit (its days' travels
    add up to at least that line).

    Attributes
    ----------
    need_days : float
        The largest line over its point's limit, days (not finite where a limit is 0).
    point : int
        The point whose line sets it (index into the points of interest).
    travel_mm : float
        That point's straight line, mm.
    """

    need_days: float
    point: int
    travel_mm: float

    def too_few(self, days: int) -> bool:
        """Whether ``days`` cannot fit whatever the path (the margin is far above the
        rounding of either side)."""
        return days * (1 + LIMIT_SLACK) < self.need_days * (1 - 1e-9)

    def least_days(self) -> float:
        """The fewest whole days not ruled out, at least 1 (inf where none is)."""
        if not np.isfinite(self.need_days):
            return math.inf
        days = max(1, math.floor(self.need_days * (1 - 1e-9) / (1 + LIMIT_SLACK)))
        while self.too_few(days):
            days += 1
        return days


@dataclass(frozen=True, eq=False)
class Pace:
    """How fast each point of interest moves, day by day, in a schedule's delivered poses.

    Attributes
    ----------
    first_day : int
        The calendar day of the first adjustment day.
    day_speed_mm_per_day : ndarray, shape (D, P)
        Each point's travel on each of the D calendar days of the correction (0 on a day
        whose adjustments all changed nothing), mm/day.
    worst_day_mm_per_day : ndarray, shape (P,)
        Each point's largest travel on one day, mm/day.
    worst_day : ndarray of int, shape (P,)
        The calendar day of it.
    worst_window_mean_mm_per_day : ndarray, shape (P,)
        Each point's largest mean over ``window_days`` consecutive days (over all D days
        when there are fewer), mm/day.
    worst_window_first_day : ndarray of int, shape (P,)
        The calendar day that run starts on.
    window_days : int
        The length of that run, days.
    mean_mm_per_day : ndarray, shape (P,)
        Each point's travel over the D days (run by run of ``window_days``) divided by D,
        mm/day.
    """

    first_day: int
    day_speed_mm_per_day: np.ndarray
    worst_day_mm_per_day: np.ndarray
    worst_day: np.ndarray
    worst_window_mean_mm_per_day: np.ndarray
    worst_window_first_day: np.ndarray
    window_days: int
    mean_mm_per_day: np.ndarray


def pace_of(
    paths_mm: np.ndarray, day: np.ndarray, first_day: int, days: int, window_days: int
) -> Pace:
    """The pace of points moving along ``paths_mm`` (steps 0..n, shape (n + 1, P, 3)) on the
    calendar ``day`` (step 0's ignored) of ``days`` days from ``first_day``.

    A day's speed is where it leaves a point against where the day before left it; a run's
    mean is the point's displacement over the run divided by its days; the whole
    correction's mean adds up the displacements of consecutive runs (a point that turns on
    an arc travels its length, while the back-and-forth of whole graduations within a run
    does not count twice).
    """
    count = max(days, 1)
    width = min(window_days, count)
    # One compiled pass (docs/performance.md): as numpy calls on (days, P) arrays the pace
    # of a candidate cost its calls, not its arithmetic.
    speed, window, mean, worst, worst_window = kernels.pace_figures(
        kernels.plain(paths_mm, paths_mm.shape),
        np.ascontiguousarray(day, dtype=np.int64),
        first_day,
        count,
        width,
    )
    columns = np.arange(speed.shape[1])
    return Pace(
        first_day=first_day,
        day_speed_mm_per_day=speed,
        worst_day_mm_per_day=speed[worst, columns],
        worst_day=first_day + worst,
        worst_window_mean_mm_per_day=window[worst_window, columns],
        worst_window_first_day=first_day + worst_window,
        window_days=width,
        mean_mm_per_day=mean,
    )


@dataclass(frozen=True, eq=False)
class Candidate:
    """A schedule of some number of adjustments: its planned motion, calendar and delivery.

    Attributes
    ----------
    motion : Motion
        The planned steps 0..n (the adjustments that change no reading left out).
    adjustments_per_day : int
        As asked.
    day, slot : ndarray of int, shape (n + 1,)
        The calendar of the steps kept (slots numbered 1.. within each day).
    dates : tuple of date or None
    delivery : Delivery
        The readings, the poses they produce and the points' speeds on each day.
    pace : Pace
        The points' travel on each calendar day, in the delivered poses.
    days : int
        Calendar days of the correction.
    planned_adjustments : int
        ``days * adjustments_per_day`` (or the steps asked) before the adjustments that
        change nothing were left out.
    exact_days : int or None
        The fewest days of the exact (unrounded) motion, where a search found them.
    planned : Motion or None
        The planned motion of all ``planned_adjustments`` steps, before any was left out.
    """

    motion: Motion
    adjustments_per_day: int
    day: np.ndarray
    slot: np.ndarray
    dates: tuple[dt.date | None, ...]
    delivery: Delivery
    pace: Pace
    days: int
    planned_adjustments: int
    exact_days: int | None = None
    planned: Motion | None = None


def fits(cand: Candidate, points: PointsOfInterest) -> bool:
    """No point travels more than its limit on any day (the exact path's test)."""
    return bool(
        np.all(cand.pace.worst_day_mm_per_day <= points.limits_mm_per_day * (1 + LIMIT_SLACK))
    )


@dataclass(frozen=True)
class Breach:
    """The worst way a schedule breaks the pace rule.

    Attributes
    ----------
    point : int
        The point (index into the points of interest).
    kind : {"day", "window", "mean"}
        A single day, a run of days on average, or the whole correction's mean.
    first_day, last_day : int
        The calendar days concerned.
    speed_mm_per_day : float
        The point's travel on that day, or its mean over those days, mm/day.
    allowed_mm_per_day : float
        What the rule allows there, mm/day.
    ratio : float
        ``speed / allowed``, above 1.
    """

    point: int
    kind: str
    first_day: int
    last_day: int
    speed_mm_per_day: float
    allowed_mm_per_day: float
    ratio: float


def pace_breach(cand: Candidate, points: PointsOfInterest, rule: PaceRule) -> Breach | None:
    """The worst breach of the pace rule on a schedule's delivered poses, or ``None`` when
    every point keeps it."""
    pace = cand.pace
    limit = points.limits_mm_per_day
    day_bound = limit * np.where(points.own_limit, rule.structure_day_factor, rule.day_factor)
    window_bound = limit * np.where(
        points.own_limit, rule.structure_window_factor, rule.window_factor
    )
    last = pace.first_day + cand.days - 1
    checks = (
        ("day", pace.worst_day_mm_per_day, day_bound, pace.worst_day, pace.worst_day),
        (
            "window",
            pace.worst_window_mean_mm_per_day,
            window_bound,
            pace.worst_window_first_day,
            pace.worst_window_first_day + pace.window_days - 1,
        ),
        (
            "mean",
            pace.mean_mm_per_day,
            limit,
            np.full(limit.shape, pace.first_day),
            np.full(limit.shape, last),
        ),
    )
    worst: Breach | None = None
    for kind, speed, bound, first, end in checks:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            ratio = speed / bound
        p = int(np.argmax(ratio))
        if ratio[p] > 1 + LIMIT_SLACK and (worst is None or ratio[p] > worst.ratio):
            worst = Breach(
                p,
                kind,
                int(first[p]),
                int(end[p]),
                float(speed[p]),
                float(bound[p]),
                float(ratio[p]),
            )
    return worst


def _breach_words(b: Breach, points: PointsOfInterest, rule: PaceRule) -> str:
    """What the breach is, in the rule's terms."""
    name = points.names[b.point]
    limit = float(points.limits_mm_per_day[b.point])
    own = bool(points.own_limit[b.point])
    if b.kind == "day":
        factor = rule.structure_day_factor if own else rule.day_factor
        return (
            f"{name} would move {b.speed_mm_per_day:.2f} mm on day {b.first_day}, more than "
            f"{factor:g} x its limit of {limit:g} mm/day"
        )
    if b.kind == "window":
        factor = rule.structure_window_factor if own else rule.window_factor
        return (
            f"{name} would move {b.speed_mm_per_day:.2f} mm/day on average over days "
            f"{b.first_day}-{b.last_day}, more than {factor:g} x its limit of {limit:g} mm/day"
        )
    return (
        f"{name} would move {b.speed_mm_per_day:.2f} mm/day on average over the whole "
        f"correction, more than its limit of {limit:g} mm/day"
    )


def rate_refusal(
    cand: Candidate,
    points: PointsOfInterest,
    rule: PaceRule,
    breach: Breach,
    fewest: int | None,
    *,
    field: str,
) -> RateLimitError:
    """The refusal of a schedule whose printed readings break the pace rule: the point, the
    day(s), its speed, and the fewest days that would hold (``fewest``, or ``None`` when
    none would)."""
    n = cand.motion.lengths_mm.shape[0] - 1
    k = cand.adjustments_per_day
    if fewest is not None:
        leave = "leave steps and days out" if field in ("steps", "days") else "ask"
        instead = (
            f"the fewest days that keep the pace are {fewest} ({fewest * k} adjustments at "
            f"{k} a day); {leave} to get them"
        )
    else:
        instead = (
            "no schedule the service can plan keeps the pace on the readings the scales "
            "show: struts whose scales have a finer graduation move it in smaller steps"
        )
    return RateLimitError(
        f"over {cand.days} days ({n} adjustments, {k} a day) {_breach_words(breach, points, rule)}"
        f" (on the readings as printed); {instead}, or override rate_limit for an acute "
        "correction",
        field=field,
        values={
            **_breach_values(cand, points, breach),
            **({} if fewest is None else {"fewest_days": float(fewest)}),
        },
    )


def _breach_values(cand: Candidate, points: PointsOfInterest, breach: Breach) -> dict[str, float]:
    """The figures of a breach of the pace rule: its first day, the speed there and what the
    rule allows (mm/day), the point's limit (mm/day), and the schedule's days."""
    return {
        "day": float(breach.first_day),
        "speed_mm_per_day": breach.speed_mm_per_day,
        "allowed_mm_per_day": breach.allowed_mm_per_day,
        "limit_mm_per_day": float(points.limits_mm_per_day[breach.point]),
        "days": float(cand.days),
    }


def rate_override_warning(
    cand: Candidate,
    points: PointsOfInterest,
    rule: PaceRule,
    breach: Breach,
    line: StraightLineBound,
    max_days: int,
) -> tuple[str, dict[str, float]]:
    """The warning of a schedule of given steps or days whose printed readings break the
    pace rule, planned because the surgeon overrode ``rate_limit``: the breach in the words
    and figures of :func:`rate_refusal`, and the fewest days no path can beat (``line``'s
    :meth:`StraightLineBound.least_days`, named with the point whose straight line sets it;
    more than ``max_days`` or not finite: none within the limit of adjustments), a lower
    bound of what keeping the pace takes. No schedule is built for it: the surgeon has
    chosen this pace, and none is built only to word a warning.
    """
    n = cand.motion.lengths_mm.shape[0] - 1
    k = cand.adjustments_per_day
    least_days = line.least_days()
    within = least_days <= max_days
    if within:
        name = points.names[line.point]
        limit = float(points.limits_mm_per_day[line.point])
        bound = (
            f"keeping the pace would take at least {least_days:g} days ({name} is "
            f"{line.travel_mm:.1f} mm in a straight line from where it starts to where it "
            f"ends, at most {limit:g} mm a day; its path and the readings the scales show can "
            "need more)"
        )
    else:
        bound = f"keeping the pace would take more than {max_days} days of {k} adjustments"
    message = (
        f"over {cand.days} days ({n} adjustments, {k} a day) {_breach_words(breach, points, rule)}"
        f" (on the readings as printed); {bound}; planned at this pace because rate_limit is "
        "overridden for an acute correction"
    )
    values = {
        **_breach_values(cand, points, breach),
        **({"least_days": float(least_days)} if within else {}),
    }
    return message, values
