"""The pace the surgeon prescribes (docs/pace.md): days from the exact path, the rule on the
printed readings, days added one at a time, a given duration.

Every check of the rule is recomputed here from the printed readings by direct kinematics
(one pose at a time, ``solve_pose`` of ``set_lengths_mm`` from the planned pose), the points
placed by the fragment geometry written here, never from the planner's own speeds.
"""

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
    PlanRefusedError,
    PlanResult,
    PointOfInterest,
    RateLimitError,
    SingularConfigurationError,
    StrutCatalogue,
    plan_correction,
    solve_pose,
)
from gsfixator_core.inputs.anatomy import ClinicalDeformity, PaperDeformity, paper_deformity
from gsfixator_core.planning.options import PaceRule
from gsfixator_core.planning.pace import pace_of
from tests.core import paper
from tests.core.random_plans import random_frame, random_measurements

GENERIC = StrutCatalogue.from_file(
    Path(__file__).parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
)
RULE = PaceRule()
RING_170 = Frame.from_triangles([170.0] * 3, [170.0] * 3)
#: The eight cortex points of a 30 mm bone: every 45 deg from u', 15 mm from the axis.
CORTEX = [
    np.array([15.0 * math.cos(math.radians(45 * k)), 15.0 * math.sin(math.radians(45 * k)), 0.0])
    for k in range(8)
]


def _case1(p: PaperDeformity, **mounting: float) -> Measurements:
    """Mounting case 1 with the six deformity measurements ``p`` and a 30 mm bone; ``mounting``
    gives b_mm, c_L_mm and delta_0_deg (the ring offsets are zero)."""
    return Measurements(
        mounting_case=1,
        q_x_mm=0.0,
        q_y_mm=0.0,
        r_x_mm=0.0,
        r_y_mm=0.0,
        beta_AP_deg=p.beta_AP_deg,
        beta_L_deg=p.beta_L_deg,
        delta_Ax_deg=p.delta_Ax_deg,
        e_x_mm=p.e_x_mm,
        e_y_mm=p.e_y_mm,
        e_z_mm=p.e_z_mm,
        bone_diameter_mm=30.0,
        **mounting,  # type: ignore[arg-type]
    )


def _tibia(**deformity: float) -> Measurements:
    """The README's right tibia mounting (case 1, b 120 mm, c_L 90 mm, rings parallel and
    centred, A1 anterior) with a deformity in clinical words."""
    p = paper_deformity(ClinicalDeformity(side="right", a1_angle_deg=0.0, **deformity))  # type: ignore[arg-type]
    return _case1(p, b_mm=120.0, c_L_mm=90.0, delta_0_deg=0.0)


def _options(**kw: object) -> CorrectionOptions:
    base: dict[str, object] = dict(catalogue=GENERIC, count_assembly_modes=False)
    base["uncertainty_trials"] = 0
    base.update(kw)
    return CorrectionOptions(**base)  # type: ignore[arg-type]


def _printed_points(frame: Frame, s: PlanResult, local: list[np.ndarray]) -> np.ndarray:
    """The points ``local`` (distal fragment frame) at every step, in the poses the printed
    readings set, shape (n + 1, P, 3)."""
    assert s.set_lengths_mm is not None
    m = s.mounting
    xs = []
    for i in range(s.steps + 1):
        p, r = solve_pose(frame, s.set_lengths_mm[i], s.motion.position_mm[i], s.motion.rotation[i])
        bone = r @ m.ring_in_bone.T
        end = p + r @ m.bone_offset_mm - m.distal_fragment_length_mm * bone[:, 2]
        xs.append([end + bone @ x for x in local])
    return np.array(xs)


