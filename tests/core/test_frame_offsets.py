"""The four frame offsets against the paper's b, q_x, q_y.

Expected values come from the geometry, written here: the offsets place the ring centre G
relative to the origin K (the proximal fragment's end at the osteotomy); the paper places the
bone relative to the ring, GK = (q_x, q_y, b) in cases 1 and 2. So a ring 10 mm medial of the
origin puts the bone 10 mm lateral of the ring's centre, a ring 40 mm proximal of the origin
makes b = 40. Where +x and +y point on the patient is the table of docs/conventions.md,
copied below, never the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.inputs.frame_offsets import FrameOffsets, paper_mounting, ring_a1_angle_deg
from tests.core.test_anatomy import FRAME_WORDS, OPPOSITE

# (side, A1 angle) -> the anatomical direction of +x and of +y: the table of
# docs/conventions.md, as the deformity's tests write it.
CASES = sorted(FRAME_WORDS)


def direction(word: str, side: str, a1: float) -> np.ndarray:
    """The unit vector of ``word`` in the ring's xy plane, read off the table."""
    x_word, y_word = FRAME_WORDS[(side, a1)]
    out = np.zeros(2)
    for axis, axis_word in enumerate((x_word, y_word)):
        if word == axis_word:
            out[axis] = 1.0
        elif word == OPPOSITE[axis_word]:
            out[axis] = -1.0
    assert np.count_nonzero(out) == 1
    return out


def q_of(offsets: FrameOffsets, side: str, a1: float) -> tuple[np.ndarray, float]:
    got = paper_mounting(offsets, side, a1)  # type: ignore[arg-type]
    return np.array([got.q_x_mm, got.q_y_mm]), got.b_mm


