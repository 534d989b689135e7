"""A stored radiograph's description, and the landmarks placed on a pair of them.

Pixels count from the image's top left corner, x rightwards, y downwards, as the image served
at ``/v1/radiographs/{id}/image.png`` shows them. docs/radiographs.md gives each landmark and the
equations that turn them into the deformity.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from pydantic import Field

from service.schemas.base import FiniteFloat, InputModel, OutputModel
from service.schemas.deformity import AxialRotation, Bone, Deformity, Side

__all__ = [
    "BallCalibration",
    "Calibration",
    "FrameOffsetsOut",
    "LandmarkSetOut",
    "LandmarksIn",
    "LandmarksOut",
    "PixelSpacingCalibration",
    "RadiographOut",
    "RingCalibration",
    "ViewLandmarksIn",
    "ViewName",
]

ViewName = Literal["ap", "lateral"]
#: An image point, pixels.
Pixel = Annotated[
    list[Annotated[float, Field(ge=-1e5, le=1e5, allow_inf_nan=False)]],
    Field(min_length=2, max_length=2),
]
TwoPixels = Annotated[list[Pixel], Field(min_length=2, max_length=2)]
RadiographId = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[!-~]+$")]


class RadiographOut(OutputModel):
    """A stored radiograph (the image itself is at ``image_url``)."""

    id: str = Field(..., description="The radiograph's id (UUID4).")
    created_at: datetime = Field(..., description="When it was stored, UTC.")
    patient_ref: str = Field(
        ..., description="The patient reference it was stored under (written into a DICOM file)."
    )
    view: ViewName = Field(..., description="ap or lateral.")
    media_type: Literal["application/dicom", "image/png"] = Field(
        ...,
        description=(
            "How it is stored: application/dicom (the file de-identified) or image/png (a PNG "
            "or JPEG upload, stored as PNG without its metadata)."
        ),
    )
    width_px: int = Field(..., description="Image width, pixels.")
    height_px: int = Field(..., description="Image height, pixels.")
    pixel_spacing_mm: list[float] | None = Field(
        None,
        description=(
            "A DICOM file's pixel spacing, [between rows, between columns], mm (PixelSpacing, "
            "else ImagerPixelSpacing); null for PNG and JPEG (calibrate on the image)."
        ),
    )
    removed_elements: list[str] = Field(
        default_factory=list,
        description=(
            "The identifying DICOM elements removed or replaced before storage (their keywords;"
            " 'private elements' for those)."
        ),
    )
    sha256: str = Field(..., description="Hex SHA-256 of the stored file (audited).")
    upload_sha256: str = Field(..., description="Hex SHA-256 of the file as uploaded.")
    image_url: str = Field(..., description="The image as PNG, for display.")


class RingCalibration(InputModel):
    """The scale from the reference ring: the two ends of its projected diameter."""

    method: Literal["ring"]
    points_px: TwoPixels = Field(..., description="The ends of the ring's diameter, pixels.")
    diameter_mm: Annotated[float, Field(gt=20, le=500, allow_inf_nan=False)] = Field(
        ..., description="The ring's diameter at the points placed (its outer edge, say), mm."
    )


class BallCalibration(InputModel):
    """The scale from a marker ball at the bone's depth: two ends of its diameter."""

    method: Literal["ball"]
    points_px: TwoPixels = Field(..., description="The ends of the ball's diameter, pixels.")
    diameter_mm: Annotated[float, Field(gt=1, le=100, allow_inf_nan=False)] = Field(
        ..., description="The ball's diameter, mm (25 mm is usual)."
    )


class PixelSpacingCalibration(InputModel):
    """The scale from a DICOM file's pixel spacing and the magnification at the bone."""

    method: Literal["pixel_spacing"]
    magnification: Annotated[float, Field(ge=1, le=3, allow_inf_nan=False)] = Field(
        ...,
        description=(
            "Source-to-detector over source-to-bone distance (about 1.1 for a leg radiograph)."
        ),
    )
    pixel_spacing_mm: (
        Annotated[
            list[Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]],
            Field(min_length=2, max_length=2),
        ]
        | None
    ) = Field(
        None,
        description=(
            "[between rows, between columns], mm; default the spacing of the radiograph named "
            "by radiograph_id."
        ),
    )


Calibration = Annotated[
    RingCalibration | BallCalibration | PixelSpacingCalibration, Field(discriminator="method")
]


class ViewLandmarksIn(InputModel):
    """The calibration and the landmarks of one view."""

    radiograph_id: RadiographId | None = Field(
        None, description="The stored radiograph the points were placed on."
    )
    image_right: Literal["lateral", "medial", "anterior", "posterior"] = Field(
        ...,
        description=(
            "The anatomical direction towards the image's right edge: lateral or medial on the "
            "AP view, anterior or posterior on the lateral view."
        ),
    )
    calibration: Calibration
    proximal_axis_px: TwoPixels = Field(
        ..., description="Two points on the proximal fragment's axis."
    )
    distal_axis_px: TwoPixels = Field(..., description="Two points on the distal fragment's axis.")
    proximal_end_px: Pixel = Field(
        ..., description="The proximal fragment's end at the osteotomy (the origin, K)."
    )
    distal_end_px: Pixel = Field(..., description="The distal fragment's end at the osteotomy.")
    ring_centre_px: Pixel = Field(..., description="The reference ring's centre.")
    ring_plane_px: TwoPixels = Field(
        ..., description="Two points on the reference ring's plane (the ring seen edge-on)."
    )
    a1_px: Pixel = Field(..., description="The centre of the reference ring's joint A1.")
    distal_ring_centre_px: Pixel | None = Field(
        None,
        description=(
            "The distal ring's centre (with b1_px, on both views): the distal ring's mounting "
            "of case 1 (c_L, r_x, r_y, delta_0) is computed too."
        ),
    )
    b1_px: Pixel | None = Field(None, description="The centre of the distal ring's joint B1.")


