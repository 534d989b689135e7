"""Landmarks on synthetic radiographs give back the geometry they were drawn from.

Each test draws a limb in three dimensions, in the reference ring's anatomical frame
(anterior, lateral, distal; origin at the ring centre G): the proximal fragment's axis and its
end K, the distal fragment's axis and its end G1', joint A1 on the ring. The AP view projects
it along anterior (it shows lateral and distal), the lateral view along lateral (anterior and
distal), each with its own magnification, detector pixel, turn of the image and side on the
image's right; a landmark is placed at the projected point. The expected values are the
drawing's own numbers (the clinical words of docs/conventions.md define the drawn distal
axis and opening), never the code's output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.inputs.calibration import scale_from_known_length, scale_from_pixel_spacing
from gsfixator_core.inputs.landmarks import ViewLandmarks, landmark_deformity

RING_DIAMETER_MM = 180.0
A1_RADIUS_MM = 98.0


@dataclass(frozen=True)
class Camera:
    """A parallel projection: magnification, detector pixel, image turn, what is on the right."""

    view: str
    magnification: float
    detector_mm_per_px: float
    turn_deg: float
    image_right: str
    centre_px: tuple[float, float] = (900.0, 700.0)

    def project(self, point: np.ndarray) -> np.ndarray:
        """Image pixels of a point given as (anterior, lateral, distal) mm from G."""
        in_plane = point[1] if self.view == "ap" else point[0]
        positive = {"ap": "lateral", "lateral": "anterior"}[self.view]
        x = in_plane if self.image_right == positive else -in_plane
        y = point[2]  # distal downwards on the image
        t = np.radians(self.turn_deg)
        turned = np.array([np.cos(t) * x - np.sin(t) * y, np.sin(t) * x + np.cos(t) * y])
        return np.array(self.centre_px) + turned * self.magnification / self.detector_mm_per_px

    def ring_diameter_px(self) -> np.ndarray:
        """The two ends of the ring's projected diameter (the ring seen edge-on)."""
        half = RING_DIAMETER_MM / 2
        if self.view == "ap":
            ends = (np.array([0.0, -half, 0.0]), np.array([0.0, half, 0.0]))
        else:
            ends = (np.array([-half, 0.0, 0.0]), np.array([half, 0.0, 0.0]))
        return np.stack([self.project(e) for e in ends])


@dataclass(frozen=True)
class Limb:
    """A drawn limb: points in (anterior, lateral, distal) mm from the ring centre."""

    proximal_end: np.ndarray
    proximal_axis: np.ndarray
    distal_end: np.ndarray
    distal_axis: np.ndarray
    a1_angle_deg: float
    distal_ring_centre: np.ndarray | None = None
    b1: np.ndarray | None = None

    def landmarks(self, camera: Camera, mm_per_px: tuple[float, float]) -> ViewLandmarks:
        p = self.proximal_axis / np.linalg.norm(self.proximal_axis)
        d = self.distal_axis / np.linalg.norm(self.distal_axis)
        theta = np.radians(self.a1_angle_deg)
        a1 = A1_RADIUS_MM * np.array([np.cos(theta), np.sin(theta), 0.0])
        return ViewLandmarks(
            view=camera.view,  # type: ignore[arg-type]
            mm_per_px=mm_per_px,
            image_right=camera.image_right,  # type: ignore[arg-type]
            proximal_axis_px=[
                camera.project(self.proximal_end - 120 * p),
                camera.project(self.proximal_end - 30 * p),
            ],
            distal_axis_px=[
                camera.project(self.distal_end + 100 * d),
                camera.project(self.distal_end + 25 * d),
            ],
            proximal_end_px=camera.project(self.proximal_end),
            distal_end_px=camera.project(self.distal_end),
            ring_centre_px=camera.project(np.zeros(3)),
            ring_plane_px=camera.ring_diameter_px(),
            a1_px=camera.project(a1),
            distal_ring_centre_px=None
            if self.distal_ring_centre is None
            else camera.project(self.distal_ring_centre),
            b1_px=None if self.b1 is None else camera.project(self.b1),
        )


