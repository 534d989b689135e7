"""The deformity in a surgeon's words and the paper's measurements, both ways.

A deformity analysis describes the distal (moving) fragment relative to the proximal
(reference) fragment: angulation seen on the coronal (AP) and sagittal (lateral) radiographs,
axial rotation, and the displacement of the distal fragment end at the fracture level, each
named by its anatomical direction. The paper measures the same deformity in the proximal ring
frame ``Gxyz``: ``beta_AP``, ``beta_L`` (eqs 1-5), ``delta_Ax`` (eqs 8-9) and the fracture
opening ``(e_x, e_y, e_z) = KG1'`` (eq 13). The mapping needs two facts about the mounting:
which side the limb is, and where the proximal ring's joint A1 (the +x axis) points on the
patient. ``z`` runs distally along the limb; ``y = z x x`` completes the right-handed frame.

Anatomical unit vectors (docs/conventions.md, "The deformity in clinical terms"), with
``s = +1`` for a right limb and ``-1`` for a left one and ``theta`` the angle of A1 from
anterior towards lateral on the axial view::

    x = cos(theta) anterior + sin(theta) lateral
    y = s (-sin(theta) anterior + cos(theta) lateral)
    z = distal

Sign words, for the distal fragment relative to the proximal:

- varus (apex lateral): its axis, followed distally, heads medially; valgus laterally;
- procurvatum (apex anterior): its axis heads posteriorly; recurvatum anteriorly;
- internal rotation: its anterior surface turned towards the midline; external away;
- medial/lateral, anterior/posterior translation: where its end is displaced;
- short: its end lies proximal to where it belongs (the correction lengthens); long distal.

Angulations are the projected angles each radiograph shows, so the distal axis is
``distal + tan(varus) (-lateral) + tan(procurvatum) (-anterior)``, normalised, exactly as the
paper builds its axis from ``tan beta_AP : tan beta_L : 1`` (Appendix A). The axial rotation is
the paper's ``delta_Ax`` about that axis. In mounting case 3 the proximal fragment is itself
oblique to its ring: the anatomical axes then belong to the proximal bone frame ``G'x'y'z'``
(eqs 47, 53-55), so the deformity stays relative to the proximal fragment.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray, rot_angles_rad, rotation_from_axis
from gsfixator_core.inputs.radiographs import fragment_axis

Side = Literal["left", "right"]

#: Largest angulation on either radiograph that the mapping accepts, deg (the paper's
#: fragment axis must stay within +-89 deg of the ring normal).
MAX_ANGULATION_DEG = 85.0


@dataclass(frozen=True)
class ClinicalDeformity:
    """The distal fragment relative to the proximal one, as a deformity analysis gives it.

    Every angle is in degrees and every length in millimetres; each is signed so that the
    first word of its name is positive (``varus_deg = -5`` is 5 deg of valgus).

    Attributes
    ----------
    side : {"left", "right"}
    a1_angle_deg : float
        Where the proximal ring's joint A1 (+x of ``Gxyz``) points on the axial view, from
        anterior, positive towards lateral: 0 anterior, 90 lateral, 180 posterior, -90 medial.
    varus_deg : float
        Coronal (AP radiograph) angulation; negative is valgus.
    procurvatum_deg : float
        Sagittal (lateral radiograph) angulation; negative is recurvatum.
    internal_rotation_deg : float
        Axial rotation; negative is external.
    medial_translation_mm : float
        Coronal displacement of the distal fragment end; negative is lateral.
    anterior_translation_mm : float
        Sagittal displacement of the distal fragment end; negative is posterior.
    short_mm : float
        Axial displacement: positive when the distal fragment end lies proximal to the
        proximal fragment end (a correction that lengthens); negative is long.
    """

    side: Side
    a1_angle_deg: float = 0.0
    varus_deg: float = 0.0
    procurvatum_deg: float = 0.0
    internal_rotation_deg: float = 0.0
    medial_translation_mm: float = 0.0
    anterior_translation_mm: float = 0.0
    short_mm: float = 0.0


@dataclass(frozen=True)
class ClinicalComponent:
    """One of the six components of a deformity in clinical terms, the one vocabulary of
    them for the core, the request, the pages, the prescription and FHIR.

    Attributes
    ----------
    name : str
        Its field of :class:`ClinicalDeformity`, signed, with its unit (``varus_deg``).
    part : str
        The plane and kind of motion, the request's field of its size and direction
        (``coronal_angulation``).
    positive, negative : str
        The word of a positive value and of a negative one (``varus``, ``valgus``).
    unit : {"deg", "mm"}
    """

    name: str
    part: str
    positive: str
    negative: str
    unit: Literal["deg", "mm"]

    @property
    def label(self) -> str:
        """The part in words (``coronal angulation``)."""
        return self.part.replace("_", " ")


#: The six components, in the order of :class:`ClinicalDeformity`.
CLINICAL_COMPONENTS: Final = (
    ClinicalComponent("varus_deg", "coronal_angulation", "varus", "valgus", "deg"),
    ClinicalComponent("procurvatum_deg", "sagittal_angulation", "procurvatum", "recurvatum", "deg"),
    ClinicalComponent("internal_rotation_deg", "axial_rotation", "internal", "external", "deg"),
    ClinicalComponent("medial_translation_mm", "coronal_translation", "medial", "lateral", "mm"),
    ClinicalComponent(
        "anterior_translation_mm", "sagittal_translation", "anterior", "posterior", "mm"
    ),
    ClinicalComponent("short_mm", "axial_translation", "short", "long", "mm"),
)
#: Their :class:`ClinicalDeformity` field names (``varus_deg`` ... ``short_mm``).
CLINICAL_NAMES: Final = tuple(c.name for c in CLINICAL_COMPONENTS)


@dataclass(frozen=True)
class PaperDeformity:
    """The same deformity as the paper measures it in ``Gxyz`` (mm, deg).

    Attributes
    ----------
    beta_AP_deg, beta_L_deg : float
        Distal fragment axis angle to z on the AP (xz) and lateral (yz) views (eqs 1-5).
    delta_Ax_deg : float
        Axial-view rotation of the distal fragment relative to the proximal (eqs 8-9).
    e_x_mm, e_y_mm, e_z_mm : float
        Fracture opening ``KG1'``, the distal fragment end relative to the proximal (eq 13).
    """

    beta_AP_deg: float
    beta_L_deg: float
    delta_Ax_deg: float
    e_x_mm: float
    e_y_mm: float
    e_z_mm: float


def anatomical_axes(side: Side, a1_angle_deg: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit vectors ``(anterior, lateral, distal)`` in the frame whose x points at A1.

    Parameters
    ----------
    side : {"left", "right"}
    a1_angle_deg : float
        Angle of A1 from anterior, positive towards lateral, deg.

    Returns
    -------
    anterior, lateral, distal : ndarray, shape (3,)
        Inverse of the module docstring's ``x, y, z``: ``anterior = cos(theta) x -
        s sin(theta) y``, ``lateral = sin(theta) x + s cos(theta) y``, ``distal = z``.
    """
    if side not in ("left", "right"):
        raise InvalidInputError(f"side must be left or right, got {side!r}", field="side")
    if not np.isfinite(a1_angle_deg):
        raise InvalidInputError("the angle of A1 must be finite", field="a1_angle_deg")
    s = 1.0 if side == "right" else -1.0
    theta = np.radians(a1_angle_deg)
    c, t = float(np.cos(theta)), float(np.sin(theta))
    anterior = np.array([c, -s * t, 0.0])
    lateral = np.array([t, s * c, 0.0])
    distal = np.array([0.0, 0.0, 1.0])
    return anterior, lateral, distal