def _assert_pace(
    frame: Frame, s: PlanResult, limits: list[float], own: list[bool], extra: list[np.ndarray]
) -> None:
    """The pace rule on the printed readings: no day above 1.5 x (1.25 x for a structure
    with its own limit), no three days above 1.1 x (1.0 x) on average, the whole mean (three
    days at a time) within the limit; and the plan reports the worst day and three days."""
    x = _printed_points(frame, s, [np.zeros(3), *CORTEX, *extra])
    first, days = int(s.day[1]), s.days
    # where each calendar day leaves every point (a day without adjustment: the day before)
    ends = [x[0]]
    for d in range(first, first + days):
        on_or_before = [i for i in range(1, s.steps + 1) if s.day[i] <= d]
        ends.append(x[max(on_or_before)] if on_or_before else x[0])
    e = np.array(ends)
    lim = np.array(limits)
    day_factor = np.where(own, 1.25, 1.5)
    window_factor = np.where(own, 1.0, 1.1)
    daily = np.linalg.norm(np.diff(e, axis=0), axis=-1)
    assert np.all(daily <= day_factor * lim * (1 + 1e-6)), (daily.max(axis=0), lim)
    w = min(3, days)
    window = np.array([np.linalg.norm(e[d + w] - e[d], axis=-1) / w for d in range(days - w + 1)])
    assert np.all(window <= window_factor * lim * (1 + 1e-6)), (window.max(axis=0), lim)
    cuts = [*range(0, days, w), days]
    mean = (
        sum(np.linalg.norm(e[b] - e[a], axis=-1) for a, b in zip(cuts[:-1], cuts[1:], strict=True))
        / days
    )
    assert np.all(mean <= lim * (1 + 1e-6)), (mean, lim)
    np.testing.assert_allclose(s.point_worst_window_mean_mm_per_day, window.max(axis=0), rtol=1e-6)
    np.testing.assert_allclose(s.point_mean_mm_per_day, mean, rtol=1e-6)


def test_pace_of_a_hand_made_path() -> None:
    # One point on x: days 1..4 end at 1, 3, 3 (no adjustment on day 3), 4 mm. Days travel
    # 1, 2, 0, 1; the three-day runs 3/3 = 1.0 and 2/3; the whole mean in runs of three:
    # (3 + 1) / 4.
    x = np.array([0.0, 0.5, 1.0, 3.0, 4.0])
    paths = np.stack([x, np.zeros(5), np.zeros(5)], axis=1)[:, None, :]
    pace = pace_of(paths, np.array([0, 1, 1, 2, 4]), 1, 4, 3)
    np.testing.assert_allclose(pace.day_speed_mm_per_day[:, 0], [1.0, 2.0, 0.0, 1.0])
    assert pace.worst_day_mm_per_day[0] == pytest.approx(2.0) and pace.worst_day[0] == 2
    assert pace.worst_window_mean_mm_per_day[0] == pytest.approx(1.0)
    assert pace.mean_mm_per_day[0] == pytest.approx(1.0)


@pytest.mark.parametrize("trajectory", ["equal_strut_increments", "straight_line"])
def test_random_plans_keep_the_pace_on_the_printed_readings(trajectory: str) -> None:
    rng = np.random.default_rng(11 if trajectory == "straight_line" else 12)
    planned = 0
    for _ in range(30):
        case = int(rng.integers(1, 4))
        frame = random_frame(rng)
        meas = random_measurements(rng, case)
        k = int(rng.integers(1, 3))
        points = tuple(
            PointOfInterest(f"p{j}", tuple(rng.uniform(-40, 40, 3)), float(rng.uniform(1.0, 3.0)))
            for j in range(int(rng.integers(0, 3)))
        )
        rate = float(rng.uniform(1.0, 3.0))
        options = _options(
            max_rate_mm_per_day=rate,
            adjustments_per_day=k,
            trajectory=trajectory,
            structures_at_risk=points,
            overrides=frozenset({"bone_contact", "measurement_mismatch"}),
        )
        try:
            s = plan_correction(frame, meas, options)
        except (PlanRefusedError, SingularConfigurationError):
            continue
        planned += 1
        _assert_pace(
            frame,
            s,
            [rate] * 9 + [p.max_rate_mm_per_day for p in points],  # type: ignore[misc]
            [False] * 9 + [True] * len(points),
            [np.array(p.position_mm) for p in points],
        )
        # The days come from the exact path: one day fewer breaks a limit on it.
        assert s.exact_days is not None and s.exact_days <= s.days
        assert s.days <= s.exact_days + RULE.most_added_days(s.exact_days)
        if s.exact_days > 1:
            fewer = plan_correction(
                frame,
                meas,
                replace(
                    options,
                    catalogue=None,
                    days=s.exact_days - 1,
                    overrides=options.overrides | {"rate_limit"},
                ),
            )
            assert np.max(fewer.point_speed_mm_per_day / fewer.point_limit_mm_per_day) > 1.0
    assert planned >= 12


