"""Plans that start from the strut readings as mounted: step 0 is the readings, the pose they
hold is the assembly mode nearest the radiographic one, and readings that disagree with the
radiographs are warned about or refused (gsfixator_core.planning.frame_state)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gsfixator_core import (
    CorrectionOptions,
    FrameState,
    InvalidInputError,
    MountingMismatchError,
    PlanRefusedError,
    SingularConfigurationError,
    StrutCatalogue,
    mounting_solution,
    plan_correction,
)
from gsfixator_core.planning.frame_state import (
    MODE_NEAR_MM,
    MOUNTING_LIMIT_MM,
    MOUNTING_WARNING_MM,
    readings_lengths_mm,
)
from tests.core import paper
from tests.core.random_plans import random_frame, random_measurements

#: One strut size long enough for every strut of the paper's examples (176-231 mm), its
#: scale reading the length minus 100 mm, graduated so finely (1e-7 mm) that the readings
#: of the paper's lengths are those lengths to 5e-8 mm.
FINE = StrutCatalogue.from_mapping(
    {
        "name": "fine",
        "sizes": [
            {
                "name": "A",
                "min_length_mm": 100.0,
                "max_length_mm": 400.0,
                "reading_offset_mm": 100.0,
                "graduation_mm": 1e-7,
                "colour": "red",
            }
        ],
    }
)
STEPS = 10


def readings_of(lengths_mm: np.ndarray) -> FrameState:
    """The frame state whose readings set ``lengths_mm`` (to the graduation)."""
    readings = FINE.reading_mm(np.zeros(6, dtype=int), lengths_mm)
    return FrameState(("A",) * 6, tuple(float(v) for v in readings))


def options(state: FrameState, *, overrides: frozenset[str] = frozenset()) -> CorrectionOptions:
    return replace(
        paper.options(STEPS),
        catalogue=FINE,
        frame_state=state,
        overrides=paper.PAPER_OVERRIDES | overrides,
        uncertainty_trials=0,
    )


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_readings_of_the_papers_mounting_lengths_give_the_papers_plan(example: str) -> None:
    """The paper's initial lengths (text of Section 4) as read: the final lengths are the
    paper's, step 0 is the readings, and readings and radiographs agree to 1e-6 mm."""
    frame, m = paper.frame(example), paper.measurements(example)
    mounting = mounting_solution(frame, m)
    state = readings_of(mounting.initial_lengths_mm)
    result = plan_correction(frame, m, options(state))
    _, final_cm = paper.text_lengths_cm(example)
    np.testing.assert_allclose(
        result.motion.lengths_mm[-1], np.array(final_cm) * paper.CM, atol=paper.TOLERANCE_MM
    )
    np.testing.assert_allclose(
        result.motion.lengths_mm,
        np.array(paper.step_lengths_cm(example)) * paper.CM,
        atol=paper.TOLERANCE_MM,
    )
    assert result.readings_mm is not None
    np.testing.assert_array_equal(result.readings_mm[0], state.strut_readings_mm)
    c = result.mounting_consistency
    assert c is not None
    assert c.distance_mm < 1e-6
    assert c.angle_deg < 1e-6
    assert not {w.code for w in result.warnings} & {
        "mounting_differs",
        "mounting_mismatch_overridden",
    }


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_the_implied_deformity_of_agreeing_readings_is_the_measured_one(example: str) -> None:
    """With readings that agree, the implied angles and axial rotation are the measured
    ones; the opening is the measured one in case 1 and the model's step-0 opening in cases 2
    and 3 (whose measured opening is a consistency check, docs/paper-readings.md, reading 14)."""
    frame, m = paper.frame(example), paper.measurements(example)
    mounting = mounting_solution(frame, m)
    result = plan_correction(frame, m, options(readings_of(mounting.initial_lengths_mm)))
    assert result.mounting_consistency is not None
    d = result.mounting_consistency.implied_deformity
    assert d.beta_AP_deg == pytest.approx(m.beta_AP_deg, abs=1e-6)
    assert d.beta_L_deg == pytest.approx(m.beta_L_deg, abs=1e-6)
    assert d.delta_Ax_deg == pytest.approx(m.delta_Ax_deg, abs=1e-6)
    opening = [d.e_x_mm, d.e_y_mm, d.e_z_mm]
    np.testing.assert_allclose(opening, result.motion.fracture_opening_mm[0], atol=1e-9)
    if m.mounting_case == 1:
        np.testing.assert_allclose(opening, [m.e_x_mm, m.e_y_mm, m.e_z_mm], atol=1e-5)


