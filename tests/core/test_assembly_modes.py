"""All real assembly modes of a 3-3 frame (gsfixator_core.kinematics.modes).

The enumeration is checked against the pose that produced the lengths, against its own invariants
(lengths reproduced, mirror images through the base plane, at most 16), against an independent brute
force (Newton in the nine joint coordinates from many random starts, which shares no code with the
module), against the module's second method (the 1-D sweep), in the neutral Bricard trap of
docs/paper-readings.md and on the paper's examples (docs/paper-readings.md, misprint 8). The batched
count (``assembly_mode_counts``) is checked against ``assembly_modes(...).count`` set by set, on the
paper's paths and on random, harsh, near-singular and degenerate sets.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from gsfixator_core import (
    AssemblyModes,
    CorrectionOptions,
    Frame,
    InvalidInputError,
    UnreachableLengthsError,
    assembly_mode_counts,
    assembly_modes,
    condition_number,
    kernels,
    plan_correction,
    rot_matrix,
    rot_z,
)
from gsfixator_core.geometry.frame import STRUT_DISTAL_3_3, STRUT_PROXIMAL_3_3
from gsfixator_core.geometry.rotation import exp_so3
from gsfixator_core.kinematics.modes.chain import build_chain
from gsfixator_core.kinematics.modes.count import certified_mode_counts
from gsfixator_core.kinematics.modes.enumeration import polish_candidates
from gsfixator_core.kinematics.modes.sweep import sweep
from tests.core import paper

Array = NDArray[np.float64]
CM = 10.0  # the paper's unit, mm
TABLES: dict[str, Any] = json.loads(
    (Path(__file__).parent / "data" / "paper_tables.json").read_text()
)
MIRROR = np.diag([1.0, 1.0, -1.0])
SAME_MODE_MM = 1e-6


# ---------------------------------------------------------------------------------------------
# Helpers


def random_frame(rng: np.random.Generator) -> Frame:
    """Rings with sides 80-200 mm, near-equilateral to moderately scalene, not equal."""
    while True:
        sides = []
        for _ in range(2):
            mean = rng.uniform(80.0, 200.0)
            sides.append(np.clip(mean * rng.uniform(0.8, 1.2, 3), 80.0, 200.0))
        s = np.concatenate(sides)
        if all(2 * t.max() < 0.98 * t.sum() for t in (s[:3], s[3:])):
            return Frame.from_triangles(sides[0], sides[1])


def random_pose(rng: np.random.Generator) -> tuple[Array, Array]:
    """Height 120-300 mm, offsets up to 30 mm, tilts up to 25 deg, any twist."""
    p = np.array([*rng.uniform(-30.0, 30.0, 2), rng.uniform(120.0, 300.0)])
    gamma, eta = np.radians(rng.uniform(-25.0, 25.0, 2))
    r = rot_matrix(float(gamma), float(eta), float(rng.uniform(-np.pi, np.pi)))
    return p, r


def joints(frame: Frame, modes: AssemblyModes) -> Array:
    """Distal joints of every mode in Gxyz, shape (k, 3, 3)."""
    return frame.distal_joints_world_mm(modes.position_mm, modes.rotation)


def distance_to_set(triple: Array, triples: Array) -> float:
    """Largest joint distance from one joint triple to the nearest of a set, mm."""
    if triples.shape[0] == 0:
        return float("inf")
    return float(np.min(np.max(np.linalg.norm(triples - triple[None], axis=-1), axis=-1)))


def check_modes(frame: Frame, lengths: Array, modes: AssemblyModes) -> None:
    """The invariants every enumeration must have."""
    k = modes.count
    assert modes.position_mm.shape == (k, 3) and modes.rotation.shape == (k, 3, 3)
    assert np.all(np.isfinite(modes.position_mm)) and np.all(np.isfinite(modes.rotation))
    assert k <= 16 and k % 2 == 0
    if k == 0:
        return
    # Proper rotations; every mode has the lengths to 1e-9 mm.
    eye = np.broadcast_to(np.eye(3), modes.rotation.shape)
    assert np.allclose(np.einsum("kji,kjl->kil", modes.rotation, modes.rotation), eye, atol=1e-12)
    assert np.allclose(np.linalg.det(modes.rotation), 1.0, atol=1e-12)
    assert np.max(np.abs(frame.strut_lengths_mm(modes.position_mm, modes.rotation) - lengths)) < (
        1e-9
    )
    # Distinct, sorted by z (then x).
    w = joints(frame, modes)
    for i in range(k):
        others = np.delete(w, i, axis=0)
        assert distance_to_set(w[i], others) > SAME_MODE_MM
    z = modes.position_mm[:, 2]
    assert np.all(np.diff(np.round(z, 6)) >= 0)
    # The base is planar: the mirror image through z = 0 of each mode is a mode.
    mirrored = frame.distal_joints_world_mm(
        modes.position_mm @ MIRROR, MIRROR @ modes.rotation @ MIRROR
    )
    for m in mirrored:
        assert distance_to_set(m, w) < SAME_MODE_MM


def brute_force(
    frame: Frame, lengths: Array, starts: int, seed: int, iterations: int = 60
) -> Array:
    """Independent direct kinematics: damped Newton on the nine joint coordinates
    (B1, B2, B3) for the six strut equations and the three distal triangle sides, from random
    starts in a box round the frame. Returns the distinct converged joint triples (k, 3, 3)."""
    rng = np.random.default_rng(seed)
    a = frame.proximal_joints_mm
    b = frame.distal_joints_mm
    pairs = ((0, 1), (1, 2), (2, 0))
    sides = [float(np.linalg.norm(b[i] - b[j])) for i, j in pairs]
    size = float(np.max(lengths))
    x = rng.uniform(-1.2, 1.2, (starts, 3, 3)) * size

    def residual_and_jacobian(x: Array) -> tuple[Array, Array]:
        n = x.shape[0]
        res = np.zeros((n, 9))
        jac = np.zeros((n, 9, 9))
        for k in range(6):
            i, p = STRUT_DISTAL_3_3[k], STRUT_PROXIMAL_3_3[k]
            d = x[:, i] - a[p]
            res[:, k] = (d * d).sum(-1) - lengths[k] ** 2
            jac[:, k, 3 * i : 3 * i + 3] = 2 * d
        for m, ((i, j), side) in enumerate(zip(pairs, sides, strict=True)):
            d = x[:, i] - x[:, j]
            res[:, 6 + m] = (d * d).sum(-1) - side**2
            jac[:, 6 + m, 3 * i : 3 * i + 3] = 2 * d
            jac[:, 6 + m, 3 * j : 3 * j + 3] = -2 * d
        return res, jac

    for _ in range(iterations):
        res, jac = residual_and_jacobian(x)
        step = np.einsum("nij,nj->ni", np.linalg.pinv(jac), -res)
        norm = np.linalg.norm(step, axis=-1, keepdims=True)
        step *= np.minimum(1.0, 0.25 * size / np.maximum(norm, 1e-300))
        x = x + step.reshape(-1, 3, 3)
    res, _ = residual_and_jacobian(x)
    converged = np.all(np.isfinite(res), axis=-1) & (np.max(np.abs(res), axis=-1) < 1e-9 * size**2)
    found: list[Array] = []
    for y in x[converged]:
        if distance_to_set(y, np.asarray(found).reshape(-1, 3, 3)) > 1e-4:
            found.append(y)
    return np.asarray(found).reshape(-1, 3, 3)


# ---------------------------------------------------------------------------------------------
# Random frames


def test_random_frames_contain_the_pose_and_its_mirror() -> None:
    rng = np.random.default_rng(20240601)
    counts = np.zeros(17, dtype=int)
    for _ in range(240):
        frame = random_frame(rng)
        p, r = random_pose(rng)
        lengths = frame.strut_lengths_mm(p, r)
        modes = assembly_modes(frame, lengths)
        check_modes(frame, lengths, modes)
        assert distance_to_set(frame.distal_joints_world_mm(p, r), joints(frame, modes)) < (
            SAME_MODE_MM
        )
        assert not modes.continuum and not modes.eliminant_degenerate
        counts[modes.count] += 1
    # Several counts occur (4, 8 and 12 at least), so the test is not about one pattern.
    assert np.count_nonzero(counts) >= 2


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    proximal=st.lists(st.floats(80.0, 200.0), min_size=3, max_size=3),
    distal=st.lists(st.floats(80.0, 200.0), min_size=3, max_size=3),
    offset=st.lists(st.floats(-30.0, 30.0), min_size=2, max_size=2),
    height=st.floats(120.0, 300.0),
    tilt=st.lists(st.floats(-25.0, 25.0), min_size=2, max_size=2),
    twist=st.floats(-180.0, 180.0),
)
def test_any_plausible_pose_is_enumerated(
    proximal: list[float],
    distal: list[float],
    offset: list[float],
    height: float,
    tilt: list[float],
    twist: float,
) -> None:
    for s in (proximal, distal):
        if 2 * max(s) > 0.9 * sum(s):  # keep to rings with sensible triangles
            return
    frame = Frame.from_triangles(proximal, distal)
    p = np.array([*offset, height])
    r = rot_matrix(np.radians(tilt[0]), np.radians(tilt[1]), np.radians(twist))
    lengths = frame.strut_lengths_mm(p, r)
    modes = assembly_modes(frame, lengths)
    check_modes(frame, lengths, modes)
    assert distance_to_set(frame.distal_joints_world_mm(p, r), joints(frame, modes)) < (
        SAME_MODE_MM
    )


def harsh_cases() -> list[tuple[Frame, Array]]:
    """Cases where the eliminant's roots are ill conditioned or the modes crowd: rings nearly
    in the base plane, close pairs of modes, strongly scalene rings, large tilts."""
    rng = np.random.default_rng(7)
    out: list[tuple[Frame, Array]] = []
    while len(out) < 6:
        sides = [rng.uniform(80.0, 200.0) * rng.uniform(0.6, 1.4, 3) for _ in range(2)]
        if any(2 * s.max() > 0.9 * s.sum() for s in sides):
            continue
        frame = Frame.from_triangles(sides[0], sides[1])
        p = np.array([*rng.uniform(-80.0, 80.0, 2), rng.uniform(30.0, 300.0)])
        gamma, eta = np.radians(rng.uniform(-45.0, 45.0, 2))
        r = rot_matrix(float(gamma), float(eta), float(rng.uniform(-np.pi, np.pi)))
        out.append((frame, frame.strut_lengths_mm(p, r)))
    # Unequal equilateral rings in the neutral pose: 16 real modes, the most there can be.
    f16 = Frame.from_triangles([100.0] * 3, [150.0] * 3)
    out.append((f16, f16.strut_lengths_mm(np.array([0.0, 0.0, 200.0]), rot_z(np.pi / 3))))
    return out


@pytest.mark.parametrize("case", range(7))
def test_brute_force_finds_no_mode_the_enumeration_misses(case: int) -> None:
    frame, lengths = harsh_cases()[case]
    modes = assembly_modes(frame, lengths)
    check_modes(frame, lengths, modes)
    found = joints(frame, modes)
    brute = brute_force(frame, lengths, starts=1500, seed=case)
    assert brute.shape[0] >= 1
    for triple in brute:
        assert distance_to_set(triple, found) < 1e-5
    if case == 6:
        assert modes.count == 16


def test_brute_force_on_random_frames() -> None:
    rng = np.random.default_rng(99)
    for seed in range(6):
        frame = random_frame(rng)
        p, r = random_pose(rng)
        lengths = frame.strut_lengths_mm(p, r)
        found = joints(frame, assembly_modes(frame, lengths))
        for triple in brute_force(frame, lengths, starts=800, seed=seed):
            assert distance_to_set(triple, found) < 1e-5


def test_sweep_agrees_with_the_eliminant() -> None:
    """The module's fallback (a 1-D sweep, no polynomial) finds the same modes."""
    rng = np.random.default_rng(5)
    for _ in range(25):
        frame = random_frame(rng)
        p, r = random_pose(rng)
        lengths = frame.strut_lengths_mm(p, r)
        modes = joints(frame, assembly_modes(frame, lengths))
        chain = build_chain(frame, lengths)
        candidates, continuum = sweep(chain)
        assert not continuum
        swept = frame.distal_joints_world_mm(
            *polish_candidates(frame, lengths, chain, candidates, False)
        )
        assert swept.shape == modes.shape
        for triple in swept:
            assert distance_to_set(triple, modes) < SAME_MODE_MM


