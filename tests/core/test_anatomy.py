"""The deformity in clinical words against the paper's measurements.

Expected values are derived by hand from the frame definition (docs/conventions.md): with A1
anterior on a right limb, x is anterior and y = z x x is lateral; each other side and A1
direction follows by turning that picture (the table below), never from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from gsfixator_core import Frame, Measurements, mounting_solution
from gsfixator_core.geometry.rotation import rot_matrix
from gsfixator_core.inputs.anatomy import (
    ClinicalDeformity,
    PaperDeformity,
    clinical_deformity,
    paper_deformity,
)

# (side, A1 angle) -> the anatomical direction of +x and of +y, as words with a sign.
FRAME_WORDS = {
    ("right", 0.0): ("anterior", "lateral"),
    ("left", 0.0): ("anterior", "medial"),
    ("right", 90.0): ("lateral", "posterior"),
    ("left", 90.0): ("lateral", "anterior"),
    ("right", 180.0): ("posterior", "medial"),
    ("left", 180.0): ("posterior", "lateral"),
    ("right", -90.0): ("medial", "anterior"),
    ("left", -90.0): ("medial", "posterior"),
}
OPPOSITE = {
    "anterior": "posterior",
    "posterior": "anterior",
    "medial": "lateral",
    "lateral": "medial",
}


def component(word: str, side: str, a1: float) -> tuple[int, float]:
    """Which axis of Gxyz (0 = x, 1 = y) the direction ``word`` lies on, and its sign."""
    x_word, y_word = FRAME_WORDS[(side, a1)]
    for axis, axis_word in enumerate((x_word, y_word)):
        if word == axis_word:
            return axis, 1.0
        if word == OPPOSITE[axis_word]:
            return axis, -1.0
    raise AssertionError(word)


CASES = sorted(FRAME_WORDS)


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_varus_tilts_the_distal_axis_medially(side: str, a1: float) -> None:
    got = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, varus_deg=12.0))  # type: ignore[arg-type]
    axis, sign = component("medial", side, a1)
    betas = (got.beta_AP_deg, got.beta_L_deg)
    assert betas[axis] == pytest.approx(sign * 12.0, abs=1e-9)
    assert betas[1 - axis] == pytest.approx(0.0, abs=1e-9)
    assert (got.delta_Ax_deg, got.e_x_mm, got.e_y_mm, got.e_z_mm) == pytest.approx(
        (0, 0, 0, 0), abs=1e-9
    )


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_procurvatum_tilts_the_distal_axis_posteriorly(side: str, a1: float) -> None:
    got = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, procurvatum_deg=8.0))  # type: ignore[arg-type]
    axis, sign = component("posterior", side, a1)
    betas = (got.beta_AP_deg, got.beta_L_deg)
    assert betas[axis] == pytest.approx(sign * 8.0, abs=1e-9)
    assert betas[1 - axis] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("side", "a1"), CASES)
@pytest.mark.parametrize("word", ["medial", "lateral", "anterior", "posterior"])
def test_translation_is_the_distal_end_displacement(side: str, a1: float, word: str) -> None:
    kwargs = {
        "medial": {"medial_translation_mm": 4.0},
        "lateral": {"medial_translation_mm": -4.0},
        "anterior": {"anterior_translation_mm": 4.0},
        "posterior": {"anterior_translation_mm": -4.0},
    }[word]
    got = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, **kwargs))  # type: ignore[arg-type]
    axis, sign = component(word, side, a1)
    e = (got.e_x_mm, got.e_y_mm)
    assert e[axis] == pytest.approx(sign * 4.0, abs=1e-12)
    assert e[1 - axis] == pytest.approx(0.0, abs=1e-12)
    assert got.e_z_mm == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_short_is_a_negative_axial_opening(side: str, a1: float) -> None:
    # z runs distally: a distal end lying 20 mm proximal to the proximal end is e_z = -20.
    got = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, short_mm=20.0))  # type: ignore[arg-type]
    assert (got.e_x_mm, got.e_y_mm, got.e_z_mm) == pytest.approx((0.0, 0.0, -20.0), abs=1e-12)


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_internal_rotation_sign_about_the_limb_axis(side: str, a1: float) -> None:
    # Right-handed about z (distal): +delta_Ax turns anterior towards y of an A1-anterior
    # frame, which is lateral on a right limb (external) and medial on a left (internal).
    got = paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, internal_rotation_deg=10.0))  # type: ignore[arg-type]
    assert got.delta_Ax_deg == pytest.approx(-10.0 if side == "right" else 10.0, abs=1e-9)


def test_round_trip_for_random_deformities() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        side = "right" if rng.random() < 0.5 else "left"
        prox = rot_matrix(*np.radians(rng.uniform(-15, 15, 3)))
        d = ClinicalDeformity(
            side=side,
            a1_angle_deg=float(rng.uniform(-180, 180)),
            varus_deg=float(rng.uniform(-30, 30)),
            procurvatum_deg=float(rng.uniform(-30, 30)),
            internal_rotation_deg=float(rng.uniform(-40, 40)),
            medial_translation_mm=float(rng.uniform(-20, 20)),
            anterior_translation_mm=float(rng.uniform(-20, 20)),
            short_mm=float(rng.uniform(-20, 30)),
        )
        for proximal in (None, prox):
            back = clinical_deformity(
                paper_deformity(d, proximal), d.side, d.a1_angle_deg, proximal
            )
            for name in (
                "varus_deg",
                "procurvatum_deg",
                "internal_rotation_deg",
                "medial_translation_mm",
                "anterior_translation_mm",
                "short_mm",
            ):
                assert getattr(back, name) == pytest.approx(getattr(d, name), abs=1e-9)


def _case1(paper: PaperDeformity) -> Measurements:
    return Measurements(
        mounting_case=1,
        b_mm=150.0,
        c_L_mm=120.0,
        q_x_mm=0.0,
        q_y_mm=0.0,
        r_x_mm=0.0,
        r_y_mm=0.0,
        delta_0_deg=60.0,
        beta_AP_deg=paper.beta_AP_deg,
        beta_L_deg=paper.beta_L_deg,
        delta_Ax_deg=paper.delta_Ax_deg,
        e_x_mm=paper.e_x_mm,
        e_y_mm=paper.e_y_mm,
        e_z_mm=paper.e_z_mm,
    )


@pytest.mark.parametrize(("side", "a1"), CASES)
def test_corrections_move_the_distal_ring_the_right_way(side: str, a1: float) -> None:
    frame = Frame.from_triangles([170.0] * 3, [170.0] * 3)
    direction = {}
    for word in ("anterior", "lateral"):
        axis, sign = component(word, side, a1)
        v = np.zeros(3)
        v[axis] = sign
        direction[word] = v

    def move(**kwargs: float) -> tuple[np.ndarray, np.ndarray]:
        m = mounting_solution(
            frame, _case1(paper_deformity(ClinicalDeformity(side=side, a1_angle_deg=a1, **kwargs)))
        )  # type: ignore[arg-type]
        return m.final_position_mm - m.initial_position_mm, m.initial_rotation.T @ m.final_rotation

    # A varus correction moves the distal ring centre laterally, a procurvatum one anteriorly.
    assert move(varus_deg=12.0)[0] @ direction["lateral"] > 10.0
    assert move(procurvatum_deg=8.0)[0] @ direction["anterior"] > 5.0
    # A medial translation is corrected by a lateral move of that size.
    shift = move(medial_translation_mm=4.0)[0]
    np.testing.assert_allclose(shift, 4.0 * direction["lateral"], atol=1e-9)
    # short 20 lengthens the ring-to-ring distance by 20 mm.
    np.testing.assert_allclose(move(short_mm=20.0)[0], [0.0, 0.0, 20.0], atol=1e-9)
    # An internal rotation is corrected by an external one of that angle: about +z (distal)
    # external is negative on a right limb, positive on a left.
    _, turn = move(internal_rotation_deg=10.0)
    angle = np.degrees(np.arctan2(turn[1, 0], turn[0, 0]))
    assert angle == pytest.approx(10.0 if side == "right" else -10.0, abs=1e-9)


def test_the_clinical_vocabulary_is_the_deformitys_own_fields() -> None:
    """CLINICAL_COMPONENTS names exactly the signed fields of ClinicalDeformity, in order, and
    each word pair once."""
    import dataclasses

    from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS, CLINICAL_NAMES, ClinicalDeformity

    fields = [f.name for f in dataclasses.fields(ClinicalDeformity)]
    assert fields[:2] == ["side", "a1_angle_deg"] and fields[2:] == list(CLINICAL_NAMES)
    assert all(c.name.endswith(f"_{c.unit}") for c in CLINICAL_COMPONENTS)
    words = [w for c in CLINICAL_COMPONENTS for w in (c.positive, c.negative)]
    assert len(set(words)) == 12