def test_case_1_measurements_of_the_implied_deformity_mount_the_ring_where_the_readings_do() -> (
    None
):
    """Case 1 inverted exactly: the implied six, with c_L re-projected for the same c
    (eq 10), put the ring where the readings hold it."""
    frame, m = paper.frame("example1"), paper.measurements("example1")
    mounting = mounting_solution(frame, m)
    lengths = mounting.initial_lengths_mm + np.array([0.0, 0.0, 1.5, 0.0, -1.0, 0.0])
    result = plan_correction(
        frame, m, options(readings_of(lengths), overrides=frozenset({"measurement_mismatch"}))
    )
    c = result.mounting_consistency
    assert c is not None and c.distance_mm > 0.5
    d = c.implied_deformity
    axis = mounting.distal_bone_rotation(c.rotation)[:, 2]
    again = replace(
        m,
        beta_AP_deg=d.beta_AP_deg,
        beta_L_deg=d.beta_L_deg,
        delta_Ax_deg=d.delta_Ax_deg,
        e_x_mm=d.e_x_mm,
        e_y_mm=d.e_y_mm,
        e_z_mm=d.e_z_mm,
        c_L_mm=mounting.distal_fragment_length_mm * float(np.hypot(axis[1], axis[2])),
    )
    back = mounting_solution(frame, again)
    np.testing.assert_allclose(back.initial_position_mm, c.position_mm, atol=1e-9)
    np.testing.assert_allclose(back.initial_rotation, c.rotation, atol=1e-12)
    np.testing.assert_allclose(back.initial_lengths_mm, lengths, atol=1e-6)


@pytest.mark.parametrize("example", paper.EXAMPLES)
@pytest.mark.parametrize("strut", [0, 3])
def test_a_reading_6_mm_off_is_refused_or_planned_from_the_readings_when_overridden(
    example: str, strut: int
) -> None:
    frame, m = paper.frame(example), paper.measurements(example)
    mounting = mounting_solution(frame, m)
    lengths = mounting.initial_lengths_mm.copy()
    lengths[strut] += 6.0
    state = readings_of(lengths)
    try:
        result = plan_correction(frame, m, options(state))
    except MountingMismatchError as exc:
        assert exc.code == "mounting_mismatch"
        assert exc.field == "frame_state"
        assert exc.values["distance_mm"] > MOUNTING_LIMIT_MM or exc.values["angle_deg"] > 3.0
        # both poses are in the refusal
        assert {"readings_ring_centre_z_mm", "radiographic_ring_centre_z_mm"} <= set(exc.values)
    else:
        assert result.mounting_consistency is not None
        assert result.mounting_consistency.distance_mm > MOUNTING_WARNING_MM
        assert "mounting_differs" in {w.code for w in result.warnings}
    try:
        result = plan_correction(
            frame, m, options(state, overrides=frozenset({"measurement_mismatch"}))
        )
    except (PlanRefusedError, SingularConfigurationError) as exc:
        # Another check may refuse the correction from there; never the readings.
        assert not isinstance(exc, MountingMismatchError)
        return
    assert result.readings_mm is not None
    np.testing.assert_array_equal(result.readings_mm[0], state.strut_readings_mm)
    np.testing.assert_allclose(result.motion.lengths_mm[0], lengths, atol=1e-6)
    codes = {w.code for w in result.warnings}
    assert codes & {"mounting_differs", "mounting_mismatch_overridden"}
    # The correction still ends where the radiographs put the target.
    np.testing.assert_allclose(result.motion.lengths_mm[-1], mounting.final_lengths_mm, atol=0)
    np.testing.assert_allclose(result.motion.fracture_opening_mm[-1], 0.0, atol=1e-9)


