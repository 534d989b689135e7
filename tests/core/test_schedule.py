"""Schedules: rate limits on the actual kinematics, the straight-line model, strut changes,
calendar and revisions."""

from __future__ import annotations

import datetime as dt
import math
from pathlib import Path

import numpy as np
import pytest

from gsfixator_core import (
    CorrectionOptions,
    PlanRefusedError,
    RateLimitError,
    RevisionStart,
    SingularConfigurationError,
    StrutCatalogue,
    StrutRangeError,
    StrutSize,
    assign_struts,
    calendar,
    plan_correction,
    solve_pose,
)
from tests.core import paper
from tests.core.random_plans import random_frame, random_measurements

GENERIC = StrutCatalogue.from_file(
    Path(__file__).parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
)


def test_calendar_numbers_days_and_slots_from_the_start_date() -> None:
    day, slot, date = calendar(7, 3, dt.date(2027, 2, 27))
    assert day.tolist() == [0, 1, 1, 1, 2, 2, 2, 3]
    assert slot.tolist() == [0, 1, 2, 3, 1, 2, 3, 1]
    # 2027 is no leap year: day 3 is the 1st of March.
    assert date == (None,) + (dt.date(2027, 2, 27),) * 3 + (dt.date(2027, 2, 28),) * 3 + (
        dt.date(2027, 3, 1),
    )


def test_straight_line_keeps_the_fracture_end_on_the_segment() -> None:
    rng = np.random.default_rng(13)
    for _ in range(30):
        case = int(rng.integers(1, 4))
        frame = random_frame(rng)
        meas = random_measurements(rng, case)
        try:
            s = plan_correction(
                frame,
                meas,
                CorrectionOptions(
                    steps=int(rng.integers(5, 60)),
                    trajectory="straight_line",
                    max_rate_mm_per_day=1e3,
                ),
            )
        except (PlanRefusedError, SingularConfigurationError):
            continue
        end = s.motion.distal_fragment_end_mm
        start, target = end[0], s.mounting.proximal_fragment_end_mm
        d = (target - start) / np.linalg.norm(target - start)
        rel = end - start
        off_line = rel - np.outer(rel @ d, d)
        assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-9
        # Constant speed along the segment.
        along = rel @ d
        np.testing.assert_allclose(np.diff(along), along[-1] / s.steps, atol=1e-9)
        assert np.max(s.deviation_from_line_mm) < 1e-9


def test_equal_strut_increments_report_their_deviation_from_the_line() -> None:
    s = plan_correction(
        paper.frame("example3"),
        paper.measurements("example3"),
        CorrectionOptions(steps=10, max_rate_mm_per_day=100.0),
    )
    end = s.motion.distal_fragment_end_mm
    a, b = end[0], end[-1]
    d = (b - a) / np.linalg.norm(b - a)
    expected = np.linalg.norm((end - a) - np.outer((end - a) @ d, d), axis=1)
    np.testing.assert_allclose(s.deviation_from_line_mm, expected, atol=1e-9)
    assert np.max(expected) > 1.0  # the paper's path bows: Table 9's KG1' are not collinear


def test_strut_change_is_planned_on_the_step_the_range_is_left() -> None:
    """A two-size catalogue whose boundary the paper's Example 2 strut 3 crosses (208.2 ->
    175.8 mm, Table 5: 20.82 -> 17.58 cm): the change falls on the first step whose length,
    computed here from eq 58, is below the long strut's minimum."""
    cat = StrutCatalogue(
        "test",
        (
            StrutSize("short", 150.0, 195.0, 100.0, 0.5, "blue"),
            StrutSize("long", 190.0, 260.0, 150.0, 0.5, "red"),
        ),
    )
    s = plan_correction(
        paper.frame("example2"),
        paper.measurements("example2"),
        CorrectionOptions(steps=10, catalogue=cat, max_rate_mm_per_day=100.0),
    )
    l0, l1 = s.mounting.initial_lengths_mm[2], s.mounting.final_lengths_mm[2]
    lengths = [l0 + i * (l1 - l0) / 10 for i in range(11)]
    first_out = next(i for i, v in enumerate(lengths) if v < 190.0)
    changes = [c for c in s.struts.changes if c.strut == 3] if s.struts else []
    assert len(changes) == 1
    assert changes[0].step == first_out
    assert (changes[0].from_size, changes[0].to_size) == ("long", "short")
    assert changes[0].set_reading_mm == pytest.approx(
        round((lengths[first_out - 1] - 100.0) / 0.5) * 0.5
    )


def test_no_strut_size_fits_is_refused_naming_the_strut_and_step() -> None:
    cat = StrutCatalogue("tiny", (StrutSize("only", 150.0, 205.0, 100.0, 1.0, "grey"),))
    with pytest.raises(StrutRangeError) as info:
        plan_correction(
            paper.frame("example2"),
            paper.measurements("example2"),
            CorrectionOptions(steps=10, catalogue=cat, max_rate_mm_per_day=100.0),
        )
    # Example 2 mounts every strut at 208.2 mm (20.82 cm in the text): strut 1 is the first.
    assert "strut 1" in info.value.reason and "208.2 mm" in info.value.reason