#: The eight directions of the limb on its axial view, every 45 deg from anterior towards
#: lateral.
_COMPASS = (
    "anterior",
    "anterolateral",
    "lateral",
    "posterolateral",
    "posterior",
    "posteromedial",
    "medial",
    "anteromedial",
)


def cortex_direction(angle_from_u_deg: float, side: Side, a1_angle_deg: float) -> str:
    """The anatomical name of a cortex point at ``angle_from_u_deg`` from ``u'`` (towards
    ``v'``) in the distal fragment frame, with the fragment corrected (``u'``, ``v'`` along
    the proximal ring's ``x``, ``y``: :func:`anatomical_axes`): "anterior", "posteromedial",
    ...; between the eight, "N deg lateral of anterior" style (N rounded to a degree)."""
    phi = np.radians(angle_from_u_deg)
    anterior, lateral, _ = anatomical_axes(side, a1_angle_deg)
    direction = np.array([np.cos(phi), np.sin(phi), 0.0])
    psi = float(np.degrees(np.arctan2(direction @ lateral, direction @ anterior))) % 360.0
    nearest = round(psi / 45.0) % 8
    if abs((psi - 45.0 * nearest + 180.0) % 360.0 - 180.0) < 0.5:
        return _COMPASS[nearest]
    octant = int(psi // 90.0) % 4
    base = ("anterior", "lateral", "posterior", "medial")[octant]
    towards = ("lateral", "posterior", "medial", "anterior")[octant]
    return f"{psi - 90.0 * octant:.0f} deg {towards} of {base}"


def anatomical_position_mm(
    side: Side, a1_angle_deg: float, lateral_mm: float, anterior_mm: float, distal_mm: float
) -> FloatArray:
    """A point of the distal fragment in its fragment frame (origin at its end ``G1'``, axes
    ``u'v'w'``), from where a surgeon places it: ``lateral_mm`` and ``anterior_mm`` from the
    bone axis, ``distal_mm`` below the osteotomy (each negative the other way), mm.

    Once corrected the distal bone frame is the proximal one (eqs 35, 47, 55), so its
    anatomical axes are :func:`anatomical_axes` in its own coordinates: the point is
    ``lateral_mm lateral + anterior_mm anterior + distal_mm distal``, shape (3,).
    """
    for name, value in (
        ("lateral_mm", lateral_mm),
        ("anterior_mm", anterior_mm),
        ("distal_mm", distal_mm),
    ):
        if not np.isfinite(value):
            raise InvalidInputError(f"{name} must be finite", field=name)
    anterior, lateral, distal = anatomical_axes(side, a1_angle_deg)
    out: FloatArray = lateral_mm * lateral + anterior_mm * anterior + distal_mm * distal
    return out


def proximal_bone_rotation(beta_L_prox_deg: float, beta_AP_prox_deg: float) -> FloatArray:
    """``[e_x' e_y' e_z']``, the proximal bone frame of mounting case 3 (eqs 47-55), from the
    proximal fragment's radiographic angles, shape (3, 3)."""
    axis = fragment_axis(
        beta_L_prox_deg, beta_AP_prox_deg, names=("beta_L_prox_deg", "beta_AP_prox_deg")
    )
    return rotation_from_axis(axis, 0.0)


def _side_sign(side: Side) -> float:
    return 1.0 if side == "right" else -1.0


def paper_deformity(
    deformity: ClinicalDeformity, proximal_bone_rotation: FloatArray | None = None
) -> PaperDeformity:
    """The paper's six deformity measurements of a clinical description.

    Parameters
    ----------
    deformity : ClinicalDeformity
    proximal_bone_rotation : ndarray, shape (3, 3), optional
        ``[e_x' e_y' e_z']``, the proximal bone frame in ``Gxyz`` (mounting case 3, eqs 47,
        53-55); the identity (cases 1 and 2) when omitted.

    Returns
    -------
    PaperDeformity
        ``beta_AP = atan(a_x / a_z)``, ``beta_L = atan(a_y / a_z)`` of the distal axis
        ``a = R' d`` (Appendix A inverted), ``delta_Ax`` the third angle of eq 7 of the distal
        bone frame ``R' rot(d, phi)`` (eqs 8-9, 68), ``e = R' t``: ``d``, ``phi`` and ``t``
        the module docstring's axis, rotation and displacement in the proximal bone frame.
    """
    for name in ("varus_deg", "procurvatum_deg"):
        value = float(getattr(deformity, name))
        if not (np.isfinite(value) and abs(value) <= MAX_ANGULATION_DEG):
            raise InvalidInputError(
                f"an angulation must lie within +-{MAX_ANGULATION_DEG:g} deg, got {value}",
                field=name,
                values={name: value},
            )
    for name in (
        "internal_rotation_deg",
        "medial_translation_mm",
        "anterior_translation_mm",
        "short_mm",
    ):
        if not np.isfinite(float(getattr(deformity, name))):
            raise InvalidInputError(f"{name} must be finite", field=name)
    anterior, lateral, distal = anatomical_axes(deformity.side, deformity.a1_angle_deg)
    axis_local = (
        distal
        - np.tan(np.radians(deformity.varus_deg)) * lateral
        - np.tan(np.radians(deformity.procurvatum_deg)) * anterior
    )
    axis_local = axis_local / np.linalg.norm(axis_local)
    # delta_Ax is right-handed about the distal z: positive turns anterior towards s * lateral,
    # which is external rotation on a right limb and internal on a left one.
    phi = -_side_sign(deformity.side) * np.radians(deformity.internal_rotation_deg)
    displacement_local = (
        -deformity.medial_translation_mm * lateral
        + deformity.anterior_translation_mm * anterior
        - deformity.short_mm * distal
    )
    prox = np.eye(3) if proximal_bone_rotation is None else np.asarray(proximal_bone_rotation)
    bone = prox @ rotation_from_axis(axis_local, float(phi))
    return paper_deformity_of(bone, prox @ displacement_local)


def paper_deformity_of(bone: FloatArray, opening_mm: FloatArray) -> PaperDeformity:
    """The paper's six deformity measurements of a distal bone frame ``bone`` (3 x 3, its
    columns u'v'w' in ``Gxyz``) and the opening ``KG1'`` (mm): ``beta_AP, beta_L`` of the
    bone axis w' (eq A-1), ``delta_Ax`` of its frame (eqs 68, 74), the opening as given."""
    axis = bone[:, 2]
    return PaperDeformity(
        beta_AP_deg=float(np.degrees(np.arctan(axis[0] / axis[2]))),
        beta_L_deg=float(np.degrees(np.arctan(axis[1] / axis[2]))),
        delta_Ax_deg=float(np.degrees(rot_angles_rad(bone)[2])),
        e_x_mm=float(opening_mm[0]),
        e_y_mm=float(opening_mm[1]),
        e_z_mm=float(opening_mm[2]),
    )


def clinical_deformity(
    paper: PaperDeformity,
    side: Side,
    a1_angle_deg: float,
    proximal_bone_rotation: FloatArray | None = None,
) -> ClinicalDeformity:
    """The clinical description of the paper's deformity measurements (the inverse of
    :func:`paper_deformity`)."""
    anterior, lateral, distal = anatomical_axes(side, a1_angle_deg)
    prox = np.eye(3) if proximal_bone_rotation is None else np.asarray(proximal_bone_rotation)
    axis = fragment_axis(paper.beta_L_deg, paper.beta_AP_deg)
    bone = rotation_from_axis(axis, float(np.radians(paper.delta_Ax_deg)))
    local = prox.T @ bone
    d = local[:, 2]
    phi = float(rot_angles_rad(local)[2])
    t = prox.T @ np.array([paper.e_x_mm, paper.e_y_mm, paper.e_z_mm])
    along = float(d @ distal)
    return ClinicalDeformity(
        side=side,
        a1_angle_deg=a1_angle_deg,
        varus_deg=float(np.degrees(np.arctan(-(d @ lateral) / along))),
        procurvatum_deg=float(np.degrees(np.arctan(-(d @ anterior) / along))),
        internal_rotation_deg=float(-_side_sign(side) * np.degrees(phi)),
        medial_translation_mm=float(-(t @ lateral)),
        anterior_translation_mm=float(t @ anterior),
        short_mm=float(-(t @ distal)),
    )
