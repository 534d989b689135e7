"""The clinic's calendar: over seeded calendars every visit falls on a clinic day, check-ups at
or before their interval, strut changes at a visit where the new size already holds the
strut, an end-of-correction visit on or after the last adjustment."""

from __future__ import annotations

import datetime as dt
import json
from importlib import resources

import numpy as np
import pytest

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.pipeline import calendar
from gsfixator_core.planning.struts import StrutCatalogue, assign_struts
from gsfixator_core.planning.visits import MONDAY_TO_FRIDAY, clinic_visits

CATALOGUE = StrutCatalogue.from_mapping(
    json.loads(
        (resources.files("gsfixator_core") / "data" / "generic_struts.json").read_text("utf-8")
    )
)


def _lengths(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """Six struts moving steadily (0.1-1 mm a day, either way, in ``k`` adjustments a day)
    from 90-300 mm: many cross a size boundary (the generic sizes overlap by 10-30 mm, ten
    days or more at these rates: a week holds a clinic day)."""
    start = rng.uniform(90.0, 300.0, 6)
    rate = rng.uniform(0.1, 1.0, 6) * rng.choice([-1.0, 1.0], 6) / k
    lengths = start + np.arange(n + 1)[:, None] * rate
    return np.clip(lengths, 61.0, 399.0)


@pytest.mark.parametrize("seed", range(200))
def test_every_visit_is_on_a_clinic_day(seed: int) -> None:
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 5))
    days = int(rng.integers(5, 120))
    n = days * k
    start = dt.date(2027, 1, 4) + dt.timedelta(days=int(rng.integers(0, 365)))
    weekdays = (
        MONDAY_TO_FRIDAY
        if seed % 3
        else frozenset(int(d) for d in rng.choice(7, int(rng.integers(1, 7)), replace=False))
    )
    every = int(rng.integers(3, 30))
    day, _, dates = calendar(n, k, start)
    lengths = _lengths(rng, n, k)
    struts = assign_struts(CATALOGUE, lengths)
    v = clinic_visits(
        day,
        dates,
        checkup_every_days=every,
        clinic_weekdays=weekdays,
        struts=struts,
        lengths_mm=lengths,
        catalogue=CATALOGUE,
    )
    visit_days = [x.day for x in v.visits]
    assert visit_days == sorted(set(visit_days))
    for x in v.visits:
        assert x.date is not None and x.date.weekday() in weekdays, (x, sorted(weekdays))
        assert x.date == start + dt.timedelta(days=x.day - 1)
    # check-ups: one per interval, at or before it, on the last adjustment of its day
    checkups = [x.day for x in v.visits if "checkup" in x.reasons]
    targets = list(range(every, days + 1, every))
    assert len(checkups) <= len(targets)
    for d in checkups:
        assert any(t - 7 < d <= t for t in targets)
    marked = sorted({int(day[i]) for i in np.flatnonzero(v.checkup_steps)})
    assert marked == checkups
    for i in np.flatnonzero(v.checkup_steps):
        assert i == n or day[i + 1] != day[i]
    # the end of the correction: the first clinic day on or after the last adjustment
    (end,) = [x for x in v.visits if "end_of_correction" in x.reasons]
    assert days <= end.day < days + 7
    assert all(
        (start + dt.timedelta(days=d - 1)).weekday() not in weekdays for d in range(days, end.day)
    )
    # strut changes: at a visit, the new size holding every length it is set to
    assert v.struts is not None
    assert len(v.struts.changes) == len(struts.changes)
    changes = {x.day for x in v.visits if "strut_change" in x.reasons}
    for c in v.struts.changes:
        assert int(day[c.step]) in changes
        assert c.step == int(np.flatnonzero(day == day[c.step])[0])  # before the day's first
    size = v.struts.size_index
    for i in range(n + 1):
        for j in range(6):
            assert CATALOGUE.sizes[size[i, j]].holds(float(lengths[i, j]))
    # the lengths the scales set are those the plan checked
    before = CATALOGUE.length_of_reading_mm(
        struts.size_index, CATALOGUE.reading_mm(struts.size_index, lengths)
    )
    after = CATALOGUE.length_of_reading_mm(size, CATALOGUE.reading_mm(size, lengths))
    np.testing.assert_allclose(after, before, atol=1e-9)