def test_assign_struts_keeps_a_size_while_it_holds() -> None:
    lengths = np.tile(np.linspace(130.0, 260.0, 14)[:, None], (1, 6))
    a = assign_struts(GENERIC, lengths)
    assert all(c.strut in range(1, 7) for c in a.changes)
    for j in range(6):
        for i in range(14):
            assert GENERIC.sizes[a.size_index[i, j]].holds(lengths[i, j])


def test_readings_round_to_the_graduation_and_report_the_pose_error() -> None:
    s = plan_correction(
        paper.frame("example1"),
        paper.measurements("example1"),
        CorrectionOptions(
            steps=10,
            catalogue=GENERIC,
            max_rate_mm_per_day=100.0,
            overrides=paper.PAPER_OVERRIDES,
        ),
    )
    assert (
        s.readings_mm is not None
        and s.set_lengths_mm is not None
        and s.rounding_error_mm is not None
    )
    grads = np.array([[GENERIC.sizes[i].graduation_mm for i in row] for row in s.struts.size_index])  # type: ignore[union-attr]
    np.testing.assert_allclose(np.round(s.readings_mm / grads) * grads, s.readings_mm, atol=1e-12)
    assert np.all(np.abs(s.set_lengths_mm - s.motion.lengths_mm) <= grads / 2 + 1e-9)
    # The reported error is where the rounded readings put the fracture end: recompute it.
    for i in (0, 5, 10):
        p, r = solve_pose(
            paper.frame("example1"),
            s.set_lengths_mm[i],
            s.motion.position_mm[i],
            s.motion.rotation[i],
        )
        moved = s.mounting.distal_fragment_end_mm(p, r) - s.motion.distal_fragment_end_mm[i]
        assert s.rounding_error_mm[i] == pytest.approx(float(np.linalg.norm(moved)), abs=1e-9)
    # Half a graduation on six struts of a frame with condition number ~6 moves it < 5 mm.
    assert 0.0 < np.max(s.rounding_error_mm) < 5.0


def test_fixed_steps_faster_than_the_limit_are_refused_with_the_numbers() -> None:
    # Example 3's fracture end travels at least |KG1'_0| = 75.0 mm (Table 9, step 0: -6.64,
    # 3.11, 1.58 cm); 10 steps of one a day are faster than 7 mm/day somewhere.
    with pytest.raises(RateLimitError) as info:
        plan_correction(
            paper.frame("example3"), paper.measurements("example3"), CorrectionOptions(steps=10)
        )
    assert info.value.values["speed_mm_per_day"] > 7.0
    assert info.value.values["limit_mm_per_day"] == 1.0


def test_fixed_steps_faster_than_the_limit_plan_only_when_the_surgeon_overrides() -> None:
    """Refused by default; with the ``rate_limit`` override the same schedule plans, and its
    warning carries the refusal's breach in the same words and numbers, and the fewest days
    no path can beat: each point's straight line from its start to its end at its limit (at
    most the exact motion's fewest days, and the fewest days the refusal names)."""
    frame, meas = paper.frame("example3"), paper.measurements("example3")
    with pytest.raises(RateLimitError) as info:
        plan_correction(frame, meas, CorrectionOptions(steps=10, count_assembly_modes=False))
    s = plan_correction(
        frame,
        meas,
        CorrectionOptions(
            steps=10,
            overrides=frozenset({"rate_limit", "bone_contact"}),
            count_assembly_modes=False,
        ),
    )
    (warning,) = [w for w in s.warnings if "rate" in w.code]
    assert warning.code == "rate_limit_overridden"
    breach = info.value.reason.split(" (on the readings as printed)")[0]
    assert warning.message.startswith(breach + " (on the readings as printed); keeping the pace")
    assert "rate_limit is overridden" in warning.message
    refused = dict(info.value.values)
    fewest = refused.pop("fewest_days", None)
    least = warning.values.pop("least_days")
    assert warning.values == refused
    assert f"at least {least:g} days" in warning.message
    if fewest is not None:
        assert least <= fewest
    # The bound by hand: the points' straight lines over their limits, in the plan's own
    # paths (the same start and end whatever the steps), rounded up to whole days.
    line = np.linalg.norm(s.point_paths_mm[-1] - s.point_paths_mm[0], axis=-1)
    worst = int(np.argmax(line / s.point_limit_mm_per_day))
    assert least == math.ceil(line[worst] / s.point_limit_mm_per_day[worst])
    assert f"{s.point_names[worst]} is {line[worst]:.1f} mm in a straight line" in warning.message
    unpaced = plan_correction(
        frame,
        meas,
        CorrectionOptions(
            overrides=frozenset({"rate_limit", "bone_contact"}), count_assembly_modes=False
        ),
    )
    assert unpaced.exact_days is not None and least <= unpaced.exact_days
    assert s.overrides == ("bone_contact", "rate_limit")


