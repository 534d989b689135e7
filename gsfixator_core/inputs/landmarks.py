"""The deformity and the frame offsets from landmarks placed on an AP and a lateral radiograph.

Each view is calibrated (millimetres per pixel, :mod:`gsfixator_core.inputs.calibration`) and
carries, in image pixels: two points on the proximal fragment's axis, two on the distal fragment's
axis, each fragment's end at the osteotomy (or fracture), the reference (proximal) ring's centre and
two points on its plane (the ring is seen edge-on), and the centre of its joint A1.

The two views are taken as parallel projections along two perpendicular directions lying in the
reference ring's plane: the AP view along the anterior direction (it shows lateral and distal),
the lateral view along the lateral direction (anterior and distal). On each view the ring's
line gives its in-plane axis (``u``, lateral on the AP view, anterior on the lateral view) and
its normal the ring axis (``w``, distal: towards the osteotomy). A landmark's view coordinates
are its millimetres from the ring centre along ``u`` and ``w`` (eq R-1). The two views together
place every landmark in the ring's anatomical frame ``(anterior, lateral, distal)``: anterior
from the lateral view, lateral from the AP view, distal from both (their mean; the difference
is reported, a calibration check). docs/radiographs.md gives each equation (R-1 to R-7).

Nothing here is new kinematics: the fragment axes become the paper's radiographic angles
``beta_AP``, ``beta_L`` in ``Gxyz`` and the fracture opening ``KG1'``, and
:func:`gsfixator_core.inputs.anatomy.clinical_deformity` says them in clinical terms, so that the
deformity a plan request carries maps back to exactly the geometry the radiographs show.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray, rotation_from_axis
from gsfixator_core.inputs.anatomy import (
    ClinicalDeformity,
    PaperDeformity,
    Side,
    anatomical_axes,
    clinical_deformity,
    paper_deformity,
    proximal_bone_rotation,
)

__all__ = [
    "A1_NAMED_DIRECTIONS_DEG",
    "MAX_VIEW_DISAGREEMENT_MM",
    "MIN_A1_RADIUS_MM",
    "MIN_SEGMENT_MM",
    "DistalRingMounting",
    "FrameOffsets",
    "LandmarkDeformity",
    "ViewLandmarks",
    "landmark_deformity",
    "view_coordinates_mm",
]

#: Shortest distance between the two points that define a line (an axis, the ring's plane), mm:
#: shorter, the line's direction is lost in the placing error.
MIN_SEGMENT_MM = 5.0
#: Smallest distance of joint A1 from the ring centre in the ring plane, mm: nearer, its
#: direction is not defined by the two views.
MIN_A1_RADIUS_MM = 10.0
#: Largest disagreement of the two views on a landmark's distance along the ring axis, mm,
#: beyond which the calibration of one view is taken to be wrong and the landmarks refused.
MAX_VIEW_DISAGREEMENT_MM = 10.0

#: The named directions of joint A1 and their angles from anterior, towards lateral, deg (the
#: rotary offset is measured from the nearest).
A1_NAMED_DIRECTIONS_DEG: dict[str, float] = {
    "anterior": 0.0,
    "lateral": 90.0,
    "posterior": 180.0,
    "medial": -90.0,
}

View = Literal["ap", "lateral"]
#: The anatomical direction the image's +x (rightwards) axis shows on each view.
ImageRight = Literal["lateral", "medial", "anterior", "posterior"]


@dataclass(frozen=True)
class ViewLandmarks:
    """The landmarks of one calibrated view, in image pixels (x rightwards, y downwards).

    Attributes
    ----------
    view : {"ap", "lateral"}
    mm_per_px : (float, float)
        The scale along the image's x and y axes at the bone, mm per pixel
        (:mod:`gsfixator_core.inputs.calibration`).
    image_right : {"lateral", "medial", "anterior", "posterior"}
        The anatomical direction towards the image's right edge: lateral or medial on the AP
        view, anterior or posterior on the lateral view.
    proximal_axis_px, distal_axis_px : array_like, shape (2, 2)
        Two points on each fragment's axis, in either order.
    proximal_end_px, distal_end_px : array_like, shape (2,)
        Each fragment's end at the osteotomy: ``K`` (proximal) and ``G1'`` (distal).
    ring_centre_px : array_like, shape (2,)
        The reference ring's centre ``G``.
    ring_plane_px : array_like, shape (2, 2)
        Two points on the reference ring's plane (the ring seen edge-on).
    a1_px : array_like, shape (2,)
        The centre of the reference ring's joint A1.
    distal_ring_centre_px, b1_px : array_like, shape (2,), optional
        The distal ring's centre ``G1`` and the centre of its joint B1 (both views, or
        neither): with them the distal ring's mounting of case 1 (eq R-8).
    """

    view: View
    mm_per_px: tuple[float, float]
    image_right: ImageRight
    proximal_axis_px: ArrayLike
    distal_axis_px: ArrayLike
    proximal_end_px: ArrayLike
    distal_end_px: ArrayLike
    ring_centre_px: ArrayLike
    ring_plane_px: ArrayLike
    a1_px: ArrayLike
    distal_ring_centre_px: ArrayLike | None = None
    b1_px: ArrayLike | None = None


@dataclass(frozen=True)
class DistalRingMounting:
    """How the distal ring holds the distal fragment, mounting case 1 (the fragment
    perpendicular to its ring), eq R-8.

    Attributes
    ----------
    c_mm : float
        ``c``, the distal fragment's length from ``G1'`` to the distal ring's plane, mm.
    c_L_mm : float
        ``c_L``, that length on the lateral view (eq 10 read backwards), mm.
    r_x_mm, r_y_mm : float
        ``(r_x, r_y)``, the distal fragment axis's offset ``G1G1''`` from the ring centre in
        the distal bone frame's axes (eqs 14, 45-46), mm.
    delta_0_deg : float
        ``delta_0``, the direction of B1 in the distal bone frame (eq 7's third angle of the
        ring relative to the bone frame), deg.
    ring_tilt_deg : float
        The angle between the distal axis and ``G1G1''``'s normal, i.e. how far ``G1`` lies off
        the plane through ``G1''`` perpendicular to the axis, as seen from ``G1''``, deg: a check
        that the fragment is perpendicular to its ring (0 in case 1).
    """

    c_mm: float
    c_L_mm: float
    r_x_mm: float
    r_y_mm: float
    delta_0_deg: float


@dataclass(frozen=True)
class FrameOffsets:
    """The reference ring's centre ``G`` relative to the origin ``K`` (the proximal fragment's
    end at the osteotomy), along the ring's axes, mm, and its rotary offset, deg.

    Each value is signed so that the first word of its name is positive.

    Attributes
    ----------
    lateral_mm : float
        On the AP view: ``G`` lateral of ``K``; negative is medial.
    anterior_mm : float
        On the lateral view: ``G`` anterior of ``K``; negative is posterior.
    proximal_mm : float
        Along the ring axis: ``G`` proximal of ``K``; negative is distal.
    a1_direction : {"anterior", "lateral", "posterior", "medial"}
        The named direction nearest joint A1.
    external_rotary_deg : float
        The ring turned from ``a1_direction`` about the limb axis, external (the ring's
        anterior side towards lateral) positive: ``a1_angle_deg`` is the named direction's
        angle plus this.
    """

    lateral_mm: float
    anterior_mm: float
    proximal_mm: float
    a1_direction: str
    external_rotary_deg: float


@dataclass(frozen=True)
class LandmarkDeformity:
    """What the landmarks give.

    Attributes
    ----------
    deformity : ClinicalDeformity
        The distal fragment relative to the proximal, the axial rotation as given (the
        radiographs do not show it).
    paper : PaperDeformity
        The same as the paper's six measurements in ``Gxyz`` (``delta_Ax`` from the given
        axial rotation).
    beta_AP_prox_deg, beta_L_prox_deg : float
        The proximal fragment axis's radiographic angles in ``Gxyz`` (zero when it is
        perpendicular to its ring: mounting cases 1 and 2).
    a1_angle_deg : float
        Where joint A1 points, from anterior, positive towards lateral (eq R-5), deg.
    offsets : FrameOffsets
    q_x_mm, q_y_mm, b_mm : float
        The paper's ``GK = q_x i + q_y j + b k`` (eq 12) in ``Gxyz``, mm.
    view_disagreement_mm : float
        Largest difference between the two views' distances of one landmark along the ring
        axis (eq R-3), mm: a calibration check.
    distal_ring : DistalRingMounting or None
        With the distal ring's landmarks on both views.
    """

    deformity: ClinicalDeformity
    paper: PaperDeformity
    beta_AP_prox_deg: float
    beta_L_prox_deg: float
    a1_angle_deg: float
    offsets: FrameOffsets
    q_x_mm: float
    q_y_mm: float
    b_mm: float
    view_disagreement_mm: float
    distal_ring: DistalRingMounting | None = None


_POSITIVE_RIGHT: dict[View, str] = {"ap": "lateral", "lateral": "anterior"}
_NEGATIVE_RIGHT: dict[View, str] = {"ap": "medial", "lateral": "posterior"}


def _points(value: ArrayLike, shape: tuple[int, ...], field: str) -> FloatArray:
    points = np.asarray(value, dtype=np.float64)
    if points.shape != shape or not np.all(np.isfinite(points)):
        raise InvalidInputError(
            f"expected {shape[0] if len(shape) > 1 else 1} finite image point(s)", field=field
        )
    return points


def _unit(vector: FloatArray, field: str) -> FloatArray:
    length = float(np.linalg.norm(vector))
    if not length >= MIN_SEGMENT_MM:
        raise InvalidInputError(
            f"the two points are {length:.1f} mm apart; place them at least "
            f"{MIN_SEGMENT_MM:g} mm apart so that the line's direction is defined",
            field=field,
            values={"distance_mm": length},
        )
    unit: FloatArray = vector / length
    return unit


def view_coordinates_mm(view: ViewLandmarks) -> dict[str, FloatArray]:
    """Every landmark of a view as ``(u, w)`` mm from the ring centre (eq R-1).

    ``p_mm = S p_px`` with ``S = diag(mm_per_px)``; ``u`` is the unit vector along the ring's
    line, turned towards the image's right edge when ``image_right`` is the positive word
    (lateral on the AP view, anterior on the lateral), towards its left otherwise; ``w`` is
    perpendicular to ``u``, turned towards the proximal fragment's end (the osteotomy lies
    distal of the reference ring). A point ``p`` has ``(u . (p - G), w . (p - G))``.

    Returns
    -------
    dict of str to ndarray
        ``proximal_axis`` and ``distal_axis`` shape (2, 2), ``proximal_end``, ``distal_end``
        and ``a1`` (and, when given, ``distal_ring_centre`` and ``b1``) shape (2,), each
        ``(u, w)`` mm.
    """
    prefix = f"{view.view}."
    if view.image_right not in (_POSITIVE_RIGHT[view.view], _NEGATIVE_RIGHT[view.view]):
        raise InvalidInputError(
            f"on the {view.view} view the image's right edge is "
            f"{_POSITIVE_RIGHT[view.view]} or {_NEGATIVE_RIGHT[view.view]}, "
            f"not {view.image_right!r}",
            field=prefix + "image_right",
        )
    scale = np.asarray(view.mm_per_px, dtype=np.float64)
    if scale.shape != (2,) or not np.all(np.isfinite(scale)) or not np.all(scale > 0):
        raise InvalidInputError(
            "the scale must be two positive mm per pixel", field=prefix + "mm_per_px"
        )
    centre = _points(view.ring_centre_px, (2,), prefix + "ring_centre_px") * scale
    plane = _points(view.ring_plane_px, (2, 2), prefix + "ring_plane_px") * scale
    u = _unit(plane[1] - plane[0], prefix + "ring_plane_px")
    rightwards = 1.0 if view.image_right == _POSITIVE_RIGHT[view.view] else -1.0
    if u[0] * rightwards < 0:
        u = -u
    w = np.array([-u[1], u[0]])
    proximal_end = _points(view.proximal_end_px, (2,), prefix + "proximal_end_px") * scale
    if float(w @ (proximal_end - centre)) < 0:
        w = -w
    basis = np.stack([u, w])

    def local(points: FloatArray) -> FloatArray:
        out: FloatArray = (points - centre) @ basis.T
        return out

    return {
        "proximal_axis": local(
            _points(view.proximal_axis_px, (2, 2), prefix + "proximal_axis_px") * scale
        ),
        "distal_axis": local(
            _points(view.distal_axis_px, (2, 2), prefix + "distal_axis_px") * scale
        ),
        "proximal_end": local(proximal_end),
        "distal_end": local(_points(view.distal_end_px, (2,), prefix + "distal_end_px") * scale),
        "a1": local(_points(view.a1_px, (2,), prefix + "a1_px") * scale),
        **{
            name: local(_points(value, (2,), f"{prefix}{name}_px") * scale)
            for name, value in (
                ("distal_ring_centre", view.distal_ring_centre_px),
                ("b1", view.b1_px),
            )
            if value is not None
        },
    }


def _axis_tangent(axis_mm: FloatArray, field: str) -> float:
    """``tan`` of a projected axis's angle to the ring axis, ``du / dw`` (eq R-2)."""
    direction = _unit(axis_mm[1] - axis_mm[0], field)
    if abs(float(direction[1])) < np.cos(np.radians(85.0)):
        raise InvalidInputError(
            "the fragment axis lies within 5 deg of the ring's plane; a fragment axis must "
            "cross the ring plane, check that the ring's plane and the axis are placed on "
            "the right lines",
            field=field,
        )
    return float(direction[0] / direction[1])