# ---------------------------------------------------------------------------------------------
# The neutral trap (docs/paper-readings.md): a Bricard flexible octahedron


@pytest.mark.parametrize(
    ("side_mm", "position_mm"),
    [
        (100.0, (0.0, 0.0, 200.0)),  # the paper's examples
        (100.0, (-2.0, -2.0, 200.0)),  # Example 1's final pose
        (150.0, (20.0, -10.0, 250.0)),
        (80.0, (0.0, 0.0, 120.0)),
    ],
)
def test_neutral_trap(side_mm: float, position_mm: tuple[float, float, float]) -> None:
    frame = Frame.from_triangles([side_mm] * 3, [side_mm] * 3)
    p, r = np.array(position_mm), rot_z(np.radians(60.0))
    lengths = frame.strut_lengths_mm(p, r)
    assert lengths[0] == pytest.approx(lengths[3])  # L1 = L4, L2 = L5, L3 = L6
    assert lengths[1] == pytest.approx(lengths[4])
    assert lengths[2] == pytest.approx(lengths[5])
    modes = assembly_modes(frame, lengths)
    assert modes.continuum and modes.eliminant_degenerate
    check_modes(frame, lengths, modes)
    found = joints(frame, modes)
    assert distance_to_set(frame.distal_joints_world_mm(p, r), found) < SAME_MODE_MM
    # The fixator's own pose and its mirror, and one more isolated pair (the ring over the
    # base centre, lower): every returned mode is isolated (well conditioned).
    assert modes.count == 4
    assert np.all(condition_number(frame, modes.position_mm, modes.rotation) < 1e3)
    # Whatever else the brute force finds lies on the continuum (a singular Jacobian), far from the
    # fixator's pose (docs/paper-readings.md, "The neutral trap": 115 mm for the paper's 100 mm
    # rings).
    own = frame.distal_joints_world_mm(p, r)
    for triple in brute_force(frame, lengths, starts=600, seed=1):
        if distance_to_set(triple, found) < 1e-5:
            continue
        assert distance_to_set(triple, own[None]) > 0.9 * side_mm
        pose_p, pose_r = _fit(frame, triple)
        assert condition_number(frame, pose_p, pose_r) > 1e6


