"""Where the reference ring sits on the reference fragment, in a surgeon's words.

Hexapod users place the reference (proximal) ring by four frame offsets: the ring's centre
``G`` relative to the origin, the proximal fragment's end ``K`` at the osteotomy, seen on the
AP radiograph (medial or lateral), on the lateral radiograph (anterior or posterior), along the
bone (proximal or distal), and the ring's rotation about the bone axis (rotary offset: the ring
turned internally or externally from where its joint A1 is said to point). The paper places the
same ring by ``q_x``, ``q_y`` (the proximal fragment centre ``G'`` in the ring plane, from
``G``) and ``b`` (the proximal fragment length, ``GK = G' + b a``, eq 12); docs/conventions.md
("Frame offsets") has a table and a picture of each offset.

The offsets are measured along the reference fragment's anatomical axes
(:func:`gsfixator_core.inputs.anatomy.anatomical_axes`): in mounting cases 1 and 2 those of the ring
(the fragment is perpendicular to it), in case 3 those of the proximal bone frame ``G'x'y'z'``
(eqs 47, 53-55), as the clinical deformity is. With ``R'`` that frame (the identity in cases 1
and 2), ``a = R' k`` its axis and ``o`` the offsets as a vector of the bone frame, ``GK = -R' o``
gives ``b = (GK)_z / a_z`` and ``(q_x, q_y) = (GK)_xy - b a_xy``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import Side, anatomical_axes

__all__ = [
    "FrameOffsets",
    "PaperMounting",
    "paper_mounting",
    "ring_a1_angle_deg",
]

#: Largest rotary offset accepted, deg (a ring turned further is better described by another
#: A1 direction).
MAX_ROTARY_OFFSET_DEG = 90.0


@dataclass(frozen=True)
class FrameOffsets:
    """The reference ring's centre relative to the origin (the proximal fragment's end at the
    osteotomy), each signed so that the first word of its name is positive, mm and deg.

    Attributes
    ----------
    medial_mm : float
        AP view: how far the ring centre lies medial of the origin; negative is lateral.
    anterior_mm : float
        Lateral view: how far the ring centre lies anterior of the origin; negative is
        posterior.
    proximal_mm : float
        Along the bone: how far the ring centre lies proximal of the origin (positive for a
        reference ring on the proximal fragment).
    external_rotation_deg : float
        Rotary offset: the ring turned externally (its anterior side towards lateral) from the
        A1 direction it is said to have; negative is internal.
    """

    medial_mm: float = 0.0
    anterior_mm: float = 0.0
    proximal_mm: float = 0.0
    external_rotation_deg: float = 0.0


@dataclass(frozen=True)
class PaperMounting:
    """The paper's placement of the proximal ring on the proximal fragment (mm, deg).

    Attributes
    ----------
    b_mm : float
        ``b``, proximal fragment length from the ring plane to ``K`` along its axis (eq 12).
    q_x_mm, q_y_mm : float
        ``q_x, q_y``, the proximal fragment centre ``G'`` from the ring centre ``G`` (eqs 12, 42).
    a1_angle_deg : float
        Where A1 points once the rotary offset is applied: from anterior, positive towards
        lateral, in (-180, 180].
    """

    b_mm: float
    q_x_mm: float
    q_y_mm: float
    a1_angle_deg: float


def ring_a1_angle_deg(a1_angle_deg: float, external_rotation_deg: float) -> float:
    """The angle of A1 of a ring said to point at ``a1_angle_deg`` and turned by the rotary
    offset ``external_rotation_deg`` (external turns anterior towards lateral on either side,
    so it adds to the angle measured from anterior towards lateral), deg in (-180, 180]."""
    for name, value in (
        ("a1_angle_deg", a1_angle_deg),
        ("frame_offsets.rotary", external_rotation_deg),
    ):
        if not np.isfinite(value):
            raise InvalidInputError(f"{name} must be finite", field=name)
    if abs(external_rotation_deg) > MAX_ROTARY_OFFSET_DEG:
        raise InvalidInputError(
            f"a rotary offset must lie within {MAX_ROTARY_OFFSET_DEG:g} deg, got "
            f"{abs(external_rotation_deg):g} deg; name the A1 direction nearest the ring's "
            "joint A1 and give the rest as the rotary offset",
            field="frame_offsets.rotary",
            values={"rotary_offset_deg": float(abs(external_rotation_deg))},
        )
    angle = float(a1_angle_deg) + float(external_rotation_deg)
    wrapped = angle - 360.0 * np.ceil((angle - 180.0) / 360.0)
    return float(wrapped)


def paper_mounting(
    offsets: FrameOffsets,
    side: Side,
    a1_angle_deg: float,
    proximal_bone_rotation: FloatArray | None = None,
) -> PaperMounting:
    """The paper's ``b``, ``q_x``, ``q_y`` of a ring placed by its frame offsets.

    Parameters
    ----------
    offsets : FrameOffsets
    side : {"left", "right"}
    a1_angle_deg : float
        Where A1 is said to point before the rotary offset (from anterior, positive towards
        lateral), deg.
    proximal_bone_rotation : ndarray, shape (3, 3), optional
        ``R' = [e_x' e_y' e_z']``, the proximal bone frame in ``Gxyz`` (mounting case 3); the
        identity (cases 1 and 2) when omitted.

    Returns
    -------
    PaperMounting
        With ``anterior, lateral, distal`` the anatomical axes of the turned ring
        (:func:`ring_a1_angle_deg`) and ``o = -medial lateral + anterior anterior - proximal
        distal`` the ring centre from ``K`` in the bone frame: ``GK = -R' o``,
        ``b = (GK)_z / (R' k)_z``, ``(q_x, q_y) = (GK)_xy - b (R' k)_xy``.

    Raises
    ------
    InvalidInputError
        A non-finite offset, a rotary offset beyond 90 deg, or a ring that does not lie
        proximal of the osteotomy (``b`` not positive); the error names the offset.
    """
    for name, value in (
        ("frame_offsets.ap", offsets.medial_mm),
        ("frame_offsets.lateral", offsets.anterior_mm),
        ("frame_offsets.axial", offsets.proximal_mm),
    ):
        if not np.isfinite(value):
            raise InvalidInputError(f"{name} must be finite", field=name)
    a1 = ring_a1_angle_deg(a1_angle_deg, offsets.external_rotation_deg)
    anterior, lateral, distal = anatomical_axes(side, a1)
    ring_from_origin = (
        -offsets.medial_mm * lateral + offsets.anterior_mm * anterior - offsets.proximal_mm * distal
    )
    prox = np.eye(3) if proximal_bone_rotation is None else np.asarray(proximal_bone_rotation)
    axis = prox[:, 2]
    origin_from_ring = -(prox @ ring_from_origin)
    b = float(origin_from_ring[2] / axis[2])
    if not b > 0:
        raise InvalidInputError(
            "the reference ring must lie proximal of the osteotomy, on the proximal fragment: "
            f"with these offsets its plane lies {abs(b):.1f} mm "
            + ("distal of" if b < 0 else "at")
            + " the origin along the bone; give the axial offset as proximal, the distance "
            "from the ring centre to the osteotomy",
            field="frame_offsets.axial",
            values={"b_mm": b},
        )
    q = origin_from_ring - b * axis
    return PaperMounting(b_mm=b, q_x_mm=float(q[0]), q_y_mm=float(q[1]), a1_angle_deg=a1)