class LandmarksIn(InputModel):
    """The landmarks on an AP and a lateral radiograph of one limb."""

    side: Side = Field(..., description="The limb's side.")
    bone: Bone = Field(..., description="The bone being corrected.")
    axial_rotation: AxialRotation | None = Field(
        None,
        description="From the clinical examination (the radiographs do not show it); none: 0.",
    )
    ap: ViewLandmarksIn
    lateral: ViewLandmarksIn


class Offset(OutputModel):
    """A signed length said in words."""

    mm: FiniteFloat
    type: str


class Rotary(OutputModel):
    """The ring's turn from its named A1 direction."""

    deg: FiniteFloat
    type: Literal["internal", "external"]


class FrameOffsetsOut(OutputModel):
    """The reference ring's centre relative to the origin (the proximal fragment's end at the
    osteotomy), along the ring's axes, and its rotary offset from ``a1_direction``."""

    ap: Offset = Field(..., description="On the AP view: medial or lateral, mm.")
    lateral: Offset = Field(..., description="On the lateral view: anterior or posterior, mm.")
    axial: Offset = Field(..., description="Along the ring axis: proximal or distal, mm.")
    rotary: Rotary = Field(
        ...,
        description=(
            "The ring turned from a1_direction about the limb axis; external turns the ring's "
            "anterior side towards lateral."
        ),
    )


class LandmarksOut(OutputModel):
    """What the landmarks give (docs/radiographs.md, eqs R-0 to R-7)."""

    deformity: Deformity = Field(
        ...,
        description=(
            "The deformity in clinical terms, as a plan request's deformity takes it (A1 by "
            "a1_angle_deg, the angle the two views give)."
        ),
    )
    a1_direction: Literal["anterior", "posterior", "medial", "lateral"] = Field(
        ..., description="The named direction nearest joint A1 (the rotary offset is from it)."
    )
    bone_end_gap_mm: float = Field(
        ...,
        description=(
            "The gap between the fragment ends as the views show them, along the proximal "
            "fragment's axis, mm (negative: overlapping): a plan request's "
            "measurements.bone_end_gap_mm, with which the deformity's axial translation "
            "restores the length so that the ends meet."
        ),
    )
    frame_offsets: FrameOffsetsOut
    paper_measurements: dict[str, float] = Field(
        ...,
        description=(
            "The same in the paper's measurements in Gxyz: beta_AP_deg, beta_L_deg, "
            "delta_Ax_deg, e_x_mm, e_y_mm, e_z_mm, the proximal fragment's beta_AP_prox_deg and "
            "beta_L_prox_deg, and GK = (q_x_mm, q_y_mm, b_mm) (cases 1 and 2); with the distal "
            "ring's landmarks its mounting of case 1: c_L_mm, r_x_mm, r_y_mm, delta_0_deg."
        ),
    )
    mm_per_px: dict[ViewName, list[float]] = Field(
        ..., description="Each view's scale at the bone, [along x, along y], mm per pixel."
    )
    view_disagreement_mm: FiniteFloat = Field(
        ...,
        description=(
            "Largest difference of the two views on a fragment end's distance along the ring "
            "axis, mm (a calibration check; refused above 10 mm)."
        ),
    )


class LandmarkSetOut(OutputModel):
    """A stored landmark set: the landmarks placed on a stored AP and lateral radiograph, as
    posted, and what they gave when stored; a plan request names it by ``id``
    (``radiograph_landmarks_id``), so that a revision reopens the landmarks."""

    id: str = Field(..., description="The landmark set's id (UUID4).")
    created_at: datetime = Field(..., description="When it was stored, UTC.")
    patient_ref: str = Field(..., description="The patient reference of its two radiographs.")
    landmarks: LandmarksIn = Field(
        ...,
        description=(
            "The landmarks as posted: each view's radiograph_id, its calibration and every "
            "point, pixels."
        ),
    )
    measured: LandmarksOut = Field(
        ..., description="What the landmarks gave (as POST /v1/radiographs/measure answers)."
    )
    plan_request: dict[str, object] = Field(
        ...,
        description=(
            "The parts of a plan request these landmarks give: patient_ref, mounting_case (1), "
            "deformity, measurements (b_mm, q_x_mm, q_y_mm, bone_end_gap_mm, and with the "
            "distal ring's landmarks c_L_mm, r_x_mm, r_y_mm, delta_0_deg) and "
            "radiograph_landmarks_id; add the frame and the correction."
        ),
    )
