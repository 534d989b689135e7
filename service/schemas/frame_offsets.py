"""Where the reference (proximal) ring sits on the proximal fragment: the four frame offsets.

Each offset is the ring centre relative to the origin (the proximal fragment's end at the
osteotomy) in the patient's words; the side and the A1 direction of the request's ``deformity``
give the directions. They replace the paper's ``b_mm``, ``q_x_mm`` and ``q_y_mm`` (case 3 also
``b_L_mm``); docs/conventions.md ("Frame offsets") has a table and a picture of each.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from service.schemas.base import MAX_LENGTH_MM, InputModel

__all__ = [
    "AxialOffset",
    "FrameOffsets",
    "LateralViewOffset",
    "RotaryOffset",
    "ApViewOffset",
]

_Distance = Annotated[float, Field(ge=0, le=MAX_LENGTH_MM, allow_inf_nan=False)]


class ApViewOffset(InputModel):
    """AP view: the ring centre medial or lateral of the origin."""

    mm: _Distance = Field(..., description="Distance on the AP radiograph, mm.")
    type: Literal["medial", "lateral"] = Field(
        ..., description="Where the ring centre lies from the origin."
    )


class LateralViewOffset(InputModel):
    """Lateral view: the ring centre anterior or posterior of the origin."""

    mm: _Distance = Field(..., description="Distance on the lateral radiograph, mm.")
    type: Literal["anterior", "posterior"] = Field(
        ..., description="Where the ring centre lies from the origin."
    )


class AxialOffset(InputModel):
    """Along the bone: the ring centre proximal of the origin (the osteotomy)."""

    mm: _Distance = Field(..., description="Distance along the proximal fragment's axis, mm.")
    type: Literal["proximal", "distal"] = Field(
        ...,
        description=(
            "Where the ring centre lies from the origin: proximal for the reference ring on the "
            "proximal fragment (a ring distal of the osteotomy is refused)."
        ),
    )


class RotaryOffset(InputModel):
    """The ring turned about the bone axis from its named A1 direction."""

    deg: Annotated[float, Field(ge=0, le=90, allow_inf_nan=False)] = Field(
        ..., description="Angle, deg, 0-90."
    )
    type: Literal["internal", "external"] = Field(
        ...,
        description=(
            "external: the ring's anterior side turned towards lateral (A1 moves from its "
            "a1_direction towards lateral); internal: towards the midline."
        ),
    )


class FrameOffsets(InputModel):
    """The reference ring's centre relative to the origin (the proximal fragment's end at the
    osteotomy), in the patient's words, in place of b_mm, q_x_mm and q_y_mm (and b_L_mm in
    case 3). The directions come from the deformity's side and A1 direction."""

    ap: ApViewOffset = Field(..., description="AP view: medial or lateral, mm.")
    lateral: LateralViewOffset = Field(..., description="Lateral view: anterior or posterior, mm.")
    axial: AxialOffset = Field(..., description="Along the bone: proximal of the osteotomy, mm.")
    rotary: RotaryOffset | None = Field(
        None,
        description=(
            "The ring turned from where the deformity places A1 (a1_direction, or "
            "a1_angle_deg), deg; absent: A1 points exactly there."
        ),
    )

    def signed(self) -> dict[str, float]:
        """Each offset signed so that the first word is positive (medial, anterior, proximal,
        external), as the core's ``FrameOffsets`` takes them."""
        rotary = 0.0
        if self.rotary is not None:
            rotary = self.rotary.deg if self.rotary.type == "external" else -self.rotary.deg
        return {
            "medial_mm": self.ap.mm if self.ap.type == "medial" else -self.ap.mm,
            "anterior_mm": self.lateral.mm if self.lateral.type == "anterior" else -self.lateral.mm,
            "proximal_mm": self.axial.mm if self.axial.type == "proximal" else -self.axial.mm,
            "external_rotation_deg": rotary,
        }