AP = Camera("ap", magnification=1.12, detector_mm_per_px=0.15, turn_deg=4.0, image_right="medial")
LATERAL = Camera(
    "lateral", magnification=1.18, detector_mm_per_px=0.139, turn_deg=-3.0, image_right="anterior"
)


def clinical_limb(a1_angle_deg: float, distal_of_ring_mm: float = 45.0) -> Limb:
    """K 6 mm posterior, 9 mm lateral and 45 mm (or as given) distal of G, the proximal
    fragment along the ring axis; the distal fragment in 12 deg varus and 7 deg recurvatum, its
    end 4 mm medial, 3 mm posterior and 15 mm short (docs/conventions.md: the distal axis is
    distal - tan(varus) lateral - tan(procurvatum) anterior, the opening -medial lateral +
    anterior anterior - short distal)."""
    k = np.array([-6.0, 9.0, distal_of_ring_mm])
    varus, procurvatum = np.radians(12.0), np.radians(-7.0)
    d = np.array([-np.tan(procurvatum), -np.tan(varus), 1.0])
    opening = np.array([-3.0, -4.0, -15.0])
    return Limb(k, np.array([0.0, 0.0, 1.0]), k + opening, d, a1_angle_deg)


def drawn_clinical(limb: Limb) -> dict[str, float]:
    """The deformity a drawn limb shows in clinical terms, read back from its geometry by
    docs/conventions.md's definitions (for a proximal fragment along the ring axis, as
    :func:`clinical_limb` draws it): the distal axis is ``distal - tan(varus) lateral -
    tan(procurvatum) anterior``, the opening ``G1' - K`` is ``-medial lateral + anterior
    anterior - short distal``; degrees and mm, signed as :class:`ClinicalDeformity` is."""
    p = limb.proximal_axis / np.linalg.norm(limb.proximal_axis)
    assert np.allclose(p, [0.0, 0.0, 1.0]), "the proximal fragment must lie along the ring axis"
    d = limb.distal_axis / limb.distal_axis[2]
    opening = limb.distal_end - limb.proximal_end
    return {
        "varus_deg": float(np.degrees(np.arctan(-d[1]))),
        "procurvatum_deg": float(np.degrees(np.arctan(-d[0]))),
        "medial_translation_mm": float(-opening[1]),
        "anterior_translation_mm": float(opening[0]),
        "short_mm": float(-opening[2]),
    }


def ring_scale(camera: Camera) -> tuple[float, float]:
    return scale_from_known_length(camera.ring_diameter_px(), RING_DIAMETER_MM)


@pytest.mark.parametrize(
    ("side", "a1_angle_deg"), [("right", 20.0), ("left", -100.0), ("left", 175.0), ("right", 0.0)]
)
def test_ring_calibrated_views_give_back_the_drawn_deformity(
    side: str, a1_angle_deg: float
) -> None:
    limb = clinical_limb(a1_angle_deg)
    got = landmark_deformity(
        limb.landmarks(AP, ring_scale(AP)),
        limb.landmarks(LATERAL, ring_scale(LATERAL)),
        side,  # type: ignore[arg-type]
        internal_rotation_deg=-5.0,
    )
    d = got.deformity
    assert d.varus_deg == pytest.approx(12.0, abs=0.5)
    assert d.procurvatum_deg == pytest.approx(-7.0, abs=0.5)
    assert d.internal_rotation_deg == -5.0
    assert d.medial_translation_mm == pytest.approx(4.0, abs=0.5)
    assert d.anterior_translation_mm == pytest.approx(-3.0, abs=0.5)
    assert d.short_mm == pytest.approx(15.0, abs=0.5)
    assert got.a1_angle_deg == pytest.approx(a1_angle_deg, abs=0.5)
    # The ring centre relative to K: 6 mm anterior, 9 mm medial, 45 mm proximal.
    assert got.offsets.anterior_mm == pytest.approx(6.0, abs=1.0)
    assert got.offsets.lateral_mm == pytest.approx(-9.0, abs=1.0)
    assert got.offsets.proximal_mm == pytest.approx(45.0, abs=1.0)
    assert got.beta_AP_prox_deg == pytest.approx(0.0, abs=1e-9)
    assert got.beta_L_prox_deg == pytest.approx(0.0, abs=1e-9)
    # Exact drawing, exact calibration: the views agree to rounding.
    assert got.view_disagreement_mm == pytest.approx(0.0, abs=1e-9)