def test_a_small_disagreement_warns_and_plans_from_the_readings() -> None:
    frame, m = paper.frame("example2"), paper.measurements("example2")
    mounting = mounting_solution(frame, m)
    lengths = mounting.initial_lengths_mm + 2.5  # the ring 2.5 mm higher, about
    result = plan_correction(frame, m, options(readings_of(lengths)))
    c = result.mounting_consistency
    assert c is not None
    assert MOUNTING_WARNING_MM < c.distance_mm < MOUNTING_LIMIT_MM
    assert "mounting_differs" in {w.code for w in result.warnings}
    np.testing.assert_allclose(result.motion.position_mm[0], c.position_mm, atol=0)


@pytest.mark.parametrize(
    "overrides", [frozenset(), frozenset({"measurement_mismatch"})], ids=["plain", "overridden"]
)
def test_readings_no_pose_near_the_radiographs_satisfies_are_refused_whatever_is_overridden(
    overrides: frozenset[str],
) -> None:
    frame, m = paper.frame("example2"), paper.measurements("example2")
    mounting = mounting_solution(frame, m)
    # 40 mm longer struts hold the ring some 40 mm higher: a pose, but not this mounting.
    with pytest.raises(MountingMismatchError) as info:
        plan_correction(
            frame, m, options(readings_of(mounting.initial_lengths_mm + 40.0), overrides=overrides)
        )
    assert info.value.values["distance_mm"] > MODE_NEAR_MM
    assert "readings_ring_centre_z_mm" in info.value.values
    # Struts no pose has at all: one far longer than the others can follow.
    lengths = mounting.initial_lengths_mm.copy()
    lengths[0] += 150.0
    with pytest.raises(MountingMismatchError) as info:
        plan_correction(frame, m, options(readings_of(lengths), overrides=overrides))
    assert info.value.field == "frame_state"


def test_readings_of_a_6_6_frame_start_the_plan_by_newton() -> None:
    rng = np.random.default_rng(66)
    planned = 0
    for _ in range(20):
        frame = random_frame(rng, six_six=True)
        meas = random_measurements(rng, 2, six_six=True)
        try:
            mounting = mounting_solution(frame, meas)
            result = plan_correction(
                frame,
                meas,
                replace(
                    options(readings_of(mounting.initial_lengths_mm)),
                    overrides=frozenset({"bone_contact", "measurement_mismatch"}),
                    max_rate_mm_per_day=1e6,
                    count_assembly_modes=False,
                ),
            )
        except (PlanRefusedError, SingularConfigurationError, InvalidInputError):
            continue
        planned += 1
        assert result.mounting_consistency is not None
        assert result.mounting_consistency.distance_mm < 1e-5
        np.testing.assert_allclose(result.motion.lengths_mm[-1], mounting.final_lengths_mm)
    assert planned >= 5


def test_readings_lengths_are_the_readings_plus_each_sizes_offset() -> None:
    state = FrameState(("A",) * 6, (100.0, 101.0, 102.0, 103.0, 104.0, 105.0))
    np.testing.assert_array_equal(
        readings_lengths_mm(FINE, state), [200.0, 201.0, 202.0, 203.0, 204.0, 205.0]
    )