def _fit(frame: Frame, triple: Array) -> tuple[Array, Array]:
    """Rigid pose of the distal ring through three joints (Kabsch)."""
    b = frame.distal_joints_mm
    bc, wc = b.mean(axis=0), triple.mean(axis=0)
    u, _, vt = np.linalg.svd((b - bc).T @ (triple - wc))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return wc - r @ bc, r


def test_near_the_trap_the_eliminant_still_works() -> None:
    """Twisted 1e-3 rad off the Bricard pose: no continuum, the pose found."""
    frame = Frame.from_triangles([100.0] * 3, [100.0] * 3)
    for twist in (1e-6, 1e-3, 1e-2):
        p, r = np.array([0.0, 0.0, 200.0]), rot_z(np.pi / 3 + twist)
        lengths = frame.strut_lengths_mm(p, r)
        modes = assembly_modes(frame, lengths)
        check_modes(frame, lengths, modes)
        assert not modes.continuum
        assert distance_to_set(frame.distal_joints_world_mm(p, r), joints(frame, modes)) < (
            SAME_MODE_MM
        )


# ---------------------------------------------------------------------------------------------
# The paper's examples (docs/paper-readings.md, misprint 8)


def paper_frame() -> Frame:
    return Frame.from_triangles([10.0 * CM] * 3, [10.0 * CM] * 3)