def test_landmarks_on_whole_pixels_stay_within_half_a_degree_and_half_a_millimetre() -> None:
    # A click lands on a whole pixel: every landmark rounded, the tolerances still hold.
    limb = clinical_limb(20.0)

    def clicked(view: ViewLandmarks) -> ViewLandmarks:
        fields = {
            name: np.round(np.asarray(value))
            for name, value in view.__dict__.items()
            if name.endswith("_px") and name != "mm_per_px" and value is not None
        }
        return ViewLandmarks(**{**view.__dict__, **fields})

    got = landmark_deformity(
        clicked(limb.landmarks(AP, ring_scale(AP))),
        clicked(limb.landmarks(LATERAL, ring_scale(LATERAL))),
        "right",
    ).deformity
    assert (got.varus_deg, got.procurvatum_deg) == pytest.approx((12.0, -7.0), abs=0.5)
    assert (got.medial_translation_mm, got.anterior_translation_mm, got.short_mm) == (
        pytest.approx((4.0, -3.0, 15.0), abs=0.5)
    )


def test_rotary_offset_is_the_turn_from_the_nearest_named_direction() -> None:
    limb = clinical_limb(20.0)
    got = landmark_deformity(
        limb.landmarks(AP, ring_scale(AP)), limb.landmarks(LATERAL, ring_scale(LATERAL)), "right"
    )
    # 20 deg from anterior towards lateral: anterior, turned 20 deg externally.
    assert got.offsets.a1_direction == "anterior"
    assert got.offsets.external_rotary_deg == pytest.approx(20.0, abs=0.5)
    limb = clinical_limb(-100.0)
    got = landmark_deformity(
        limb.landmarks(AP, ring_scale(AP)), limb.landmarks(LATERAL, ring_scale(LATERAL)), "left"
    )
    # -100 deg: 10 deg past medial, away from anterior: medial, 10 deg internally.
    assert got.offsets.a1_direction == "medial"
    assert got.offsets.external_rotary_deg == pytest.approx(-10.0, abs=0.5)


def gxyz(vector: np.ndarray, side: str, a1_angle_deg: float) -> np.ndarray:
    """(anterior, lateral, distal) components in Gxyz, by docs/conventions.md:
    x = cos(theta) anterior + sin(theta) lateral, y = s (-sin(theta) anterior + cos(theta)
    lateral), z = distal."""
    s = 1.0 if side == "right" else -1.0
    t = np.radians(a1_angle_deg)
    a, lat, dist = vector
    return np.array([np.cos(t) * a + np.sin(t) * lat, s * (-np.sin(t) * a + np.cos(t) * lat), dist])