def _nearest_direction(a1_angle_deg: float) -> tuple[str, float]:
    """The named A1 direction nearest an angle and the turn from it, deg in (-45, 45]."""
    best = min(
        A1_NAMED_DIRECTIONS_DEG.items(),
        key=lambda item: abs((a1_angle_deg - item[1] + 180.0) % 360.0 - 180.0),
    )
    turn = (a1_angle_deg - best[1] + 180.0) % 360.0 - 180.0
    return best[0], float(turn)


def _distal_ring(
    g1: FloatArray, b1: FloatArray, distal_end: FloatArray, axis: FloatArray, delta_Ax_deg: float
) -> DistalRingMounting:
    """Eq R-8: the distal ring's mounting of case 1 from its centre ``G1``, its joint ``B1``,
    the distal fragment end ``G1'`` and axis ``d`` (all in Gxyz) and ``delta_Ax``.

    ``G1''`` is where the axis meets the ring's plane, perpendicular to it in case 1:
    ``c = (G1 - G1') . d``, ``G1'' = G1' + c d``; with ``B = rot(gamma, eta, delta_Ax)`` the
    distal bone frame (eqs 8-9) and the ring ``B Rz(delta_0)`` (eqs 7, 33),
    ``G1G1'' = B Rz(delta_0) (r_u, r_v, 0) = B (r_x, r_y, 0)`` (eqs 14, 45-46), so
    ``(r_x, r_y) = (B^T (G1'' - G1))_xy``, and ``delta_0 = atan2`` of ``B^T (B1 - G1)``'s
    y and x; ``c_L = c sqrt(d_y^2 + d_z^2)`` (eq 10)."""
    c = float((g1 - distal_end) @ axis)
    if c <= 0:
        raise InvalidInputError(
            f"the distal ring's centre lies {-c:.1f} mm proximal of the distal fragment's end "
            "along its axis; place it on the distal ring, distal of the osteotomy",
            field="ap.distal_ring_centre_px",
            values={"c_mm": c},
        )
    bone = rotation_from_axis(axis, np.radians(delta_Ax_deg))
    offset = bone.T @ (distal_end + c * axis - g1)
    joint = bone.T @ (b1 - g1)
    if float(np.hypot(joint[0], joint[1])) < MIN_A1_RADIUS_MM:
        raise InvalidInputError(
            "joint B1 is placed on the distal ring's centre; place it on the joint, at the "
            "ring's radius, on both views",
            field="ap.b1_px",
        )
    return DistalRingMounting(
        c_mm=c,
        c_L_mm=float(c * np.hypot(axis[1], axis[2])),
        r_x_mm=float(offset[0]),
        r_y_mm=float(offset[1]),
        delta_0_deg=float(np.degrees(np.arctan2(joint[1], joint[0]))),
    )