@pytest.mark.parametrize(
    ("state", "catalogue", "field"),
    [
        (FrameState(("A",) * 6, (100.0,) * 6), None, "frame_state"),
        (FrameState(("A",) * 5, (100.0,) * 5), FINE, "frame_state"),
        (FrameState(("A",) * 5 + ("B",), (100.0,) * 6), FINE, "frame_state.strut_sizes.5"),
        (FrameState(("A",) * 6, (100.0,) * 5 + (350.0,)), FINE, "frame_state.strut_readings_mm.5"),
        (
            FrameState(("A",) * 6, (100.0,) * 5 + (float("nan"),)),
            FINE,
            "frame_state.strut_readings_mm.5",
        ),
    ],
    ids=["no catalogue", "five struts", "unknown size", "beyond the size", "not a number"],
)
def test_readings_no_strut_can_show_are_invalid_input(
    state: FrameState, catalogue: StrutCatalogue | None, field: str
) -> None:
    with pytest.raises(InvalidInputError) as info:
        plan_correction(
            paper.frame("example2"),
            paper.measurements("example2"),
            CorrectionOptions(catalogue=catalogue, frame_state=state),
        )
    assert info.value.field == field


def _coarse() -> StrutCatalogue:
    """One size, read as the length minus 100 mm, graduated every 0.5 mm."""
    return StrutCatalogue.from_mapping(
        {
            "name": "coarse",
            "sizes": [
                {
                    "name": "A",
                    "min_length_mm": 100.0,
                    "max_length_mm": 400.0,
                    "reading_offset_mm": 100.0,
                    "graduation_mm": 0.5,
                    "colour": "red",
                }
            ],
        }
    )


def test_a_reading_finer_than_a_tenth_between_marks_is_invalid_input() -> None:
    # 108.25 on a 0.5 mm scale: between its marks, and finer than the 0.1 mm a scale is read to.
    state = FrameState(("A",) * 6, (108.0, 108.5, 108.25, 108.0, 108.0, 108.0))
    with pytest.raises(InvalidInputError) as info:
        plan_correction(
            paper.frame("example2"),
            paper.measurements("example2"),
            CorrectionOptions(catalogue=_coarse(), frame_state=state),
        )
    assert info.value.field == "frame_state.strut_readings_mm.2"


def test_a_reading_between_marks_to_a_tenth_is_warned_and_the_plan_starts_from_it() -> None:
    # Example 2 mounts every strut at 208.2 mm: a reading of 108.2 on the 0.5 mm scale (length
    # = reading + 100 mm) lies between its marks 108.0 and 108.5; the pose is the one that
    # length holds, exactly as read.
    state = FrameState(("A",) * 6, (108.2,) * 6)
    s = plan_correction(
        paper.frame("example2"),
        paper.measurements("example2"),
        replace(options(state), catalogue=_coarse()),
    )
    warned = {w.code: w for w in s.warnings}["reading_between_graduations"]
    assert warned.values["struts"] == 6.0
    assert s.set_lengths_mm is not None and s.readings_mm is not None
    np.testing.assert_allclose(s.readings_mm[0], 108.2, atol=1e-12)
    np.testing.assert_allclose(s.set_lengths_mm[0], 208.2, atol=1e-9)


@pytest.mark.parametrize("case", [1, 2, 3])
def test_readings_of_the_mounting_lengths_plan_as_the_radiographs_do_on_random_frames(
    case: int,
) -> None:
    """On random 3-3 frames the nearest assembly mode of the mounting lengths is the
    radiographic mounting pose itself, and the plan is the plan without readings."""
    rng = np.random.default_rng(700 + case)
    planned = 0
    for _ in range(25):
        frame, meas = random_frame(rng), random_measurements(rng, case)
        base_options = CorrectionOptions(
            steps=8,
            max_rate_mm_per_day=1e6,
            count_assembly_modes=False,
            overrides=frozenset({"bone_contact", "measurement_mismatch"}),
            uncertainty_trials=0,
            catalogue=FINE,
        )
        try:
            base = plan_correction(frame, meas, base_options)
        except (PlanRefusedError, SingularConfigurationError):
            continue
        state = readings_of(base.mounting.initial_lengths_mm)
        result = plan_correction(frame, meas, replace(base_options, frame_state=state))
        planned += 1
        assert result.mounting_consistency is not None
        assert result.mounting_consistency.distance_mm < 1e-5
        np.testing.assert_allclose(result.motion.position_mm, base.motion.position_mm, atol=1e-5)
    assert planned >= 10