def test_check_ups_every_7_days_from_a_monday_are_fridays() -> None:
    # Day 1 is Monday 1 March 2027: day 7 is a Sunday, day 5 the Friday before it.
    day, _, dates = calendar(28, 1, dt.date(2027, 3, 1))
    v = clinic_visits(
        day,
        dates,
        checkup_every_days=7,
        clinic_weekdays=MONDAY_TO_FRIDAY,
        struts=None,
        lengths_mm=np.zeros((29, 6)),
        catalogue=None,
    )
    assert [(x.day, x.reasons) for x in v.visits] == [
        (5, ("checkup",)),
        (12, ("checkup",)),
        (19, ("checkup",)),
        (26, ("checkup",)),
        (29, ("end_of_correction",)),  # day 28 is Sunday 28 March; Monday is day 29
    ]


def test_a_strut_change_is_made_at_the_check_up_before_it() -> None:
    # Strut 1 grows 1 mm a day from 125 mm on size S (85-135): it leaves S on day 11 (136 mm);
    # M (120-200) holds it from day 0, so the change is made at the check-up of day 7 (Friday
    # 5 March is day 5 ... with day 1 on Monday 1 March, day 7 is Sunday: the check-up is
    # Friday, day 5, before its adjustment, at 129 mm).
    n = 20
    lengths = np.full((n + 1, 6), 150.0)
    lengths[:, 0] = 125.0 + np.arange(n + 1)
    day, _, dates = calendar(n, 1, dt.date(2027, 3, 1))
    struts = assign_struts(CATALOGUE, lengths, initial_sizes=("S", "M", "M", "M", "M", "M"))
    (needed,) = struts.changes
    assert needed.step == 11
    v = clinic_visits(
        day,
        dates,
        checkup_every_days=7,
        clinic_weekdays=MONDAY_TO_FRIDAY,
        struts=struts,
        lengths_mm=lengths,
        catalogue=CATALOGUE,
    )
    assert v.struts is not None
    (made,) = v.struts.changes
    assert (made.step, made.length_mm) == (5, 129.0)
    assert [(x.day, x.reasons) for x in v.visits][0] == (5, ("checkup", "strut_change"))


def test_a_clinic_needs_a_weekday() -> None:
    day, _, dates = calendar(3, 1, dt.date(2027, 3, 1))
    with pytest.raises(InvalidInputError):
        clinic_visits(
            day,
            dates,
            checkup_every_days=None,
            clinic_weekdays=frozenset(),
            struts=None,
            lengths_mm=np.zeros((4, 6)),
            catalogue=None,
        )


def test_a_change_no_clinic_day_can_hold_is_made_the_day_it_is_needed() -> None:
    # Strut 1 grows 4 mm a day from 124 mm on S (85-135): it needs M (120-200) at step 3
    # (136 mm), and M would hold it from step 0 (124 mm) on; but day 1 is Tuesday 2 March
    # 2027 and the clinic sees patients on Mondays only (day 7): no clinic day before day 3.
    n = 10
    lengths = np.full((n + 1, 6), 150.0)
    lengths[:, 0] = 124.0 + 4.0 * np.arange(n + 1)
    day, _, dates = calendar(n, 1, dt.date(2027, 3, 2))
    struts = assign_struts(CATALOGUE, lengths, initial_sizes=("S", "M", "M", "M", "M", "M"))
    assert [c.step for c in struts.changes] == [3]
    v = clinic_visits(
        day,
        dates,
        checkup_every_days=None,
        clinic_weekdays=frozenset({0}),
        struts=struts,
        lengths_mm=lengths,
        catalogue=CATALOGUE,
    )
    assert v.struts is not None and [c.step for c in v.struts.changes] == [3]
    (change, end) = v.visits
    assert (change.day, change.reasons, change.date) == (3, ("strut_change",), dt.date(2027, 3, 4))
    assert (end.day, end.reasons) == (14, ("end_of_correction",))  # Monday 15 March = 2 + 13