def test_ball_and_pixel_spacing_calibrations_give_the_paper_measurements_of_an_oblique_limb() -> (
    None
):
    # Both fragments oblique to the ring (mounting case 3): the paper's measurements in Gxyz
    # are the drawn axes' angles and the drawn opening.
    side, a1 = "left", 35.0
    limb = Limb(
        proximal_end=np.array([4.0, -7.0, 60.0]),
        proximal_axis=np.array([0.08, -0.05, 1.0]),
        distal_end=np.array([9.0, -2.0, 48.0]),
        distal_axis=np.array([-0.2, 0.15, 1.0]),
        a1_angle_deg=a1,
    )
    ball_mm = 25.0
    ball_px = ball_mm * AP.magnification / AP.detector_mm_per_px
    ap_scale = scale_from_known_length([[100.0, 200.0], [100.0 + ball_px, 200.0]], ball_mm)
    lateral_scale = scale_from_pixel_spacing(
        [LATERAL.detector_mm_per_px] * 2, LATERAL.magnification
    )
    got = landmark_deformity(
        limb.landmarks(AP, ap_scale), limb.landmarks(LATERAL, lateral_scale), side
    )
    d = gxyz(limb.distal_axis, side, a1)
    p = gxyz(limb.proximal_axis, side, a1)
    e = gxyz(limb.distal_end - limb.proximal_end, side, a1)
    k = gxyz(limb.proximal_end, side, a1)
    assert got.paper.beta_AP_deg == pytest.approx(np.degrees(np.arctan(d[0] / d[2])), abs=0.5)
    assert got.paper.beta_L_deg == pytest.approx(np.degrees(np.arctan(d[1] / d[2])), abs=0.5)
    assert got.beta_AP_prox_deg == pytest.approx(np.degrees(np.arctan(p[0] / p[2])), abs=0.5)
    assert got.beta_L_prox_deg == pytest.approx(np.degrees(np.arctan(p[1] / p[2])), abs=0.5)
    assert (got.paper.e_x_mm, got.paper.e_y_mm, got.paper.e_z_mm) == pytest.approx(
        tuple(e), abs=0.5
    )
    assert (got.q_x_mm, got.q_y_mm, got.b_mm) == pytest.approx(tuple(k), abs=1.0)


def test_a_wrong_calibration_is_refused_naming_the_views() -> None:
    limb = clinical_limb(0.0)
    wrong = tuple(1.3 * s for s in ring_scale(LATERAL))
    with pytest.raises(InvalidInputError) as caught:
        landmark_deformity(
            limb.landmarks(AP, ring_scale(AP)),
            limb.landmarks(LATERAL, wrong),  # type: ignore[arg-type]
            "right",
        )
    assert caught.value.field == "lateral.mm_per_px"
    assert "mm apart along the ring axis" in caught.value.reason


def test_coincident_axis_points_are_refused_naming_the_landmark() -> None:
    limb = clinical_limb(0.0)
    ap = limb.landmarks(AP, ring_scale(AP))
    one = np.asarray(ap.distal_axis_px)[0]
    bad = ViewLandmarks(**{**ap.__dict__, "distal_axis_px": [one, one + 1.0]})
    with pytest.raises(InvalidInputError) as caught:
        landmark_deformity(bad, limb.landmarks(LATERAL, ring_scale(LATERAL)), "right")
    assert caught.value.field == "ap.distal_axis_px"


def test_a1_on_the_ring_centre_is_refused() -> None:
    limb = clinical_limb(0.0)
    ap = limb.landmarks(AP, ring_scale(AP))
    lateral = limb.landmarks(LATERAL, ring_scale(LATERAL))
    ap = ViewLandmarks(**{**ap.__dict__, "a1_px": ap.ring_centre_px})
    lateral = ViewLandmarks(**{**lateral.__dict__, "a1_px": lateral.ring_centre_px})
    with pytest.raises(InvalidInputError) as caught:
        landmark_deformity(ap, lateral, "right")
    assert caught.value.field == "ap.a1_px"


def test_a_short_calibration_is_refused() -> None:
    with pytest.raises(InvalidInputError) as caught:
        scale_from_known_length([[0.0, 0.0], [10.0, 0.0]], 25.0, field="ap.calibration")
    assert caught.value.field == "ap.calibration"
    with pytest.raises(InvalidInputError):
        scale_from_pixel_spacing([0.14, 0.14], 0.5)


def test_images_shown_the_other_way_round_give_the_same_deformity() -> None:
    # The AP view with lateral on the image's right, the lateral view with posterior there.
    limb = clinical_limb(20.0)
    ap = Camera("ap", 1.1, 0.15, turn_deg=-2.0, image_right="lateral")
    lateral = Camera("lateral", 1.15, 0.14, turn_deg=5.0, image_right="posterior")
    got = landmark_deformity(
        limb.landmarks(ap, ring_scale(ap)), limb.landmarks(lateral, ring_scale(lateral)), "right"
    )
    d = got.deformity
    assert (d.varus_deg, d.procurvatum_deg) == pytest.approx((12.0, -7.0), abs=0.5)
    assert (d.medial_translation_mm, d.anterior_translation_mm, d.short_mm) == pytest.approx(
        (4.0, -3.0, 15.0), abs=0.5
    )
    assert got.a1_angle_deg == pytest.approx(20.0, abs=0.5)