def fitted_lengths(points_cm: list[list[float]]) -> Array:
    """Strut lengths of the rigid ring fitted to printed joint coordinates."""
    frame = paper_frame()
    p, r = _fit(frame, np.asarray(points_cm) * CM)
    return frame.strut_lengths_mm(p, r)


def above_base(modes: AssemblyModes) -> int:
    return int(np.count_nonzero(modes.position_mm[:, 2] > 0))


def test_example_1_mounting_has_8_modes() -> None:
    """Example 1 mounts at G1 = (-2, -2, 200) mm, rot(10, 20, 60) deg (docs/paper-readings.md,
    reading 3): 8 real modes counting the mirror images, 4 with the ring above the base."""
    frame = paper_frame()
    p, r = np.array([-2.0, -2.0, 200.0]), rot_matrix(*np.radians([10.0, 20.0, 60.0]))
    for lengths in (
        frame.strut_lengths_mm(p, r),
        np.array(TABLES["text_results"]["example1"]["L"]) * CM,  # as printed (L5 20.89)
        fitted_lengths(TABLES["table1_B_initial_final"]["initial"]),
    ):
        modes = assembly_modes(frame, lengths)
        check_modes(frame, lengths, modes)
        assert (modes.count, above_base(modes), modes.continuum) == (8, 4, False)
    exact = assembly_modes(frame, frame.strut_lengths_mm(p, r))
    assert distance_to_set(frame.distal_joints_world_mm(p, r), joints(frame, exact)) < 1e-6


