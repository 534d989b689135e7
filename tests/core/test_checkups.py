"""Check-up findings: each slip built by perturbing one or two struts is named for the right
strut and no other, with its size; half a graduation off is off plan."""

from __future__ import annotations

import numpy as np
import pytest

from gsfixator_core.checks.checkups import strut_findings

GRAD = 0.5
#: Four rows of a plan (step 0 first): every strut but 4 moves by one graduation or more at
#: each adjustment, strut 4 not at all.
CHANGE = np.array([0.5, -0.5, 1.0, 0.0, 0.5, -1.0])
HISTORY = np.array([40.0, 52.5, 61.0, 45.5, 70.0, 38.0]) + np.arange(4)[:, None] * CHANGE
PLANNED = HISTORY[-1]
BEFORE = HISTORY[-2]


def test_the_prescribed_readings_are_on_plan() -> None:
    found = strut_findings(PLANNED, HISTORY, GRAD)
    assert [f.off_plan for f in found] == [False] * 6
    assert [f.cause for f in found] == [None] * 6


def test_half_a_graduation_off_is_off_plan_and_less_is_not() -> None:
    found = strut_findings(PLANNED + [0.25, -0.24, 0, 0, 0, 0], HISTORY, GRAD)
    assert [f.off_plan for f in found] == [True, False, False, False, False, False]


#: (cause, the reading that slip gives on strut i, missed adjustments), each one graduation
#: (0.5 mm) from the prescribed reading on struts 1, 2 and 5 (which move 0.5 mm an adjustment):
#: not turned -> the row before; the wrong way -> before - change = planned - 2 change (two
#: graduations: the wrong way is the last adjustment undone and done backwards); twice ->
#: planned + change.
SLIPS = [
    ("not_turned", lambda i: BEFORE[i], 1),
    ("turned_wrong_way", lambda i: BEFORE[i] - CHANGE[i], None),
    ("turned_twice", lambda i: PLANNED[i] + CHANGE[i], None),
]


@pytest.mark.parametrize("strut", [0, 1, 2, 4, 5])
@pytest.mark.parametrize(("cause", "reading", "missed"), SLIPS)
def test_each_slip_is_named_for_its_strut_only(
    strut: int, cause: str, reading: object, missed: int | None
) -> None:
    readings = PLANNED.copy()
    readings[strut] = reading(strut)  # type: ignore[operator]
    found = strut_findings(readings, HISTORY, GRAD)
    for f in found:
        if f.strut == strut + 1:
            assert f.off_plan and f.cause == cause and f.missed_adjustments == missed
            assert f.difference_mm == pytest.approx(readings[strut] - PLANNED[strut])
        else:
            assert not f.off_plan and f.cause is None


def test_not_turned_for_three_adjustments_is_named_with_its_count() -> None:
    readings = PLANNED.copy()
    readings[2] = HISTORY[0, 2]  # strut 3 still at step 0: 3 x 1.0 mm short
    found = strut_findings(readings, HISTORY, GRAD)
    assert [(f.strut, f.cause, f.missed_adjustments) for f in found if f.off_plan] == [
        (3, "not_turned", 3)
    ]


def test_two_exchanged_struts_name_each_other() -> None:
    readings = PLANNED.copy()
    readings[[1, 4]] = readings[[4, 1]]
    found = strut_findings(readings, HISTORY, GRAD)
    assert [(f.strut, f.cause, f.exchanged_with) for f in found if f.off_plan] == [
        (2, "exchanged", 5),
        (5, "exchanged", 2),
    ]


def test_struts_one_graduation_apart_exchanged_are_found() -> None:
    history = HISTORY.copy()
    history[-1, 3] = history[-1, 0] + GRAD  # struts 1 and 4 prescribed one graduation apart
    readings = history[-1].copy()
    readings[[0, 3]] = readings[[3, 0]]
    found = strut_findings(readings, history, GRAD)
    assert [(f.strut, f.cause, f.exchanged_with) for f in found if f.off_plan] == [
        (1, "exchanged", 4),
        (4, "exchanged", 1),
    ]


def test_an_unexplained_reading_is_off_plan_without_a_cause() -> None:
    readings = PLANNED.copy()
    readings[2] += 7.0
    found = strut_findings(readings, HISTORY, GRAD)
    assert found[2].off_plan and found[2].cause is None
    # A strut the plan did not move cannot have been "not turned".
    readings = PLANNED.copy()
    readings[3] += 3.0
    assert strut_findings(readings, HISTORY, GRAD)[3].cause is None


def test_rows_before_a_size_change_are_not_compared() -> None:
    sizes = np.zeros(HISTORY.shape, dtype=int)
    sizes[-1, 2] = 1  # strut 3 changed size at the last adjustment
    readings = PLANNED.copy()
    readings[2] = BEFORE[2]  # the reading of the old strut's scale
    found = strut_findings(readings, HISTORY, GRAD, sizes)
    assert found[2].off_plan and found[2].cause is None
