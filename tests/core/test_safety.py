"""Safe by default: speeds on the set readings, checks along the path, measurements that
disagree. Expected figures come from geometry written here, not from the code under test."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from gsfixator_core import (
    CorrectionOptions,
    Frame,
    Measurements,
    RateLimitError,
    StrutCatalogue,
    StrutSize,
    plan_correction,
)
from gsfixator_core.errors import (
    BoneContactError,
    JointAngleError,
    MeasurementMismatchError,
    StrutCollisionError,
)
from gsfixator_core.planning.path_limits import PathReport, path_verdicts
from tests.core import paper

GENERIC = StrutCatalogue.from_file(
    Path(__file__).parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
)
#: The generic sizes with a 0.1 mm graduation (fine enough for four adjustments a day).
FINE = replace(
    GENERIC, sizes=tuple(replace(s, graduation_mm=0.1) for s in GENERIC.sizes), name="fine"
)
FRAME = Frame.from_triangles([170.0] * 3, [170.0] * 3)


def _case1(**kw: float) -> Measurements:
    base = dict(
        mounting_case=1,
        b_mm=150.0,
        c_L_mm=120.0,
        q_x_mm=0.0,
        q_y_mm=0.0,
        r_x_mm=0.0,
        r_y_mm=0.0,
        delta_0_deg=60.0,
        beta_AP_deg=0.0,
        beta_L_deg=0.0,
        delta_Ax_deg=0.0,
        e_x_mm=0.0,
        e_y_mm=0.0,
        e_z_mm=0.0,
        bone_diameter_mm=30.0,
    )
    base.update(kw)
    return Measurements(**base)  # type: ignore[arg-type]


def test_a_20_deg_angulation_takes_at_least_the_days_its_cortex_travel_needs() -> None:
    # The fracture ends touch (e = 0): the distal fragment turns 20 deg about its end. A point
    # of its cortex 15 mm from the axis, in the plane of the angulation, travels a chord of
    # 2 * 15 * sin(10 deg) = 5.21 mm, so at 1 mm/day it needs 6 days at least. The fragment
    # end itself does not move, which is why a limit on it alone planned this in one day.
    chord = 2 * 15.0 * math.sin(math.radians(10.0))
    s = plan_correction(
        FRAME,
        _case1(beta_AP_deg=20.0),
        CorrectionOptions(catalogue=GENERIC, count_assembly_modes=False, uncertainty_trials=0),
    )
    days = int(s.day[-1] - s.day[1] + 1)
    assert days >= math.ceil(chord / 1.0)
    # On the printed readings a single day may reach 1.5 x the limit (docs/pace.md).
    assert np.max(s.point_speed_mm_per_day) <= 1.5 + 1e-9
    with pytest.raises(RateLimitError):
        plan_correction(
            FRAME,
            _case1(beta_AP_deg=20.0),
            CorrectionOptions(steps=1, catalogue=GENERIC, count_assembly_modes=False),
        )


def test_four_adjustments_a_day_on_fine_scales_change_a_strut_every_time() -> None:
    s = plan_correction(
        FRAME,
        _case1(e_z_mm=-20.0),
        CorrectionOptions(
            adjustments_per_day=4, catalogue=FINE, count_assembly_modes=False, uncertainty_trials=0
        ),
    )
    assert s.readings_mm is not None and s.steps % 4 == 0
    changed = np.any(np.abs(np.diff(s.readings_mm, axis=0)) > 1e-9, axis=1)
    assert changed.all()


def _report(**kw: object) -> PathReport:
    base: dict[str, object] = dict(
        bone_end_separation_mm=np.array([2.0, 1.0, 0.0]),
        strut_clearance_mm=np.array([40.0, 40.0, 40.0]),
        strut_clearance_pair=np.array([[1, 3]] * 3),
        joint_angles_deg=np.full((3, 6, 2), 30.0),
        near_range_end=np.zeros((3, 6), dtype=bool),
    )
    base.update(kw)
    return PathReport(**base)  # type: ignore[arg-type]


NAMES = ["mounting (step 0)", "step 1 (day 1, adjustment 1)", "step 2 (day 2, adjustment 1)"]


def _codes(report: PathReport, overrides: frozenset[str] = frozenset()) -> list[str]:
    return [w.code for w in path_verdicts(report, GENERIC, overrides, step_names=NAMES)]


def test_bone_ends_warn_past_1_mm_and_refuse_past_3_mm_worse_than_the_ends() -> None:
    assert _codes(_report(bone_end_separation_mm=np.array([2.0, -0.9, 0.0]))) == []
    assert _codes(_report(bone_end_separation_mm=np.array([2.0, -1.5, 0.0]))) == ["bone_contact"]
    refused = _report(bone_end_separation_mm=np.array([2.0, -3.2, 0.0]))
    with pytest.raises(BoneContactError) as info:
        _codes(refused)
    assert "step 1" in info.value.reason and "straight_line" in info.value.reason
    assert _codes(refused, frozenset({"bone_contact"})) == ["bone_contact_overridden"]


def test_struts_refuse_below_their_diameter_and_warn_within_2_mm() -> None:
    d = GENERIC.diameter_mm
    assert _codes(_report(strut_clearance_mm=np.array([40.0, d + 2.1, 40.0]))) == []
    assert _codes(_report(strut_clearance_mm=np.array([40.0, d + 1.9, 40.0]))) == ["struts_close"]
    with pytest.raises(StrutCollisionError):
        _codes(_report(strut_clearance_mm=np.array([40.0, d - 0.1, 40.0])))


def test_joints_refuse_past_their_angle_and_warn_within_5_deg() -> None:
    limit = GENERIC.max_joint_angle_deg
    for angle, expected in ((limit - 5.1, []), (limit - 4.9, ["joint_angle_near_limit"])):
        angles = np.full((3, 6, 2), 30.0)
        angles[1, 2, 1] = angle
        assert _codes(_report(joint_angles_deg=angles)) == expected
    angles = np.full((3, 6, 2), 30.0)
    angles[2, 4, 0] = limit + 0.1
    with pytest.raises(JointAngleError) as info:
        _codes(_report(joint_angles_deg=angles))
    assert "strut 5" in info.value.reason and "proximal" in info.value.reason


def test_a_reading_near_its_range_end_is_flagged() -> None:
    near = np.zeros((3, 6), dtype=bool)
    near[2, 3] = True
    assert _codes(_report(near_range_end=near)) == ["strut_near_range_end"]


def test_the_range_end_flag_is_where_the_length_is_within_5_mm_of_its_size() -> None:
    sizes = (StrutSize("only", 150.0, 290.0, 100.0, 0.1, "grey"),)
    s = plan_correction(
        FRAME,
        _case1(e_z_mm=-20.0),
        CorrectionOptions(
            catalogue=StrutCatalogue("one size", sizes),
            count_assembly_modes=False,
            uncertainty_trials=0,
        ),
    )
    assert s.set_lengths_mm is not None
    expected = (s.set_lengths_mm - 150.0 < 5.0) | (290.0 - s.set_lengths_mm < 5.0)
    assert expected.any() and not expected.all()  # the lengthening ends within 5 mm of 290
    np.testing.assert_array_equal(s.path.near_range_end, expected)


def test_the_paper_example_1_path_presses_a_30_mm_bone_together_unless_overridden() -> None:
    options = CorrectionOptions(steps=10, max_rate_mm_per_day=1e3, count_assembly_modes=False)
    with pytest.raises(BoneContactError):
        plan_correction(paper.frame("example1"), paper.measurements("example1"), options)
    s = plan_correction(
        paper.frame("example1"),
        paper.measurements("example1"),
        replace(options, overrides=frozenset({"bone_contact"})),
    )
    assert "bone_contact_overridden" in {w.code for w in s.warnings}
    assert s.overrides == ("bone_contact",)


@pytest.mark.parametrize(("shift_mm", "outcome"), [(1.0, None), (3.0, "warn"), (6.0, "refuse")])
def test_a_measured_opening_that_disagrees_warns_from_2_and_refuses_past_5_mm(
    shift_mm: float, outcome: str | None
) -> None:
    # Example 2's printed opening agrees with the model within 0.1 mm (docs/paper-readings.md,
    # reading 14): moved by shift_mm along x it disagrees by about that much.
    m = paper.measurements("example2")
    shifted = replace(m, e_x_mm=float(m.e_x_mm or 0.0) + shift_mm)
    options = CorrectionOptions(
        steps=10,
        max_rate_mm_per_day=1e3,
        overrides=paper.PAPER_OVERRIDES,
        count_assembly_modes=False,
        uncertainty_trials=0,
    )
    if outcome == "refuse":
        with pytest.raises(MeasurementMismatchError) as info:
            plan_correction(paper.frame("example2"), shifted, options)
        assert info.value.values["difference_mm"] == pytest.approx(shift_mm, abs=0.2)
        s = plan_correction(
            paper.frame("example2"),
            shifted,
            replace(options, overrides=options.overrides | {"measurement_mismatch"}),
        )
        assert "measurement_mismatch_overridden" in {w.code for w in s.warnings}
        return
    s = plan_correction(paper.frame("example2"), shifted, options)
    codes = {w.code for w in s.warnings}
    assert ("fracture_opening_disagrees" in codes) == (outcome == "warn")


def test_given_steps_finer_than_the_graduation_leave_out_what_changes_nothing() -> None:
    # 2 mm of lengthening in 10 adjustments is 0.2 mm of strut each, under the 0.5 mm
    # graduation: the adjustments that would change no reading are left out of the sheet,
    # with a warning, and the correction still ends on its target readings.
    options = CorrectionOptions(
        steps=10,
        adjustments_per_day=1,
        catalogue=GENERIC,
        count_assembly_modes=False,
        uncertainty_trials=0,
    )
    s = plan_correction(FRAME, _case1(e_z_mm=-2.0), options)
    assert s.readings_mm is not None and s.planned_adjustments == 10 and s.steps < 10
    assert np.all(np.any(np.abs(np.diff(s.readings_mm, axis=0)) > 1e-9, axis=1))
    assert "fewer_adjustments_shown" in {w.code for w in s.warnings}
    np.testing.assert_allclose(s.motion.lengths_mm[-1], s.mounting.final_lengths_mm, atol=1e-9)


@pytest.mark.parametrize("side_mm", [5e-324, 1e-200])
def test_ring_sides_too_small_to_compute_are_refused_as_input(side_mm: float) -> None:
    # Their squares underflow to zero: the law of cosines would give 0/0 and a NaN ring,
    # which failed later as an internal error instead of naming the sides.
    from gsfixator_core.errors import InvalidInputError
    from gsfixator_core.geometry.frame import triangle_ring

    with pytest.raises(InvalidInputError, match="too small for a ring") as refused:
        triangle_ring([side_mm] * 3, field_name="proximal_ring_sides_mm")
    assert refused.value.field == "proximal_ring_sides_mm"
    assert triangle_ring([1e-100] * 3, field_name="x").radius_mm > 0