def test_a_20_mm_lengthening_plans_in_about_21_days_at_1_mm_a_day() -> None:
    # The fragment end must travel 20 mm: at 1 mm/day at least 20 days.
    s = plan_correction(RING_170, _tibia(short_mm=20.0), _options())
    assert s.exact_days is not None
    assert 20 <= s.days <= 1.15 * s.exact_days + 1 and s.days <= 22
    _assert_pace(RING_170, s, [1.0] * 9, [False] * 9, [])
    assert "premature_consolidation_risk" not in {w.code for w in s.warnings}


def test_the_readme_tibia_plans_in_at_most_23_days() -> None:
    # 10 deg varus, 5 deg procurvatum, 15 mm short: the 15 mm alone needs 15 days.
    s = plan_correction(
        RING_170, _tibia(varus_deg=10.0, procurvatum_deg=5.0, short_mm=15.0), _options()
    )
    assert s.exact_days is not None
    assert 15 <= s.days <= min(23, 1.15 * s.exact_days + 1)
    _assert_pace(RING_170, s, [1.0] * 9, [False] * 9, [])


def test_half_a_millimetre_a_day_twice_a_day_plans_a_lengthening() -> None:
    # 20 mm at 0.5 mm/day: at least 40 days, two adjustments on most of them.
    s = plan_correction(
        RING_170, _tibia(short_mm=20.0), _options(max_rate_mm_per_day=0.5, adjustments_per_day=2)
    )
    assert s.exact_days is not None and 40 <= s.days <= 1.15 * s.exact_days + 1
    _assert_pace(RING_170, s, [0.5] * 9, [False] * 9, [])


def test_four_a_day_on_half_millimetre_scales_plans_the_adjustments_the_scales_show() -> None:
    # 20 mm in about 21 days is about 1 mm of strut a day: a quarter of it is under the
    # 0.5 mm graduation, so about every other adjustment would change nothing: the sheet
    # keeps the others, and says so.
    s = plan_correction(RING_170, _tibia(short_mm=20.0), _options(adjustments_per_day=4))
    assert s.readings_mm is not None
    assert np.all(np.any(np.abs(np.diff(s.readings_mm, axis=0)) > 1e-9, axis=1))
    assert s.planned_adjustments == 4 * s.days > s.steps
    shown = {w.code: w for w in s.warnings}["fewer_adjustments_shown"]
    assert shown.values["adjustments"] == s.steps
    # Slots count the adjustments kept on each day, 1, 2, ...
    for i in range(2, s.steps + 1):
        assert s.slot[i] == (s.slot[i - 1] + 1 if s.day[i] == s.day[i - 1] else 1)
    _assert_pace(RING_170, s, [1.0] * 9, [False] * 9, [])


def test_a_structure_with_its_own_limit_keeps_the_tighter_rule() -> None:
    nerve = PointOfInterest("peroneal nerve", (20.0, -15.0, 30.0), 0.8)
    s = plan_correction(
        RING_170,
        _tibia(varus_deg=10.0, short_mm=10.0),
        _options(structures_at_risk=(nerve,)),
    )
    _assert_pace(
        RING_170, s, [1.0] * 9 + [0.8], [False] * 9 + [True], [np.array(nerve.position_mm)]
    )