def test_example_1_steps_keep_8_modes_until_the_neutral_final_pose() -> None:
    """Equal strut steps (eqs 56-58) from the mounting pose to the final pose
    G1 = (5 - 7, 6 - 8, 120 + 80) mm, Rz(60 deg): 8 modes at steps 0-9; the final pose is the
    neutral trap (a continuum and 4 isolated modes)."""
    frame = paper_frame()
    start = frame.strut_lengths_mm(
        np.array([-2.0, -2.0, 200.0]), rot_matrix(*np.radians([10.0, 20.0, 60.0]))
    )
    end = frame.strut_lengths_mm(np.array([-2.0, -2.0, 200.0]), rot_z(np.radians(60.0)))
    for i in range(11):
        modes = assembly_modes(frame, start + i / 10 * (end - start))
        if i < 10:
            assert (modes.count, modes.continuum) == (8, False)
        else:
            assert (modes.count, modes.continuum) == (4, True)


@pytest.mark.parametrize(
    ("example", "table"),
    [("example2", "table4_B_initial_final"), ("example3", "table7_B_initial_final")],
)
def test_examples_2_and_3_final_poses_have_4_modes(example: str, table: str) -> None:
    """The final (oblique) poses of Examples 2 and 3 (Tables 4 and 7, e.g. Example 2's
    B1 = (36.6, 40.7, 206.0), B2 = (-52.6, 13.2, 170.3), B3 = (5.6, -53.8, 216.3) mm): 4 real
    modes counting the mirror images, 2 above the base. Their initial pose is the neutral
    trap: all six struts 208.2 mm."""
    frame = paper_frame()
    for lengths in (
        fitted_lengths(TABLES[table]["final"]),
        np.array(TABLES["text_results"][example]["Ls"]) * CM,
    ):
        modes = assembly_modes(frame, lengths)
        check_modes(frame, lengths, modes)
        assert (modes.count, above_base(modes), modes.continuum) == (4, 2, False)
    initial = assembly_modes(frame, np.array(TABLES["text_results"][example]["L"]) * CM)
    assert initial.continuum and initial.count == 4


def test_example_2_every_step_has_4_modes() -> None:
    """Table 5's strut lengths: 4 modes at every step, the neutral step 0 with a continuum."""
    frame = paper_frame()
    for i, row in enumerate(TABLES["table5_lengths_per_step"]):
        modes = assembly_modes(frame, np.array(row) * CM)
        assert modes.count == 4
        assert modes.continuum == (i == 0)


# ---------------------------------------------------------------------------------------------
# Errors and the result type


def test_six_six_frame_is_refused() -> None:
    a = [[100 * np.cos(t), 100 * np.sin(t), 0.0] for t in np.radians([0, 40, 120, 160, 240, 280])]
    frame = Frame.from_joints(a, a)
    with pytest.raises(InvalidInputError) as info:
        assembly_modes(frame, [200.0] * 6)
    assert info.value.field == "frame"


@pytest.mark.parametrize(
    ("lengths", "struts"),
    [
        ([50.0, 300.0, 200.0, 200.0, 200.0, 200.0], ("L1", "L2")),  # |L1 - L2| > |A1A2|
        ([200.0, 200.0, 30.0, 40.0, 200.0, 200.0], ("L3", "L4")),  # L3 + L4 < |A2A3|
        ([200.0, 200.0, 200.0, 200.0, 150.0, 250.5], ("L5", "L6")),  # |L5 - L6| > |A3A1|
    ],
)
def test_struts_that_cannot_meet(lengths: list[float], struts: tuple[str, str]) -> None:
    frame = paper_frame()  # |A1A2| = |A2A3| = |A3A1| = 100 mm
    with pytest.raises(UnreachableLengthsError) as info:
        assembly_modes(frame, lengths)
    message = str(info.value)
    for name in struts:
        assert name in message
    assert "100 mm apart" in message
    assert info.value.field == "strut_lengths_mm"


def test_lengths_no_pose_has() -> None:
    """Every strut pair meets, but the 200 mm distal triangle fits nowhere on the small joint
    circles round the 100 mm base."""
    frame = Frame.from_triangles([100.0] * 3, [200.0] * 3)
    with pytest.raises(UnreachableLengthsError):
        assembly_modes(frame, [60.0] * 6)