def test_real_assembly_modes_are_counted_for_3_3_frames_only() -> None:
    rng = np.random.default_rng(29)
    options = CorrectionOptions(steps=6, max_rate_mm_per_day=100.0)
    for six_six in (False, True):
        while True:
            try:
                s = plan_correction(
                    random_frame(rng, six_six=six_six),
                    random_measurements(rng, 2, six_six=six_six),
                    options,
                )
                break
            except (PlanRefusedError, SingularConfigurationError):
                continue
        assert len(s.real_assembly_modes) == 7
        if six_six:
            assert s.real_assembly_modes == (None,) * 7
        else:
            assert all(isinstance(v, int) and v >= 2 and v % 2 == 0 for v in s.real_assembly_modes)
    uncounted = plan_correction(
        paper.frame("example2"),
        paper.measurements("example2"),
        CorrectionOptions(steps=6, max_rate_mm_per_day=100.0, count_assembly_modes=False),
    )
    assert uncounted.real_assembly_modes == (None,) * 7


def test_revision_continues_exactly_from_its_parent() -> None:
    """Example 1 corrects to the neutral position; a case 2 revision measured there (Example
    2's measurements, h_0 = b + c of the parent) starts from the parent's last readings and
    continues its calendar."""
    parent = plan_correction(
        paper.frame("example1"),
        paper.measurements("example1"),
        CorrectionOptions(
            catalogue=GENERIC,
            start_date=dt.date(2027, 3, 1),
            max_rate_mm_per_day=3.0,
            overrides=paper.PAPER_OVERRIDES,
        ),
    )
    assert parent.set_lengths_mm is not None and parent.struts is not None
    last = parent.steps
    start = RevisionStart(
        lengths_mm=tuple(float(v) for v in parent.set_lengths_mm[last]),
        strut_sizes=tuple(GENERIC.sizes[i].name for i in parent.struts.size_index[last]),
        last_day=int(parent.day[last]),
        last_date=parent.date[last],
    )
    m2 = paper.measurements("example2")
    from dataclasses import replace

    # The parent ends with the ring at z = b + c and the bone and ring offsets of Example 1.
    revision_meas = replace(m2, h_0_mm=float(parent.mounting.final_position_mm[2]))
    child = plan_correction(
        paper.frame("example2"),
        revision_meas,
        CorrectionOptions(
            catalogue=GENERIC,
            revision_of=start,
            max_rate_mm_per_day=3.0,
            overrides=paper.PAPER_OVERRIDES,
        ),
    )
    assert (
        child.set_lengths_mm is not None
        and child.readings_mm is not None
        and parent.readings_mm is not None
    )
    np.testing.assert_array_equal(child.readings_mm[0], parent.readings_mm[last])
    np.testing.assert_allclose(child.motion.lengths_mm[0], start.lengths_mm, atol=0)
    assert child.day[1] == parent.day[last] + 1
    assert child.date[1] == parent.date[last] + dt.timedelta(days=1)  # type: ignore[operator]
    # The child starts where the parent's rounded settings hold the ring (direct kinematics).
    np.testing.assert_allclose(
        child.motion.position_mm[0], parent.motion.position_mm[last], atol=3.0
    )


def test_revision_that_does_not_fit_its_parent_is_refused() -> None:
    parent = plan_correction(
        paper.frame("example1"),
        paper.measurements("example1"),
        CorrectionOptions(
            catalogue=GENERIC, max_rate_mm_per_day=3.0, overrides=paper.PAPER_OVERRIDES
        ),
    )
    assert parent.set_lengths_mm is not None and parent.struts is not None
    start = RevisionStart(
        tuple(float(v) for v in parent.set_lengths_mm[-1]),
        tuple(GENERIC.sizes[i].name for i in parent.struts.size_index[-1]),
        int(parent.day[-1]),
        None,
    )
    # Example 2 as printed mounts at h_0 = 200 mm, the parent ends at b + c = 200 mm too, but
    # 60 mm off to the side the ring would not be where the struts hold it.
    from dataclasses import replace

    far = replace(paper.measurements("example2"), h_0_mm=260.0)
    with pytest.raises(PlanRefusedError) as info:
        plan_correction(
            paper.frame("example2"), far, CorrectionOptions(catalogue=GENERIC, revision_of=start)
        )
    assert info.value.field == "revision_start"


def test_a_vanishing_rate_limit_is_refused_not_overflowed() -> None:
    """Fuzzing found max_rate_mm_per_day = 5e-324 (the smallest positive float) made the day
    count infinite; it must be the clear refusal of a schedule longer than allowed."""
    with pytest.raises(RateLimitError) as info:
        plan_correction(
            paper.frame("example1"),
            paper.measurements("example1"),
            CorrectionOptions(max_rate_mm_per_day=5e-324, max_steps=1000),
        )
    assert info.value.values["max_days"] == 1000.0