def with_distal_ring(limb: Limb, c_mm: float, offset_mm: float, b1_azimuth_deg: float) -> Limb:
    """``limb`` with a distal ring mounted as in case 1: perpendicular to the distal fragment,
    ``c_mm`` from its end along its axis, its centre ``offset_mm`` posterior of the axis (in the
    ring's plane), joint B1 98 mm from the centre towards ``b1_azimuth_deg`` (from anterior
    towards lateral, in the ring's plane)."""
    d = limb.distal_axis / np.linalg.norm(limb.distal_axis)

    def in_plane(v: np.ndarray) -> np.ndarray:
        w = v - (v @ d) * d
        return w / np.linalg.norm(w)

    centre = limb.distal_end + c_mm * d + offset_mm * in_plane(np.array([-1.0, 0.0, 0.0]))
    t = np.radians(b1_azimuth_deg)
    b1 = centre + A1_RADIUS_MM * in_plane(np.array([np.cos(t), np.sin(t), 0.0]))
    return Limb(
        limb.proximal_end,
        limb.proximal_axis,
        limb.distal_end,
        limb.distal_axis,
        limb.a1_angle_deg,
        distal_ring_centre=centre,
        b1=b1,
    )


def test_the_distal_ring_gives_the_fragment_length_on_the_lateral_view() -> None:
    limb = with_distal_ring(clinical_limb(20.0, distal_of_ring_mm=120.0), 90.0, 4.0, 20.0)
    got = landmark_deformity(
        limb.landmarks(AP, ring_scale(AP)), limb.landmarks(LATERAL, ring_scale(LATERAL)), "right"
    )
    ring = got.distal_ring
    assert ring is not None
    d = gxyz(limb.distal_axis / np.linalg.norm(limb.distal_axis), "right", 20.0)
    assert ring.c_mm == pytest.approx(90.0, abs=0.5)
    # eq 10: c_L is c times the length of the unit axis on the lateral (yz) view
    assert ring.c_L_mm == pytest.approx(90.0 * np.hypot(d[1], d[2]), abs=0.5)
    assert np.hypot(ring.r_x_mm, ring.r_y_mm) == pytest.approx(4.0, abs=0.5)


def test_the_distal_ring_needs_both_of_its_points_on_both_views() -> None:
    limb = with_distal_ring(clinical_limb(20.0, distal_of_ring_mm=120.0), 90.0, 4.0, 20.0)
    lateral = limb.landmarks(LATERAL, ring_scale(LATERAL))
    lateral = ViewLandmarks(**{**lateral.__dict__, "b1_px": None})
    with pytest.raises(InvalidInputError) as caught:
        landmark_deformity(limb.landmarks(AP, ring_scale(AP)), lateral, "right")
    assert caught.value.field == "lateral.distal_ring_centre_px"


def test_the_drawing_reads_back_as_its_parameters_and_as_the_landmarks_give_it() -> None:
    # clinical_limb's parameters: 12 varus, 7 recurvatum, 4 medial, 3 posterior, 15 short.
    limb = clinical_limb(20.0)
    drawn = drawn_clinical(limb)
    assert drawn == pytest.approx(
        {
            "varus_deg": 12.0,
            "procurvatum_deg": -7.0,
            "medial_translation_mm": 4.0,
            "anterior_translation_mm": -3.0,
            "short_mm": 15.0,
        }
    )
    got = landmark_deformity(
        limb.landmarks(AP, ring_scale(AP)), limb.landmarks(LATERAL, ring_scale(LATERAL)), "right"
    ).deformity
    for name, value in drawn.items():
        assert getattr(got, name) == pytest.approx(value, abs=0.5), name