@pytest.mark.parametrize(
    "lengths", [[200.0] * 5, [200.0] * 5 + [np.nan], [200.0] * 5 + [-1.0], [[200.0] * 6]]
)
def test_malformed_lengths(lengths: Any) -> None:
    with pytest.raises(InvalidInputError):
        assembly_modes(paper_frame(), lengths)


def test_result_is_frozen_and_deterministic() -> None:
    frame = paper_frame()
    lengths = frame.strut_lengths_mm(
        np.array([-2.0, -2.0, 200.0]), rot_matrix(*np.radians([10.0, 20.0, 60.0]))
    )
    first, second = assembly_modes(frame, lengths), assembly_modes(frame, lengths)
    assert np.array_equal(first.position_mm, second.position_mm)
    assert np.array_equal(first.rotation, second.rotation)
    with pytest.raises(dataclasses.FrozenInstanceError):
        first.continuum = True  # type: ignore[misc]


# ---------------------------------------------------------------------------------------------
# Counting modes for many length sets at once


def reference_counts(frame: Frame, lengths: Array) -> list[int]:
    """``assembly_modes(frame, l).count`` for each set, or -1 where it raises."""
    out = []
    for row in lengths:
        try:
            out.append(assembly_modes(frame, row).count)
        except UnreachableLengthsError:
            out.append(-1)
    return out


