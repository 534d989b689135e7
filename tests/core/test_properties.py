"""Geometric invariants over many random plausible frames and measurements (seeded)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from gsfixator_core import (
    CorrectionCrossesSingularityError,
    CorrectionOptions,
    Frame,
    Measurements,
    PlanRefusedError,
    SingularConfigurationError,
    UnreachableLengthsError,
    assembly_modes,
    equal_strut_steps_mm,
    follow_lengths,
    jacobian_determinant,
    mounting_solution,
    plan_correction,
    ring_pose_from_distal_joints,
    rot_matrix,
    solve_pose,
    solve_poses,
)
from tests.core.random_plans import random_frame, random_measurements

CASES = (1, 2, 3)


def steps_only(steps: int) -> CorrectionOptions:
    """n equal steps with no rate limit in reach and no mode counts (the motion only): the
    clinical checks of the path (bone ends, mismatched measurements) are overridden, since
    these tests are about the kinematics of random frames."""
    return CorrectionOptions(
        steps=steps,
        max_rate_mm_per_day=1e6,
        count_assembly_modes=False,
        overrides=frozenset({"bone_contact", "measurement_mismatch"}),
    )


def _perturbed(
    rng: np.random.Generator, p: np.ndarray, r: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A start for Newton a few mm and degrees from a pose."""
    tilt = rot_matrix(*np.radians(rng.uniform(-4.0, 4.0, 3)))
    return p + rng.uniform(-4.0, 4.0, 3), tilt @ r


@pytest.mark.parametrize("six_six", [False, True], ids=["3-3", "6-6"])
@pytest.mark.parametrize("case", CASES)
def test_inverse_then_forward_returns_pose(case: int, six_six: bool) -> None:
    rng = np.random.default_rng(1000 * case + six_six)
    for _ in range(150):
        frame = random_frame(rng, six_six=six_six)
        m = mounting_solution(frame, random_measurements(rng, case, six_six=six_six))
        for lengths, p, r in (
            (m.initial_lengths_mm, m.initial_position_mm, m.initial_rotation),
            (m.final_lengths_mm, m.final_position_mm, m.final_rotation),
        ):
            pos, rot = solve_pose(frame, lengths, *_perturbed(rng, p, r))
            joints = frame.distal_joints_world_mm(pos, rot)
            expected = frame.distal_joints_world_mm(p, r)
            assert np.max(np.abs(joints - expected)) < 1e-9


@pytest.mark.parametrize("six_six", [False, True], ids=["3-3", "6-6"])
@pytest.mark.parametrize("case", CASES)
def test_plans_close_the_fracture_and_follow_one_branch(case: int, six_six: bool) -> None:
    rng = np.random.default_rng(2000 * case + six_six)
    planned = refused = 0
    for _ in range(120):
        frame = random_frame(rng, six_six=six_six)
        meas = random_measurements(rng, case, six_six=six_six)
        steps = int(rng.integers(1, 40))
        try:
            result = plan_correction(frame, meas, steps_only(steps))
        except (PlanRefusedError, SingularConfigurationError):
            refused += 1
            continue
        planned += 1
        motion, mount = result.motion, result.mounting
        # The last step is the corrected pose and the fracture is closed there.
        np.testing.assert_allclose(motion.fracture_opening_mm[-1], 0.0, atol=1e-9)
        np.testing.assert_allclose(motion.lengths_mm[-1], mount.final_lengths_mm, atol=1e-12)
        # Every step's pose has exactly its strut lengths.
        got = frame.strut_lengths_mm(motion.position_mm, motion.rotation)
        assert np.max(np.abs(got - motion.lengths_mm)) < 1e-9
        # One side of the singularity all the way.
        assert len(set(np.sign(motion.jacobian_determinant).tolist())) == 1
        if case == 1:
            opening = meas.measured_opening_mm
            assert opening is not None
            np.testing.assert_allclose(motion.fracture_opening_mm[0], opening, atol=1e-9)
    assert planned >= 100, (planned, refused)


