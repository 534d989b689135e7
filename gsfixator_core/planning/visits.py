"""The clinic's calendar of a correction: check-ups, strut changes and the last visit, each on
a day the clinic is open.

A plan with dates knows the weekday of every day; the clinic sees patients on some weekdays
only (``clinic_weekdays``, Monday to Friday unless the clinic says otherwise). Then:

- **Check-ups.** With a check-up every ``N`` days, the ``k``-th falls on the clinic day
  nearest the correction's day ``kN`` (counted from its first day) at or before it, and after
  the check-up before it; the readings are taken after that day's adjustments.
- **Strut changes.** A strut that leaves its size's range at adjustment ``i`` is changed, by
  the clinic, at a visit: at the latest visit on or before the day of ``i`` where the new size
  already holds the strut's length at the visit and every length up to ``i`` (it is changed
  before the visit day's first adjustment, set to the length it has then, and its scale
  sets the lengths that follow exactly as the old strut's would: the plan's poses stay those
  checked). Where no visit allows it, a visit is added on the latest clinic day that does;
  where no clinic day does, on the day the change is needed.
- **The end of the correction.** The first clinic day on or after the last adjustment's day
  is an end-of-correction visit (the readings are checked against the last row, and the
  patient stops turning after it).

Without dates the weekdays are unknown: check-ups fall on days ``N, 2N, ...``, a strut is
changed on the day it needs to be and the end-of-correction visit is the last adjustment's
day.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.planning.struts import StrutAssignment, StrutCatalogue, StrutChange

__all__ = ["MONDAY_TO_FRIDAY", "Visit", "VisitReason", "Visits", "clinic_visits"]

#: Python's weekday numbers (Monday 0) of a clinic open Monday to Friday.
MONDAY_TO_FRIDAY = frozenset(range(5))

VisitReason = Literal["checkup", "strut_change", "end_of_correction"]


@dataclass(frozen=True)
class Visit:
    """A day the patient comes to the clinic.

    Attributes
    ----------
    day : int
        The correction's day.
    date : date or None
    reasons : tuple of str
        Why, in the order ``checkup``, ``strut_change``, ``end_of_correction``.
    """

    day: int
    date: dt.date | None
    reasons: tuple[VisitReason, ...]


@dataclass(frozen=True, eq=False)
class Visits:
    """The clinic's calendar of a correction.

    Attributes
    ----------
    visits : tuple of Visit
        In day order, one per day.
    checkup_steps : ndarray of bool, shape (n + 1,)
        The last adjustment of each check-up day (where the check-up's readings are
        compared).
    struts : StrutAssignment or None
        The sizes with each strut change moved to its visit (before that day's first
        adjustment); ``None`` without a catalogue.
    """

    visits: tuple[Visit, ...]
    checkup_steps: np.ndarray
    struts: StrutAssignment | None


def _is_open(date: dt.date | None, weekdays: frozenset[int]) -> bool:
    return date is None or date.weekday() in weekdays


def _checkup_days(
    days: np.ndarray, dates: tuple[dt.date | None, ...], every: int, weekdays: frozenset[int]
) -> list[int]:
    """The check-up days: the clinic day at or before each ``kN``-th day of the correction."""
    first, last = int(days[1]), int(days[-1])
    date_of = {int(d): dates[i] for i, d in enumerate(days) if i > 0}
    chosen: list[int] = []
    target = first + every - 1
    while target <= last:
        for d in range(target, max(first, chosen[-1] + 1 if chosen else first) - 1, -1):
            if d in date_of and _is_open(date_of[d], weekdays):
                chosen.append(d)
                break
        target += every
    return chosen


def _moved(
    change: StrutChange,
    day: np.ndarray,
    visit_days: list[int],
    open_days: list[int],
    lengths: np.ndarray,
    catalogue: StrutCatalogue,
    earliest_step: int,
) -> int:
    """The step before which ``change`` is made: the first adjustment of the latest visit day
    (else clinic day) on or before the day it is needed on whose first adjustment the new size
    holds the strut's lengths from then on to the change, and not before ``earliest_step``;
    the step it is needed at if none."""
    new_index = catalogue.index_of(change.to_size)
    old_index = catalogue.index_of(change.from_size)
    new = catalogue.sizes[new_index]
    column = lengths[:, change.strut - 1]
    need_day = int(day[change.step])

    def set_mm(size: int, window: np.ndarray) -> np.ndarray:
        return catalogue.length_of_reading_mm(size, catalogue.reading_mm(size, window))

    def fits(step: int) -> bool:
        # the new size holds the lengths, and its scale sets them as the old one would have
        # (the poses, speeds and checks of the plan stay those computed)
        window = column[step - 1 : change.step]
        return (
            step >= earliest_step
            and all(new.holds(float(v)) for v in column[step - 1 : change.step + 1])
            and bool(np.allclose(set_mm(new_index, window), set_mm(old_index, window), atol=1e-9))
        )

    for candidates in (visit_days, open_days):
        for d in sorted((d for d in candidates if d <= need_day), reverse=True):
            step = int(np.flatnonzero(day == d)[0])
            if not fits(step):
                break  # earlier days hold lengths further from the new size's range
            return step
    return change.step


def _reassigned(
    struts: StrutAssignment, moves: dict[int, int], lengths: np.ndarray, catalogue: StrutCatalogue
) -> StrutAssignment:
    """The sizes with change ``k`` made before step ``moves[k]`` instead."""
    size_index = struts.size_index.copy()
    changes = list(struts.changes)
    for k, step in moves.items():
        c = changes[k]
        if step == c.step:
            continue
        new = catalogue.index_of(c.to_size)
        size_index[step : c.step, c.strut - 1] = new
        length = float(lengths[step - 1, c.strut - 1])
        changes[k] = replace(
            c,
            step=step,
            length_mm=length,
            set_reading_mm=float(catalogue.reading_mm(new, length)),
        )
    changes.sort(key=lambda c: (c.step, c.strut))
    return StrutAssignment(size_index, tuple(changes))


def clinic_visits(
    day: ArrayLike,
    dates: tuple[dt.date | None, ...],
    *,
    checkup_every_days: int | None,
    clinic_weekdays: frozenset[int],
    struts: StrutAssignment | None,
    lengths_mm: ArrayLike,
    catalogue: StrutCatalogue | None,
) -> Visits:
    """The visits of a correction (module docstring).

    Parameters
    ----------
    day : array_like of int, shape (n + 1,)
        The day of each step (step 0: day 0).
    dates : tuple of date or None, length n + 1
    checkup_every_days : int or None
    clinic_weekdays : frozenset of int
        The weekdays the clinic sees patients (Monday 0 to Sunday 6).
    struts : StrutAssignment or None
        Sizes and changes as the lengths need them (``None`` without a catalogue).
    lengths_mm : array_like, shape (n + 1, 6)
        The planned lengths, mm.
    catalogue : StrutCatalogue or None

    Returns
    -------
    Visits

    Raises
    ------
    InvalidInputError
        ``clinic_weekdays`` empty or not weekday numbers.
    """
    if not clinic_weekdays or not clinic_weekdays <= frozenset(range(7)):
        raise InvalidInputError(
            "the clinic needs at least one weekday it sees patients on", field="clinic_weekdays"
        )
    days = np.asarray(day, dtype=np.int64)
    lengths = np.asarray(lengths_mm, dtype=np.float64)
    n = days.shape[0] - 1
    weekdays = clinic_weekdays if dates[-1] is not None else frozenset(range(7))
    reasons: dict[int, list[VisitReason]] = {}
    marks = np.zeros(n + 1, dtype=bool)
    if n == 0:
        return Visits((), marks, struts)
    date_of = {int(d): dates[i] for i, d in enumerate(days) if i > 0}
    open_days = [d for d in sorted(date_of) if _is_open(date_of[d], weekdays)]
    if checkup_every_days is not None:
        for d in _checkup_days(days, dates, checkup_every_days, weekdays):
            reasons.setdefault(d, []).append("checkup")
            marks[int(np.flatnonzero(days == d)[-1])] = True
    if struts is not None and catalogue is not None:
        moves: dict[int, int] = {}
        last_change = [1] * 6  # each strut's latest change so far (step), moved
        for k, c in enumerate(struts.changes):
            step = _moved(
                c, days, sorted(reasons), open_days, lengths, catalogue, last_change[c.strut - 1]
            )
            moves[k] = step
            last_change[c.strut - 1] = step + 1
            reasons.setdefault(int(days[step]), []).append("strut_change")
        struts = _reassigned(struts, moves, lengths, catalogue)
    last = int(days[-1])
    last_date = date_of[last]
    end = next((d for d in open_days if d >= last), None)
    if end is None:  # the last adjustment's day is closed: the next open day after it
        assert last_date is not None
        end = last + next(
            k for k in range(1, 8) if (last_date + dt.timedelta(days=k)).weekday() in weekdays
        )
    reasons.setdefault(end, []).append("end_of_correction")
    order = ("checkup", "strut_change", "end_of_correction")
    visits = tuple(
        Visit(
            day=d,
            date=date_of.get(d, None if last_date is None else last_date + dt.timedelta(d - last)),
            reasons=tuple(sorted(set(r), key=order.index)),
        )
        for d, r in sorted(reasons.items())
    )
    return Visits(visits, marks, struts)