_CASES = [(side, a1) for side in ("right", "left") for a1 in (0.0, 90.0, 180.0, -90.0)]
_DEFORMITIES: list[dict[str, float]] = [
    {"varus_deg": 12.0},
    {"varus_deg": -12.0},
    {"procurvatum_deg": 8.0},
    {"procurvatum_deg": -8.0},
    {"medial_translation_mm": 5.0},
    {"medial_translation_mm": -5.0},
    {"anterior_translation_mm": 5.0},
    {"anterior_translation_mm": -5.0},
    {"short_mm": 20.0},
    {"internal_rotation_deg": 10.0},
    {"internal_rotation_deg": -15.0, "medial_translation_mm": -10.0},
    {"varus_deg": 10.0, "procurvatum_deg": 5.0, "short_mm": 15.0},
]


def test_every_clinical_request_of_the_anatomy_tests_plans_without_an_override() -> None:
    # The anatomy tests' mounting (b 150, c_L 120, rings turned 60 deg) on 170 mm rings, every
    # side and A1 direction: 96 requests, the 5 mm translations among them.
    for side, a1 in _CASES:
        for d in _DEFORMITIES:
            p = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, **d))  # type: ignore[arg-type]
            m = _case1(p, b_mm=150.0, c_L_mm=120.0, delta_0_deg=60.0)
            s = plan_correction(RING_170, m, _options())
            assert s.overrides == ()
            assert s.exact_days is not None
            assert s.days <= s.exact_days + RULE.most_added_days(s.exact_days), (side, a1, d)


def test_a_given_duration_plans_in_those_days_and_too_few_are_refused_with_what_works() -> None:
    s = plan_correction(RING_170, _tibia(short_mm=20.0), _options(days=21))
    assert s.days == 21 and s.steps == 21
    _assert_pace(RING_170, s, [1.0] * 9, [False] * 9, [])
    # 20 mm in 10 days is 2 mm/day on average: refused, naming the fewest days that work.
    with pytest.raises(RateLimitError) as info:
        plan_correction(RING_170, _tibia(short_mm=20.0), _options(days=10))
    assert info.value.field == "days"
    fewest = int(info.value.values["fewest_days"])
    assert 20 <= fewest <= 22
    assert plan_correction(RING_170, _tibia(short_mm=20.0), _options(days=fewest)).days == fewest
    # With the override it plans in 10 days, recorded.
    s = plan_correction(
        RING_170, _tibia(short_mm=20.0), _options(days=10, overrides=frozenset({"rate_limit"}))
    )
    assert s.days == 10 and "rate_limit_overridden" in {w.code for w in s.warnings}


def test_days_and_steps_together_are_refused_naming_days() -> None:
    from gsfixator_core.errors import InvalidInputError

    with pytest.raises(InvalidInputError) as info:
        plan_correction(RING_170, _tibia(short_mm=20.0), _options(days=21, steps=21))
    assert info.value.field == "days"


def test_a_slow_lengthening_warns_of_premature_consolidation() -> None:
    # 20 mm over 40 days is 0.5 mm/day at the regenerate, under 0.75 x 1 mm/day.
    s = plan_correction(RING_170, _tibia(short_mm=20.0), _options(days=40))
    risk = {w.code: w for w in s.warnings}["premature_consolidation_risk"]
    assert risk.values["mean_mm_per_day"] == pytest.approx(20.0 / 40.0, rel=0.05)


def test_the_rate_limit_override_without_steps_plans_the_exact_days() -> None:
    # Paper Example 2 on its 100 mm rings at 1 mm/day: whatever the readings do, the override
    # plans the days the exact path needs, and a refusal never names an override that does
    # nothing.
    frame, meas = paper.frame("example2"), paper.measurements("example2")
    overrides = frozenset({"rate_limit", "bone_contact", "measurement_mismatch"})
    s = plan_correction(frame, meas, _options(overrides=overrides))
    assert s.exact_days is not None and s.exact_days <= s.days
    exact = plan_correction(frame, meas, _options(catalogue=None, overrides=overrides))
    assert exact.days == s.exact_days