def test_near_singular_mounting_is_refused_with_its_condition_number() -> None:
    """The octahedral 3-3 frame is singular with its distal ring turned 90 deg from the
    symmetric 60 deg (the classic singularity of the 3-3 platform, every strut's moment about
    the axis vanishing): mounted at delta_0 = 148 deg the plan is refused, with the number."""
    frame = Frame.from_triangles([100, 100, 100], [100, 100, 100])
    meas = Measurements(
        mounting_case=2,
        c_L_mm=80.0,
        beta_L_deg=5.0,
        beta_AP_deg=5.0,
        q_x_mm=0.0,
        q_y_mm=0.0,
        r_x_mm=0.0,
        r_y_mm=0.0,
        delta_0_deg=148.0,
        delta_Ax_deg=0.0,
        b_mm=120.0,
        h_0_mm=200.0,
    )
    with pytest.raises(SingularConfigurationError) as info:
        plan_correction(frame, meas, steps_only(10))
    assert info.value.values["condition_number"] > 100.0
    assert "singular" in info.value.reason


@pytest.mark.parametrize("case", CASES)
def test_fast_path_equals_step_by_step_continuation(case: int) -> None:
    """The batched solve is accepted only where it equals the careful continuation."""
    rng = np.random.default_rng(3000 + case)
    for _ in range(40):
        frame = random_frame(rng)
        m = mounting_solution(frame, random_measurements(rng, case))
        lengths = equal_strut_steps_mm(m.initial_lengths_mm, m.final_lengths_mm, 12)
        try:
            fast = follow_lengths(
                frame,
                lengths,
                m.initial_position_mm,
                m.initial_rotation,
                end_position_mm=m.final_position_mm,
                end_rotation=m.final_rotation,
            )
        except (PlanRefusedError, SingularConfigurationError):
            continue
        slow = follow_lengths(
            frame, lengths, m.initial_position_mm, m.initial_rotation, stepwise=True
        )
        np.testing.assert_allclose(fast.position_mm, slow.position_mm, atol=1e-8)
        np.testing.assert_allclose(fast.rotation, slow.rotation, atol=1e-10)


def test_pure_translation_moves_every_joint_by_that_translation() -> None:
    """Case 1 with vertical fragments and no axial rotation: mounting and corrected ring
    differ by the opening alone (eq 11 with e_w = k), so every joint moves by -e."""
    rng = np.random.default_rng(4)
    for _ in range(50):
        six_six = bool(rng.integers(0, 2))
        frame = random_frame(rng, six_six=six_six)
        e = rng.uniform(-20.0, 20.0, 3)
        meas = Measurements(
            mounting_case=1,
            c_L_mm=90.0,
            beta_L_deg=0.0,
            beta_AP_deg=0.0,
            q_x_mm=rng.uniform(-10, 10),
            q_y_mm=rng.uniform(-10, 10),
            r_x_mm=rng.uniform(-10, 10),
            r_y_mm=rng.uniform(-10, 10),
            delta_0_deg=(0.0 if six_six else 60.0) + rng.uniform(-20, 20),
            delta_Ax_deg=0.0,
            e_x_mm=e[0],
            e_y_mm=e[1],
            e_z_mm=e[2],
            b_mm=110.0,
        )
        result = plan_correction(frame, meas, steps_only(8))
        joints = result.motion.distal_joints_mm
        np.testing.assert_allclose(
            joints[-1] - joints[0], np.broadcast_to(-e, joints[0].shape), atol=1e-9
        )
        np.testing.assert_allclose(
            result.motion.rotation[0], result.motion.rotation[-1], atol=1e-12
        )


def test_off_centre_bone_and_ring_shift_the_corrected_ring() -> None:
    """With q and r nonzero the corrected ring centre of case 1 is (q_x - r_x, q_y - r_y, b + c)
    (eqs 30-32), and the bone axis passes through G' and G1'' (a centred solver would put it
    through G and G1)."""
    frame = Frame.from_triangles([120, 120, 120], [120, 120, 120])
    meas = Measurements(
        mounting_case=1,
        c_L_mm=85.0,
        beta_L_deg=8.0,
        beta_AP_deg=-11.0,
        q_x_mm=12.0,
        q_y_mm=-9.0,
        r_x_mm=-7.0,
        r_y_mm=14.0,
        delta_0_deg=35.0,
        delta_Ax_deg=6.0,
        e_x_mm=10.0,
        e_y_mm=-6.0,
        e_z_mm=4.0,
        b_mm=130.0,
    )
    result = plan_correction(frame, meas, steps_only(15))
    m = result.mounting
    c = m.distal_fragment_length_mm
    np.testing.assert_allclose(
        m.final_position_mm, [12.0 + 7.0, -9.0 - 14.0, 130.0 + c], atol=1e-12
    )
    # At every step the distal bone centre G1'' is at distance |r| from the ring centre, in
    # the ring plane.
    centre = m.distal_bone_centre_mm(result.motion.position_mm, result.motion.rotation)
    offset = centre - result.motion.position_mm
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), np.hypot(-7.0, 14.0), atol=1e-9)
    normal = result.motion.rotation[:, :, 2]
    np.testing.assert_allclose(np.einsum("ij,ij->i", offset, normal), 0.0, atol=1e-9)


