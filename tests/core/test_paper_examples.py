"""Every printed number of the paper's Examples 1-3 (text and Tables 1-9), from the printed inputs,
within 0.015 cm; the cells docs/paper-readings.md lists as misprints are checked at their corrected
values (see tests/core/paper.py)."""

from __future__ import annotations

import numpy as np
import pytest

from gsfixator_core import plan_correction, solve_pose
from tests.core import paper

STEPS = 10  # "A ten-step treatment strategy" (Section 4.1)


@pytest.fixture(scope="module", params=paper.EXAMPLES)
def example(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="module")
def result(example: str):  # type: ignore[no-untyped-def]
    return plan_correction(paper.frame(example), paper.measurements(example), paper.options(STEPS))


def test_fragment_lengths_match_text(example: str, result) -> None:  # type: ignore[no-untyped-def]
    # "c = 8.00 cm" in all three examples; "b = 12.00 cm" (Example 3 from b_L,
    # docs/paper-readings.md, reading 8).
    assert result.mounting.distal_fragment_length_mm == pytest.approx(80.0, abs=paper.TOLERANCE_MM)
    assert result.mounting.proximal_fragment_length_mm == pytest.approx(
        120.0, abs=paper.TOLERANCE_MM
    )


def test_mounting_and_corrected_lengths_match_text(example: str, result) -> None:  # type: ignore[no-untyped-def]
    initial, final = paper.text_lengths_cm(example)
    np.testing.assert_allclose(
        result.mounting.initial_lengths_mm,
        np.array(initial) * paper.CM,
        atol=paper.TOLERANCE_MM,
        rtol=0,
    )
    np.testing.assert_allclose(
        result.mounting.final_lengths_mm,
        np.array(final) * paper.CM,
        atol=paper.TOLERANCE_MM,
        rtol=0,
    )


def test_step_lengths_match_tables_2_5_8(example: str, result) -> None:  # type: ignore[no-untyped-def]
    expected = np.array(paper.step_lengths_cm(example)) * paper.CM
    np.testing.assert_allclose(result.motion.lengths_mm, expected, atol=paper.TOLERANCE_MM, rtol=0)


def test_joints_and_opening_match_tables_3_6_9(example: str, result) -> None:  # type: ignore[no-untyped-def]
    rows = paper.step_points_cm(example)
    checked = 0
    for i, row in enumerate(rows):
        for j, name in enumerate(("B1", "B2", "B3")):
            for axis, value in enumerate(row[name]):
                if value is not None:
                    got = result.motion.distal_joints_mm[i, j, axis]
                    assert got == pytest.approx(value * paper.CM, abs=paper.TOLERANCE_MM), (
                        i,
                        name,
                        axis,
                    )
                    checked += 1
        for axis, value in enumerate(row["KG1_prime"]):
            got = result.motion.fracture_opening_mm[i, axis]
            assert got == pytest.approx(value * paper.CM, abs=paper.TOLERANCE_MM), (i, "KG1'", axis)
            checked += 1
    # 11 steps x (9 joint + 3 opening) cells: after the misprints' corrections no cell is empty.
    assert checked == 11 * 12


def test_direct_kinematics_of_text_lengths_gives_tables_1_4_7(example: str, result) -> None:  # type: ignore[no-untyped-def]
    """Direct kinematics with the mounting and corrected lengths lands on Tables 1, 4, 7."""
    frame = paper.frame(example)
    table = paper.initial_final_points_cm(example)
    m = result.mounting
    for label, lengths, p, r in (
        ("initial", m.initial_lengths_mm, m.initial_position_mm, m.initial_rotation),
        ("final", m.final_lengths_mm, m.final_position_mm, m.final_rotation),
    ):
        # Start Newton 5 mm and a few degrees away so that it must solve, not echo.
        guess_r = r @ np.array([[1, -0.05, 0], [0.05, 1, 0], [0, 0, 1]])
        guess_r, _ = np.linalg.qr(guess_r)
        guess_r *= np.sign(np.diag(guess_r))
        pos, rot = solve_pose(frame, lengths, p + np.array([5.0, -3.0, 4.0]), guess_r)
        joints = frame.distal_joints_world_mm(pos, rot)
        np.testing.assert_allclose(
            joints, np.array(table[label]) * paper.CM, atol=paper.TOLERANCE_MM, rtol=0
        )


def test_case_1_opening_at_step_0_is_measured_e() -> None:
    """KG1'_0 = (e_x, e_y, e_z) in case 1 by construction (docs/paper-readings.md, reading 12)."""
    m = paper.measurements("example1")
    result = plan_correction(paper.frame("example1"), m, paper.options(STEPS))
    np.testing.assert_allclose(
        result.motion.fracture_opening_mm[0], [m.e_x_mm, m.e_y_mm, m.e_z_mm], atol=1e-9
    )


def test_opening_closes_at_the_last_step(result) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_allclose(result.motion.fracture_opening_mm[-1], 0.0, atol=1e-9)


def test_examples_plan_without_warnings_but_the_missing_bone_geometry(result) -> None:  # type: ignore[no-untyped-def]
    # The printed measurements agree with each other within 0.1 cm (docs/paper-readings.md, reading
    # 14): no mismatch, conditioning or rate warning. The paper gives no bone diameter, and its
    # corrections press the bone ends together on the way (paper.PAPER_OVERRIDES).
    codes = {w.code for w in result.warnings}
    assert codes <= {"bone_diameter_assumed", "bone_contact", "bone_contact_overridden"}
    assert "bone_diameter_assumed" in codes