def check_counts(frame: Frame, lengths: Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The batched counts equal the per-set ones; returns them and which sets the batch
    certified (the others were handed to assembly_modes)."""
    counts = assembly_mode_counts(frame, lengths)
    assert counts.shape == (lengths.shape[0],) and counts.dtype == np.int64
    assert counts.tolist() == reference_counts(frame, lengths)
    certified, sure = certified_mode_counts(frame, lengths)
    assert np.array_equal(certified[sure], counts[sure])
    return counts, sure


def harsh_frame_and_lengths(rng: np.random.Generator, poses: int) -> tuple[Frame, Array]:
    """Strongly scalene rings, the distal ring down to 10 mm over the base and tilted up to
    60 deg (joints near the base plane: roots far from the unit circle, close pairs)."""
    while True:
        sides = [rng.uniform(80.0, 200.0) * rng.uniform(0.6, 1.4, 3) for _ in range(2)]
        if all(2 * s.max() < 0.9 * s.sum() for s in sides):
            break
    frame = Frame.from_triangles(sides[0], sides[1])
    lengths = []
    for _ in range(poses):
        p = np.array([*rng.uniform(-80.0, 80.0, 2), rng.uniform(10.0, 300.0)])
        gamma, eta = np.radians(rng.uniform(-60.0, 60.0, 2))
        r = rot_matrix(float(gamma), float(eta), float(rng.uniform(-np.pi, np.pi)))
        lengths.append(frame.strut_lengths_mm(p, r))
    return frame, np.array(lengths)


@pytest.mark.parametrize("example", paper.EXAMPLES)
def test_counts_along_the_paper_paths(example: str) -> None:
    """Equal strut steps (plan_correction, 10 steps): 8 modes at Example 1's steps 0-9, 4 at
    steps 1-10 of Examples 2 and 3, all certified by the batch; the neutral Bricard step
    (Example 1's last, the others' first) is left to assembly_modes: 4 isolated modes. The
    plan reports the same counts."""
    frame = paper.frame(example)
    plan = plan_correction(frame, paper.measurements(example), paper.options(10))
    lengths = plan.motion.lengths_mm
    assert lengths.shape == (11, 6)
    counts, sure = check_counts(frame, lengths)
    neutral = 10 if example == "example1" else 0
    expected = [8] * 10 + [4] if example == "example1" else [4] * 11
    assert counts.tolist() == expected
    assert plan.real_assembly_modes == tuple(expected)
    assert np.nonzero(~sure)[0].tolist() == [neutral]
    assert assembly_modes(frame, lengths[neutral]).continuum


def test_counts_on_a_long_paper_path() -> None:
    """Example 1 in 200 steps: the steps next to the neutral final pose have a nearly
    degenerate eliminant, and all but the final one are still certified."""
    frame = paper.frame("example1")
    options = CorrectionOptions(
        steps=200,
        max_rate_mm_per_day=paper.NO_RATE_LIMIT_MM_PER_DAY,
        count_assembly_modes=False,
        overrides=paper.PAPER_OVERRIDES,
    )
    lengths = plan_correction(frame, paper.measurements("example1"), options).motion.lengths_mm
    counts = assembly_mode_counts(frame, lengths)
    assert counts.tolist() == [8] * 200 + [4]
    _, sure = certified_mode_counts(frame, lengths)
    assert np.nonzero(~sure)[0].tolist() == [200]
    ends = [0, 100, 197, 198, 199, 200]
    assert counts[ends].tolist() == reference_counts(frame, lengths[ends])


def test_counts_on_random_frames() -> None:
    rng = np.random.default_rng(20240917)
    total = fallback = 0
    seen = set()
    for _ in range(50):
        frame = random_frame(rng)
        lengths = np.array([frame.strut_lengths_mm(*random_pose(rng)) for _ in range(8)])
        counts, sure = check_counts(frame, lengths)
        seen.update(counts.tolist())
        total += lengths.shape[0]
        fallback += int(np.count_nonzero(~sure))
    assert len(seen) >= 2
    assert fallback <= 0.02 * total  # the batch does the work


def test_counts_on_harsh_frames() -> None:
    rng = np.random.default_rng(31)
    total = fallback = 0
    for _ in range(50):
        frame, lengths = harsh_frame_and_lengths(rng, 6)
        _, sure = check_counts(frame, lengths)
        total += lengths.shape[0]
        fallback += int(np.count_nonzero(~sure))
    assert fallback <= 0.1 * total
    for frame, lengths in harsh_cases():  # incl. the symmetric frame with 16 real modes
        check_counts(frame, lengths[None])


def test_counts_next_to_folds() -> None:
    """Along straight paths in length space the number of modes changes where two modes meet
    (a fold: a double root of the eliminant, a singular Jacobian). Sets ever closer to the
    folds (1e-3 to 1e-9 of a step of 1/40 of the path) are counted as assembly_modes counts
    them; the closest ones are left to it."""
    rng = np.random.default_rng(4)
    folds = 0
    fallback = 0
    for _ in range(6):
        frame = random_frame(rng)
        start, end = (frame.strut_lengths_mm(*random_pose(rng)) for _ in range(2))
        lam = np.linspace(0.0, 1.0, 41)
        path = start + lam[:, None] * (end - start)
        counts = check_counts(frame, path)[0].tolist()
        for i in np.nonzero(np.diff(counts))[0][:2]:
            lo, hi = float(lam[i]), float(lam[i + 1])
            low_count = counts[i]
            for _ in range(30):  # bisect to the fold, with assembly_modes as the judge
                mid = 0.5 * (lo + hi)
                if reference_counts(frame, (start + mid * (end - start))[None])[0] == low_count:
                    lo = mid
                else:
                    hi = mid
            step = float(lam[1])
            near = [lo - d * step for d in (1e-3, 1e-6, 1e-9)]
            near += [hi + d * step for d in (1e-9, 1e-6, 1e-3)]
            sets = start + np.array(near)[:, None] * (end - start)
            _, sure = check_counts(frame, sets)
            folds += 1
            fallback += int(np.count_nonzero(~sure))
    assert folds >= 2
    assert fallback >= 1  # the fallback was exercised


def test_counts_in_and_near_the_neutral_trap() -> None:
    """The Bricard configuration (continuum, eliminant identically zero) and twists off it
    down to 1e-9 rad, for several ring sizes and heights."""
    for side, position in ((100.0, (0.0, 0.0, 200.0)), (150.0, (20.0, -10.0, 250.0))):
        frame = Frame.from_triangles([side] * 3, [side] * 3)
        twists = [0.0, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 0.1]
        lengths = np.array(
            [frame.strut_lengths_mm(np.array(position), rot_z(np.pi / 3 + t)) for t in twists]
        )
        _, sure = check_counts(frame, lengths)
        assert not sure[0]  # the trap itself is assembly_modes' sweep


def test_counts_raise_as_assembly_modes_does() -> None:
    frame = paper_frame()
    good = frame.strut_lengths_mm(np.array([0.0, 0.0, 200.0]), rot_z(np.radians(50.0)))
    bad = np.array([200.0, 200.0, 30.0, 40.0, 200.0, 200.0])  # L3 + L4 < |A2A3|
    with pytest.raises(UnreachableLengthsError) as expected:
        assembly_modes(frame, bad)
    with pytest.raises(UnreachableLengthsError) as info:
        assembly_mode_counts(frame, np.array([good, bad, good]))
    assert str(info.value) == str(expected.value)
    nowhere = Frame.from_triangles([100.0] * 3, [200.0] * 3)
    with pytest.raises(UnreachableLengthsError):
        assembly_mode_counts(nowhere, [[60.0] * 6])


@pytest.mark.parametrize(
    "lengths",
    [[200.0] * 6, [[200.0] * 5], [[200.0] * 5 + [np.nan]], [[200.0] * 5 + [-1.0]], [[[200.0] * 6]]],
)
def test_counts_of_malformed_lengths(lengths: Any) -> None:
    with pytest.raises(InvalidInputError) as info:
        assembly_mode_counts(paper_frame(), lengths)
    assert info.value.field == "strut_lengths_mm"


def test_counts_refuse_a_six_six_frame_and_accept_no_sets() -> None:
    a = [[100 * np.cos(t), 100 * np.sin(t), 0.0] for t in np.radians([0, 40, 120, 160, 240, 280])]
    with pytest.raises(InvalidInputError) as info:
        assembly_mode_counts(Frame.from_joints(a, a), [[200.0] * 6])
    assert info.value.field == "frame"
    empty = assembly_mode_counts(paper_frame(), np.zeros((0, 6)))
    assert empty.shape == (0,) and empty.dtype == np.int64


def test_counts_do_not_depend_on_the_batch() -> None:
    """Chunks of the batch, the order and the company of a set change nothing."""
    rng = np.random.default_rng(12)
    frame = random_frame(rng)
    lengths = np.array([frame.strut_lengths_mm(*random_pose(rng)) for _ in range(7)])
    whole = assembly_mode_counts(frame, lengths)
    assert np.array_equal(assembly_mode_counts(frame, lengths[::-1]), whole[::-1])
    assert [int(assembly_mode_counts(frame, row[None])[0]) for row in lengths] == whole.tolist()
    assert np.array_equal(assembly_mode_counts(frame, lengths, chunk_size=3), whole)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    proximal=st.lists(st.floats(80.0, 200.0), min_size=3, max_size=3),
    distal=st.lists(st.floats(80.0, 200.0), min_size=3, max_size=3),
    poses=st.lists(
        st.tuples(
            st.floats(-40.0, 40.0),
            st.floats(-40.0, 40.0),
            st.floats(60.0, 300.0),
            st.floats(-40.0, 40.0),
            st.floats(-40.0, 40.0),
            st.floats(-180.0, 180.0),
        ),
        min_size=1,
        max_size=4,
    ),
)
def test_counts_equal_assembly_modes(
    proximal: list[float], distal: list[float], poses: list[tuple[float, ...]]
) -> None:
    for s in (proximal, distal):
        if 2 * max(s) > 0.9 * sum(s):
            return
    frame = Frame.from_triangles(proximal, distal)
    lengths = np.array(
        [
            frame.strut_lengths_mm(np.array([x, y, z]), rot_matrix(*np.radians([g, e, a])))
            for x, y, z, g, e, a in poses
        ]
    )
    check_counts(frame, lengths)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
    st.lists(st.floats(-300.0, 300.0), min_size=3, max_size=3),
)
def test_a_triangle_frame_gives_the_pose_of_its_image(
    rotation_vector: list[float], position_mm: list[float]
) -> None:
    """The count's Newton start: the pose carrying the ring's three joints onto their image
    under a known pose is that pose (Rodrigues' rotation of the drawn vector, the drawn
    position), to rounding; a degenerate image has no pose (NaN, which the count's check of
    the start's strut lengths then refuses)."""
    angles = np.radians([30.0, 150.0, 270.0])  # a ring's three joints, 60 mm from its centre
    local = np.stack([60.0 * np.cos(angles), 60.0 * np.sin(angles), np.zeros(3)], axis=1)
    rotation = exp_so3(np.array(rotation_vector))
    world = (np.array(position_mm) + local @ rotation.T)[None]
    p, r = kernels.triangle_poses(local, world)
    assert np.allclose(r[0], rotation, atol=1e-12)
    assert np.allclose(p[0], position_mm, atol=1e-9)
    p, r = kernels.triangle_poses(local, np.zeros((1, 3, 3)))
    assert np.isnan(p).all() and np.isnan(r).all()