def test_paper_decomposition_matches_newton_pose() -> None:
    """Eqs 59-64 (eq 63 corrected) recover the pose from B1..B3 on scalene rings too."""
    rng = np.random.default_rng(5)
    for _ in range(100):
        frame = random_frame(rng)
        p = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(120, 300)])
        r = rot_matrix(*np.radians(rng.uniform(-30, 30, 3)))
        g1, rot = ring_pose_from_distal_joints(frame, frame.distal_joints_world_mm(p, r))
        np.testing.assert_allclose(g1, p, atol=1e-9)
        np.testing.assert_allclose(rot, r, atol=1e-12)


def test_correction_across_a_singularity_is_refused_before_any_step() -> None:
    """docs/paper-readings.md, "Where the paper's premise fails": mounting and corrected poses with
    opposite Jacobian determinant signs are refused with that explanation (searched for among random
    pose pairs)."""
    rng = np.random.default_rng(6)
    frame = Frame.from_triangles([100, 100, 100], [100, 100, 100])
    p0, r0 = np.array([0.0, 0.0, 200.0]), rot_matrix(0.0, 0.0, np.radians(60.0))
    found = 0
    for _ in range(2000):
        p1 = np.array([rng.uniform(-60, 60), rng.uniform(-60, 60), rng.uniform(60, 250)])
        r1 = rot_matrix(*np.radians(rng.uniform(-70, 70, 3)))
        if np.sign(jacobian_determinant(frame, p1, r1)) == np.sign(
            jacobian_determinant(frame, p0, r0)
        ):
            continue
        found += 1
        lengths = equal_strut_steps_mm(
            frame.strut_lengths_mm(p0, r0), frame.strut_lengths_mm(p1, r1), 10
        )
        with pytest.raises(CorrectionCrossesSingularityError) as info:
            follow_lengths(frame, lengths, p0, r0, end_position_mm=p1, end_rotation=r1)
        assert "singular" in info.value.reason
        if found >= 20:
            break
    assert found >= 20


@pytest.mark.parametrize("case", CASES)
def test_inverse_kinematics_pose_is_among_the_assembly_modes(case: int) -> None:
    rng = np.random.default_rng(7000 + case)
    for _ in range(30):
        frame = random_frame(rng)
        m = mounting_solution(frame, random_measurements(rng, case))
        for lengths, p, r in (
            (m.initial_lengths_mm, m.initial_position_mm, m.initial_rotation),
            (m.final_lengths_mm, m.final_position_mm, m.final_rotation),
        ):
            modes = assembly_modes(frame, lengths)
            joints = frame.distal_joints_world_mm(modes.position_mm, modes.rotation)
            gap = np.max(
                np.linalg.norm(joints - frame.distal_joints_world_mm(p, r), axis=-1), axis=-1
            )
            assert np.min(gap) < 1e-6


@pytest.mark.parametrize("poses", [1, 3])
def test_a_start_with_a_zero_length_strut_is_refused_without_arithmetic_warnings(
    poses: int,
) -> None:
    """Both rings' centres at one point, unrotated: struts 1, 3 and 5 join coincident joints
    (A1 = B1 etc. on equal rings), so they have no direction to move along."""
    frame = Frame.from_triangles([100] * 3, [100] * 3)
    p, r = np.zeros((poses, 3)), np.tile(np.eye(3), (poses, 1, 1))
    assert np.isclose(frame.strut_lengths_mm(p[0], r[0])[[0, 2, 4]], 0.0).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a division by a zero length would warn (and be NaN)
        with pytest.raises(UnreachableLengthsError):
            solve_poses(frame, np.full((poses, 6), 200.0), p, r)