def landmark_deformity(
    ap: ViewLandmarks,
    lateral: ViewLandmarks,
    side: Side,
    internal_rotation_deg: float = 0.0,
) -> LandmarkDeformity:
    """The clinical deformity, the paper's measurements and the frame offsets of two views.

    Parameters
    ----------
    ap, lateral : ViewLandmarks
        The AP and the lateral view (``view`` "ap" and "lateral").
    side : {"left", "right"}
    internal_rotation_deg : float
        The distal fragment's axial rotation from the clinical examination, internal
        positive, deg (the radiographs do not show it).

    Returns
    -------
    LandmarkDeformity
        Eqs R-1 to R-7 of docs/radiographs.md.

    Raises
    ------
    InvalidInputError
        Landmarks that do not define the geometry (coincident points, an axis in the ring's
        plane, A1 on the ring centre) or views that disagree along the ring axis by more than
        :data:`MAX_VIEW_DISAGREEMENT_MM`; the error names the landmark (``ap.distal_axis_px``).
    """
    if ap.view != "ap" or lateral.view != "lateral":
        raise InvalidInputError("give the AP view first, then the lateral view", field="view")
    if not np.isfinite(internal_rotation_deg):
        raise InvalidInputError("the axial rotation must be finite", field="internal_rotation_deg")
    on_ap = view_coordinates_mm(ap)
    on_lateral = view_coordinates_mm(lateral)

    # Eq R-3: a point's (anterior, lateral, distal) mm in the ring frame from its two views.
    disagreement = 0.0

    def point(name: str) -> FloatArray:
        nonlocal disagreement
        lateral_mm, distal_ap = on_ap[name]
        anterior_mm, distal_lateral = on_lateral[name]
        disagreement = max(disagreement, abs(float(distal_ap - distal_lateral)))
        return np.array([anterior_mm, lateral_mm, 0.5 * (distal_ap + distal_lateral)])

    def check_views() -> None:
        if disagreement > MAX_VIEW_DISAGREEMENT_MM:
            raise InvalidInputError(
                f"the AP and lateral views place a landmark {disagreement:.1f} mm apart along "
                f"the ring axis (at most {MAX_VIEW_DISAGREEMENT_MM:g} mm): check the "
                "calibration of each view and that both show the same rings",
                field="lateral.mm_per_px",
                values={"view_disagreement_mm": disagreement},
            )

    proximal_end = point("proximal_end")
    distal_end = point("distal_end")
    check_views()

    # Eq R-5: A1's direction in the ring plane, from anterior towards lateral.
    a1_lateral = float(on_ap["a1"][0])
    a1_anterior = float(on_lateral["a1"][0])
    a1_radius = float(np.hypot(a1_lateral, a1_anterior))
    if a1_radius < MIN_A1_RADIUS_MM:
        raise InvalidInputError(
            f"joint A1 is placed {a1_radius:.1f} mm from the ring centre; place it on the "
            "joint, at the ring's radius, on both views",
            field="ap.a1_px",
            values={"a1_radius_mm": a1_radius},
        )
    a1_angle_deg = float(np.degrees(np.arctan2(a1_lateral, a1_anterior)))
    anterior, lateral_axis, distal = anatomical_axes(side, a1_angle_deg)
    # (anterior, lateral, distal) components to Gxyz: the columns are those axes in Gxyz.
    to_gxyz = np.stack([anterior, lateral_axis, distal], axis=1)

    def axis_of(name: str) -> FloatArray:
        # Eq R-4: the axis (tan_a, tan_l, 1) (Appendix A), in Gxyz.
        tan_lateral = _axis_tangent(on_ap[name], f"ap.{name}_px")
        tan_anterior = _axis_tangent(on_lateral[name], f"lateral.{name}_px")
        axis: FloatArray = to_gxyz @ np.array([tan_anterior, tan_lateral, 1.0])
        return axis / np.linalg.norm(axis)

    def paper_angles(name: str) -> tuple[float, float]:
        # Eq R-4: beta_AP, beta_L of the axis in Gxyz.
        axis = axis_of(name)
        return (
            float(np.degrees(np.arctan(axis[0] / axis[2]))),
            float(np.degrees(np.arctan(axis[1] / axis[2]))),
        )

    beta_AP, beta_L = paper_angles("distal_axis")
    beta_AP_prox, beta_L_prox = paper_angles("proximal_axis")
    # Eq R-6: the fracture opening KG1' in Gxyz.
    opening = to_gxyz @ (distal_end - proximal_end)
    prox_rotation = proximal_bone_rotation(beta_L_prox, beta_AP_prox)
    without_rotation = clinical_deformity(
        PaperDeformity(
            beta_AP_deg=beta_AP,
            beta_L_deg=beta_L,
            delta_Ax_deg=0.0,
            e_x_mm=float(opening[0]),
            e_y_mm=float(opening[1]),
            e_z_mm=float(opening[2]),
        ),
        side,
        a1_angle_deg,
        prox_rotation,
    )
    # The angulations and translations do not depend on delta_Ax (the fragment's axis and the
    # opening do not turn with it): the clinical rotation is taken as given.
    deformity = ClinicalDeformity(
        side=side,
        a1_angle_deg=a1_angle_deg,
        varus_deg=without_rotation.varus_deg,
        procurvatum_deg=without_rotation.procurvatum_deg,
        internal_rotation_deg=float(internal_rotation_deg),
        medial_translation_mm=without_rotation.medial_translation_mm,
        anterior_translation_mm=without_rotation.anterior_translation_mm,
        short_mm=without_rotation.short_mm,
    )
    paper = paper_deformity(deformity, prox_rotation)
    # Eq R-7: the ring centre G relative to the origin K, and the rotary offset.
    direction, turn = _nearest_direction(a1_angle_deg)
    gk = to_gxyz @ proximal_end
    offsets = FrameOffsets(
        lateral_mm=float(-proximal_end[1]),
        anterior_mm=float(-proximal_end[0]),
        proximal_mm=float(proximal_end[2]),
        a1_direction=direction,
        external_rotary_deg=turn,
    )
    distal_ring = None
    ring_names = ("distal_ring_centre", "b1")
    placed = [name in views for views in (on_ap, on_lateral) for name in ring_names]
    if any(placed):
        if not all(placed):
            raise InvalidInputError(
                "place the distal ring's centre and its joint B1 on both views, or on neither",
                field="lateral.distal_ring_centre_px",
            )
        ring_centre, b1 = point("distal_ring_centre"), point("b1")
        check_views()
        distal_ring = _distal_ring(
            to_gxyz @ ring_centre,
            to_gxyz @ b1,
            to_gxyz @ distal_end,
            axis_of("distal_axis"),
            paper.delta_Ax_deg,
        )
    return LandmarkDeformity(
        distal_ring=distal_ring,
        deformity=deformity,
        paper=paper,
        beta_AP_prox_deg=beta_AP_prox,
        beta_L_prox_deg=beta_L_prox,
        a1_angle_deg=a1_angle_deg,
        offsets=offsets,
        q_x_mm=float(gk[0]),
        q_y_mm=float(gk[1]),
        b_mm=float(gk[2]),
        view_disagreement_mm=disagreement,
    )
