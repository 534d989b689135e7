"""Checks along the path against brute force and hand-built geometry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gsfixator_core import CorrectionOptions, Frame, Measurements, StrutCatalogue, plan_correction
from gsfixator_core.checks.path_checks import (
    bone_end_separation_mm,
    cortex_points_mm,
    day_end_positions_mm,
    day_speeds_mm_per_day,
    independent_strut_pairs,
    joint_angles_deg,
    segment_distances_mm,
    strut_clearance_mm,
)
from gsfixator_core.errors import StrutCollisionError
from gsfixator_core.geometry.rotation import rot_z


def test_segment_distance_matches_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    p0, p1, q0, q1 = (rng.normal(0, 50, (300, 3)) for _ in range(4))
    got = segment_distances_mm(p0, p1, q0, q1)
    s = np.linspace(0, 1, 401)
    for k in range(0, 300, 15):
        a = p0[k] + s[:, None] * (p1[k] - p0[k])
        b = q0[k] + s[:, None] * (q1[k] - q0[k])
        brute = np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))
        assert got[k] <= brute + 1e-9
        assert got[k] == pytest.approx(brute, abs=0.3)


def test_crossing_segments_have_zero_distance_and_parallel_ones_their_gap() -> None:
    z = np.zeros(3)
    d = segment_distances_mm(
        np.array([[-1.0, 0, 0], [0, 0, 0]]),
        np.array([[1.0, 0, 0], [10, 0, 0]]),
        np.array([[0.0, -1, 0], [0, 3, 0]]),
        np.array([[0.0, 1, 0], [10, 3, 0]]),
    )
    np.testing.assert_allclose(d, [0.0, 3.0], atol=1e-12)
    assert z.shape == (3,)


THREE_THREE_PAIRS = ((0, 2), (0, 3), (0, 4), (1, 3), (1, 4), (1, 5), (2, 4), (2, 5), (3, 5))


def test_a_3_3_frame_checks_the_nine_pairs_that_share_no_joint() -> None:
    frame = Frame.from_triangles([100.0] * 3, [100.0] * 3)
    # L1 = A1B1, L2 = A2B1, L3 = A2B2, L4 = A3B2, L5 = A3B3, L6 = A1B3: each strut shares a
    # joint with its two neighbours and no joint with the other three.
    assert independent_strut_pairs(frame) == THREE_THREE_PAIRS


def test_joint_angles_of_parallel_rings_straight_above() -> None:
    # Identical rings, not turned, 100 mm apart: every strut is along both normals.
    joints = np.array(
        [[80 * np.cos(a), 80 * np.sin(a), 0.0] for a in np.radians(np.arange(6) * 60)]
    )
    frame = Frame.from_joints(joints, joints)
    angles = joint_angles_deg(frame, np.array([[0.0, 0.0, 100.0]]), np.eye(3)[None])
    np.testing.assert_allclose(angles, 0.0, atol=1e-6)
    # Shifted sideways by 100 mm at 100 mm height: 45 deg at both ends.
    angles = joint_angles_deg(frame, np.array([[100.0, 0.0, 100.0]]), np.eye(3)[None])
    np.testing.assert_allclose(angles, 45.0, atol=1e-9)


def test_strut_clearance_is_found_on_the_closest_pair() -> None:
    frame = Frame.from_triangles([100.0] * 3, [100.0] * 3)
    pose_p = np.array([[0.0, 0.0, 120.0]])
    pose_r = rot_z(np.radians(60.0))[None]
    clearance, pair = strut_clearance_mm(frame, pose_p, pose_r)
    prox = frame.strut_proximal_mm
    dist = prox + frame.strut_vectors_mm(pose_p[0], pose_r[0])
    brute = min(
        segment_distances_mm(prox[i], dist[i], prox[j], dist[j]) for i, j in THREE_THREE_PAIRS
    )
    assert clearance[0] == pytest.approx(float(brute))
    assert tuple(pair[0] - 1) in THREE_THREE_PAIRS


def test_cortex_points_lie_on_the_cortex() -> None:
    pts = cortex_points_mm(30.0)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 15.0)
    assert np.all(pts[:, 2] == 0.0)


def test_day_speed_is_where_the_day_ends_against_where_it_began() -> None:
    # Two adjustments a day of 0.3 mm then 0.4 mm along x: 0.7 mm on day 1, 0.5 on day 2.
    x = np.array([0.0, 0.3, 0.7, 0.95, 1.2])
    paths = np.stack([x, np.zeros(5), np.zeros(5)], axis=1)[:, None, :]
    days, speed = day_speeds_mm_per_day(paths, np.array([0, 1, 1, 2, 2]))
    np.testing.assert_array_equal(days, [1, 2])
    np.testing.assert_allclose(speed[:, 0], [0.7, 0.5])
    # A 0.3 mm sideways jog (y) undone by the day's second adjustment, which also moves
    # 1 mm along x: the day moves the point 1 mm, not 0.3 + sqrt(1 + 0.09).
    jog = np.array([[0.0, 0.0, 0.0], [0.0, 0.3, 0.0], [1.0, 0.0, 0.0]])[:, None, :]
    days, speed = day_speeds_mm_per_day(jog, np.array([0, 1, 1]))
    np.testing.assert_allclose(speed[:, 0], [1.0])


def test_day_end_positions_carry_a_day_without_adjustment() -> None:
    # Steps on days 1, 1, 3 of a 3-day calendar: day 2 ends where day 1 did.
    paths = np.arange(4.0)[:, None, None] * np.array([1.0, 0.0, 0.0])
    ends = day_end_positions_mm(paths, np.array([0, 1, 1, 3]), 1, 3)
    np.testing.assert_allclose(ends[:, 0, 0], [0.0, 2.0, 2.0, 3.0])


def test_bone_end_separation_of_aligned_and_overlapping_ends() -> None:
    k = np.array([[0.0, 0.0, 100.0], [0.0, 0.0, 100.0], [0.0, 0.0, 100.0]])
    axis = np.array([0.0, 0.0, 1.0])
    # A 4 mm gap, ends touching, and the distal end 3 mm into the proximal one.
    g1 = k + np.array([[0.0, 0.0, 4.0], [0.0, 0.0, 0.0], [0.0, 0.0, -3.0]])
    got = bone_end_separation_mm(k, axis, g1, axis, 30.0)
    np.testing.assert_allclose(got, [4.0, 0.0, -3.0], atol=1e-9)
    # A distal end tilted 10 deg about x: its rim dips r sin(10 deg) towards the proximal face.
    tilt = np.array([0.0, -np.sin(np.radians(10.0)), np.cos(np.radians(10.0))])
    got = bone_end_separation_mm(k[:1], axis, k[:1] + [0.0, 0.0, 5.0], tilt[None], 30.0)
    assert got[0] == pytest.approx(5.0 - 15.0 * np.sin(np.radians(10.0)), abs=1e-9)
    # Ends slid 40 mm apart sideways never overlap: the separation is their distance.
    got = bone_end_separation_mm(k[:1], axis, k[:1] + [40.0, 0.0, -2.0], axis, 30.0)
    assert got[0] == pytest.approx(np.hypot(10.0, 2.0), abs=0.2)


def test_bone_end_separation_mixes_slid_and_facing_steps_in_one_batch() -> None:
    # Step 0: 4 mm apart along the axis; step 1: slid 40 mm sideways and 2 mm back (only the
    # distance between the discs applies, about hypot(40 - 30, 2)); step 2: 3 mm overlap.
    k = np.zeros((3, 3))
    axis = np.array([0.0, 0.0, 1.0])
    g1 = np.array([[0.0, 0.0, 4.0], [40.0, 0.0, -2.0], [0.0, 0.0, -3.0]])
    got = bone_end_separation_mm(k, axis, g1, axis, 30.0)
    assert got[0] == pytest.approx(4.0, abs=1e-9)
    assert got[1] == pytest.approx(np.hypot(10.0, 2.0), abs=0.2)
    assert got[2] == pytest.approx(-3.0, abs=1e-9)


def _split_frame(gap_mm: float) -> Frame:
    """The 170 mm 3-3 frame with each shared joint split into two holes ``gap_mm`` apart along
    its ring, each strut keeping the hole on the side its other end lies (struts diverge)."""
    base = Frame.from_triangles([170.0] * 3, [170.0] * 3)

    def holes(joints: np.ndarray, index: tuple[int, ...], other: np.ndarray) -> np.ndarray:
        out = []
        for k, j in enumerate(index):
            tangent = np.cross([0.0, 0.0, 1.0], joints[j])
            tangent /= np.linalg.norm(tangent)
            side = np.sign(np.dot(other[k] - joints[j], tangent))
            out.append(joints[j] + side * 0.5 * gap_mm * tangent)
        return np.array(out)

    prox, dist = base.strut_proximal_mm, base.strut_distal_mm
    return Frame.from_joints(
        holes(base.proximal_joints_mm, base.strut_proximal_index, dist),
        holes(base.distal_joints_mm, base.strut_distal_index, prox),
    )


def test_clearance_is_measured_between_the_bodies_beyond_the_joints() -> None:
    # Brute force: points along each strut's body (from joint_length of each joint centre),
    # every pair of the fifteen, nearest distance.
    frame = _split_frame(12.0)
    pose_p, pose_r = np.array([[0.0, 0.0, 150.0]]), np.eye(3)[None]
    prox = frame.strut_proximal_mm
    vec = frame.strut_vectors_mm(pose_p[0], pose_r[0])
    for joint_length in (0.0, 20.0):
        clearance, _ = strut_clearance_mm(frame, pose_p, pose_r, joint_length)
        brute = np.inf
        for i, j in independent_strut_pairs(frame):
            bodies = []
            for k in (i, j):
                length = np.linalg.norm(vec[k])
                s = np.linspace(joint_length, length - joint_length, 801) / length
                bodies.append(prox[k] + s[:, None] * vec[k])
            brute = min(
                brute, np.min(np.linalg.norm(bodies[0][:, None] - bodies[1][None], axis=-1))
            )
        assert clearance[0] <= brute + 1e-9
        assert clearance[0] == pytest.approx(brute, abs=0.2)
    # The whole joint-to-joint axes come closer than the generic 14 mm body diameter (near
    # the neighbouring holes); the bodies do not.
    assert strut_clearance_mm(frame, pose_p, pose_r)[0][0] < 14.0
    assert strut_clearance_mm(frame, pose_p, pose_r, 20.0)[0][0] > 14.0


def test_a_6_6_frame_on_neighbouring_holes_plans_and_crossed_struts_are_refused() -> None:
    catalogue = StrutCatalogue.from_file(
        Path(__file__).parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
    )
    m = Measurements(
        mounting_case=1, b_mm=150.0, c_L_mm=120.0, q_x_mm=0.0, q_y_mm=0.0, r_x_mm=0.0,
        r_y_mm=0.0, delta_0_deg=60.0, beta_AP_deg=0.0, beta_L_deg=0.0, delta_Ax_deg=0.0,
        e_x_mm=0.0, e_y_mm=0.0, e_z_mm=-10.0, bone_diameter_mm=30.0,
    )  # fmt: skip
    options = CorrectionOptions(
        catalogue=catalogue, count_assembly_modes=False, uncertainty_trials=0
    )
    plan = plan_correction(_split_frame(12.0), m, options)
    assert all(w.code != "struts_close" for w in plan.warnings)
    # Each strut on the hole on the far side: the struts of a former pair cross mid-way.
    with pytest.raises(StrutCollisionError):
        plan_correction(_split_frame(-12.0), m, options)


def test_bone_end_separation_of_a_step_without_a_pose_is_no_figure() -> None:
    # A step whose end is not a number has no separation (NaN), never one that looks safe;
    # the other steps of the batch keep theirs.
    k = np.zeros((2, 3))
    axis = np.array([0.0, 0.0, 1.0])
    g1 = np.array([[0.0, 0.0, np.nan], [0.0, 0.0, 4.0]])
    got = bone_end_separation_mm(k, axis, g1, axis, 30.0)
    assert np.isnan(got[0])
    assert got[1] == pytest.approx(4.0, abs=1e-9)