@pytest.mark.parametrize(("side", "a1"), CASES)
@pytest.mark.parametrize(
    ("offsets", "bone_word", "mm"),
    [
        (FrameOffsets(medial_mm=10.0, proximal_mm=40.0), "lateral", 10.0),
        (FrameOffsets(medial_mm=-7.0, proximal_mm=40.0), "medial", 7.0),
        (FrameOffsets(anterior_mm=10.0, proximal_mm=40.0), "posterior", 10.0),
        (FrameOffsets(anterior_mm=-4.0, proximal_mm=40.0), "anterior", 4.0),
    ],
)
def test_a_ring_offset_one_way_puts_the_bone_the_other_way(
    side: str, a1: float, offsets: FrameOffsets, bone_word: str, mm: float
) -> None:
    q, b = q_of(offsets, side, a1)
    np.testing.assert_allclose(q, mm * direction(bone_word, side, a1), atol=1e-12)
    assert b == pytest.approx(40.0, abs=1e-12)


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_the_axial_offset_is_the_proximal_fragment_length(side: str, a1: float) -> None:
    q, b = q_of(FrameOffsets(proximal_mm=55.0), side, a1)
    assert b == pytest.approx(55.0, abs=1e-12)
    np.testing.assert_allclose(q, [0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_the_offsets_add(side: str, a1: float) -> None:
    offsets = FrameOffsets(medial_mm=5.0, anterior_mm=-3.0, proximal_mm=40.0)
    q, b = q_of(offsets, side, a1)
    expected = 5.0 * direction("lateral", side, a1) + 3.0 * direction("anterior", side, a1)
    np.testing.assert_allclose(q, expected, atol=1e-12)
    assert b == pytest.approx(40.0, abs=1e-12)


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("a1", [0.0, 90.0, 180.0, -90.0])
def test_a_rotary_offset_of_90_deg_external_is_the_next_a1_direction(side: str, a1: float) -> None:
    # External turns anterior towards lateral on either side: A1 anterior -> lateral ->
    # posterior -> medial -> anterior.
    following = {0.0: 90.0, 90.0: 180.0, 180.0: -90.0, -90.0: 0.0}[a1]
    turned = FrameOffsets(
        medial_mm=10.0, anterior_mm=6.0, proximal_mm=40.0, external_rotation_deg=90
    )
    q, _ = q_of(turned, side, a1)
    expected = 10.0 * direction("lateral", side, following) + 6.0 * direction(
        "posterior", side, following
    )
    np.testing.assert_allclose(q, expected, atol=1e-12)
    # And 90 deg internal is the direction before it.
    before = {v: k for k, v in {0.0: 90.0, 90.0: 180.0, 180.0: -90.0, -90.0: 0.0}.items()}[a1]
    q_in, _ = q_of(
        FrameOffsets(medial_mm=10.0, proximal_mm=40.0, external_rotation_deg=-90.0), side, a1
    )
    np.testing.assert_allclose(q_in, 10.0 * direction("lateral", side, before), atol=1e-12)


def test_a_small_external_rotary_offset_turns_a1_towards_lateral() -> None:
    # Right limb, A1 said anterior, the ring turned 30 deg external: A1 (+x) lies 30 deg from
    # anterior towards lateral, so lateral lies 60 deg from +x towards +y (which is the
    # lateral-posterior quadrant, +y = z x x). A ring 10 mm medial puts the bone 10 mm
    # lateral: q = 10 (cos 60, sin 60).
    got = paper_mounting(
        FrameOffsets(medial_mm=10.0, proximal_mm=40.0, external_rotation_deg=30.0), "right", 0.0
    )
    assert (got.q_x_mm, got.q_y_mm) == pytest.approx((5.0, 10.0 * math.sin(math.radians(60))))
    assert got.a1_angle_deg == pytest.approx(30.0)
    # On a left limb +y is medial, so lateral lies 60 deg from +x towards -y.
    left = paper_mounting(
        FrameOffsets(medial_mm=10.0, proximal_mm=40.0, external_rotation_deg=30.0), "left", 0.0
    )
    assert (left.q_x_mm, left.q_y_mm) == pytest.approx((5.0, -10.0 * math.sin(math.radians(60))))


def test_the_ring_angle_wraps_to_a_half_turn() -> None:
    assert ring_a1_angle_deg(180.0, 10.0) == pytest.approx(-170.0)
    assert ring_a1_angle_deg(-90.0, -90.0) == pytest.approx(180.0)
    assert ring_a1_angle_deg(0.0, -5.0) == pytest.approx(-5.0)


def test_case_3_reads_the_offsets_along_the_oblique_proximal_fragment() -> None:
    # Proximal fragment tilted 10 deg on the AP view (beta'_AP = 10, beta'_L = 0): the
    # proximal bone frame is Ry(10), x' = (cos 10, 0, -sin 10), y' = y, z' = (sin 10, 0, cos 10).
    # Right limb, A1 anterior: anterior = x', lateral = y'. Ring 10 mm medial, 10 mm anterior
    # and 40 mm proximal of K: K - G = 10 y' - 10 x' + 40 z'. Its z is 10 sin 10 + 40 cos 10 =
    # b cos 10, so b = 40 + 10 tan 10; q_x = -10 cos 10 + 40 sin 10 - b sin 10 = -10 / cos 10;
    # q_y = 10.
    t = math.radians(10.0)
    prox = np.array(
        [[math.cos(t), 0.0, math.sin(t)], [0.0, 1.0, 0.0], [-math.sin(t), 0.0, math.cos(t)]]
    )
    got = paper_mounting(
        FrameOffsets(medial_mm=10.0, anterior_mm=10.0, proximal_mm=40.0), "right", 0.0, prox
    )
    assert got.b_mm == pytest.approx(40.0 + 10.0 * math.tan(t), abs=1e-12)
    assert got.q_x_mm == pytest.approx(-10.0 / math.cos(t), abs=1e-12)
    assert got.q_y_mm == pytest.approx(10.0, abs=1e-12)


def test_a_ring_distal_of_the_osteotomy_is_refused_at_the_axial_offset() -> None:
    with pytest.raises(InvalidInputError) as info:
        paper_mounting(FrameOffsets(proximal_mm=-20.0), "right", 0.0)
    assert info.value.field == "frame_offsets.axial"
    assert "20.0 mm distal" in str(info.value)


def test_a_rotary_offset_beyond_a_quarter_turn_is_refused() -> None:
    with pytest.raises(InvalidInputError) as info:
        paper_mounting(FrameOffsets(proximal_mm=20.0, external_rotation_deg=120.0), "right", 0.0)
    assert info.value.field == "frame_offsets.rotary"
