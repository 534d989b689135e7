"""The deformity in a surgeon's words: side, bone, where A1 points, and six named components.

The distal (moving) fragment is described relative to the proximal (reference) fragment, as a
deformity analysis gives it; docs/conventions.md ("The deformity in clinical terms") shows the
mapping to the paper's measurements for every side and A1 direction.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Annotated, Any, Final, Literal, Self

from pydantic import Field, model_validator

from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS
from service.schemas.base import InputModel, narrowed_model, tagged_union

Side = Literal["left", "right"]
Bone = Literal["tibia", "femur", "humerus", "radius", "ulna", "other"]
A1Direction = Literal["anterior", "posterior", "medial", "lateral"]

#: The angle of A1 from anterior (positive towards lateral) of each named direction, deg.
A1_ANGLE_DEG: Final[dict[str, float]] = {
    "anterior": 0.0,
    "lateral": 90.0,
    "posterior": 180.0,
    "medial": -90.0,
}

Degrees = Annotated[float, Field(ge=0, le=85, allow_inf_nan=False)]
Millimetres = Annotated[float, Field(ge=0, le=200, allow_inf_nan=False)]


class CoronalAngulation(InputModel):
    """Angulation seen on the AP (coronal) radiograph."""

    deg: Degrees = Field(..., description="Angle between the fragment axes, deg, 0-85.")
    type: Literal["varus", "valgus"] = Field(
        ...,
        description=(
            "varus: the distal fragment angulated towards the midline (apex lateral); valgus: "
            "away from it (apex medial)."
        ),
    )


class SagittalAngulation(InputModel):
    """Angulation seen on the lateral (sagittal) radiograph."""

    deg: Degrees = Field(..., description="Angle between the fragment axes, deg, 0-85.")
    type: Literal["procurvatum", "recurvatum"] = Field(
        ..., description="procurvatum: apex anterior; recurvatum: apex posterior."
    )


class AxialRotation(InputModel):
    """Rotation of the distal fragment about the limb's axis (clinical or CT)."""

    deg: Annotated[float, Field(ge=0, le=90, allow_inf_nan=False)] = Field(
        ..., description="Angle, deg, 0-90."
    )
    type: Literal["internal", "external"] = Field(
        ...,
        description=(
            "internal: the distal fragment's anterior surface turned towards the midline; "
            "external: away from it."
        ),
    )


class CoronalTranslation(InputModel):
    """Displacement of the distal fragment end on the AP (coronal) radiograph."""

    mm: Millimetres = Field(..., description="Displacement at the fracture level, mm.")
    type: Literal["medial", "lateral"] = Field(
        ..., description="Where the distal fragment is displaced."
    )


class SagittalTranslation(InputModel):
    """Displacement of the distal fragment end on the lateral (sagittal) radiograph."""

    mm: Millimetres = Field(..., description="Displacement at the fracture level, mm.")
    type: Literal["anterior", "posterior"] = Field(
        ..., description="Where the distal fragment is displaced."
    )


class AxialTranslation(InputModel):
    """Shortening or lengthening along the limb."""

    mm: Millimetres = Field(..., description="Axial displacement of the fragment end, mm.")
    type: Literal["short", "long"] = Field(
        ...,
        description=(
            "short: the distal fragment end lies proximal to where it belongs (short 20 means "
            "the correction lengthens by 20 mm); long: distal to it."
        ),
    )


_HingeMm = Annotated[float, Field(ge=0, le=100, allow_inf_nan=False)]


class HingePoint(InputModel):
    """Where the correction turns, in anatomical words: from the centre of the proximal
    fragment's end, one word of each pair (absent: 0; both words of a pair add up, lateral
    less medial, anterior less posterior, distal less proximal)."""

    medial_mm: _HingeMm | None = Field(None, description="Medial of the bone axis, mm.")
    lateral_mm: _HingeMm | None = Field(None, description="Lateral of the bone axis, mm.")
    anterior_mm: _HingeMm | None = Field(None, description="Anterior of the bone axis, mm.")
    posterior_mm: _HingeMm | None = Field(None, description="Posterior of the bone axis, mm.")
    proximal_mm: _HingeMm | None = Field(None, description="Proximal of the bone end, mm.")
    distal_mm: _HingeMm | None = Field(None, description="Distal of the bone end, mm.")

    def signed_mm(self) -> tuple[float, float, float]:
        """``(lateral, anterior, distal)`` mm, each positive the way it is named."""

        def value(positive: float | None, negative: float | None) -> float:
            return (positive or 0.0) - (negative or 0.0)

        return (
            value(self.lateral_mm, self.medial_mm),
            value(self.anterior_mm, self.posterior_mm),
            value(self.distal_mm, self.proximal_mm),
        )


class Deformity(InputModel):
    """The distal fragment relative to the proximal fragment, in clinical terms.

    Each component is optional (zero when absent). It replaces the paper's six deformity
    measurements (beta_AP_deg, beta_L_deg, delta_Ax_deg, e_x_mm, e_y_mm, e_z_mm); a request
    that gives both forms of one quantity is refused.
    """

    side: Side = Field(..., description="The limb's side.")
    bone: Bone = Field(..., description="The bone being corrected.")
    a1_direction: A1Direction | None = Field(
        None,
        description=(
            "Where the proximal ring's joint A1 (the +x axis of Gxyz) points on the patient. "
            "Give this or a1_angle_deg."
        ),
    )
    a1_angle_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] | None = Field(
        None,
        description=(
            "For a ring turned between the named directions: the angle of A1 on the axial view "
            "from anterior, positive towards lateral (0 anterior, 90 lateral, 180 posterior, "
            "-90 medial), deg."
        ),
    )
    coronal_angulation: CoronalAngulation | None = None
    sagittal_angulation: SagittalAngulation | None = None
    axial_rotation: AxialRotation | None = None
    coronal_translation: CoronalTranslation | None = None
    sagittal_translation: SagittalTranslation | None = None
    axial_translation: AxialTranslation | None = None
    hinge: Literal["opening", "centre"] | HingePoint = Field(
        "opening",
        description=(
            "Where the angulation turns (the bone ends are the one osteotomy cut, lying on each "
            "other at mounting). opening (the default): about the cortex on the convex side of "
            "the resultant angulation, so the concave side opens and the ends never overlap, the "
            "usual gradual opening-wedge correction; centre: about the centre of the distal "
            "fragment's end, as the paper's model turns; or a point in anatomical words from the "
            "centre of the proximal fragment's end (medial_mm or lateral_mm, anterior_mm or "
            "posterior_mm, proximal_mm or distal_mm). See docs/conventions.md."
        ),
    )

    @model_validator(mode="after")
    def _one_a1(self) -> Self:
        if (self.a1_direction is None) == (self.a1_angle_deg is None):
            raise ValueError("give exactly one of a1_direction and a1_angle_deg")
        return self

    @property
    def a1_angle(self) -> float:
        """The angle of A1 from anterior, positive towards lateral, deg."""
        if self.a1_angle_deg is not None:
            return float(self.a1_angle_deg)
        assert self.a1_direction is not None
        return A1_ANGLE_DEG[self.a1_direction]

    def signed(self) -> dict[str, float]:
        """Each component signed so that the first word is positive (varus, procurvatum,
        internal, medial, anterior, short), as the core's ``ClinicalDeformity`` takes them."""

        def value(part: object, positive: str, attr: str) -> float:
            if part is None:
                return 0.0
            magnitude = float(getattr(part, attr))
            return magnitude if part.type == positive else -magnitude  # type: ignore[attr-defined]

        return {
            c.name: value(getattr(self, c.part), c.positive, c.unit) for c in CLINICAL_COMPONENTS
        }


#: How A1 is placed: by a named direction or by an angle (exactly one of them).
_A1_FIELDS: Final = ("a1_direction", "a1_angle_deg")


def _a1_variant(given: str) -> type[Deformity]:
    """The :class:`Deformity` whose A1 is given by ``given`` (the other field left out)."""
    (other,) = (name for name in _A1_FIELDS if name != given)
    suffix = "Direction" if given == "a1_direction" else "Angle"
    return narrowed_model(
        Deformity,
        f"DeformityA1{suffix}",
        f"The deformity in clinical terms, A1 placed by {given}.",
        required=(given,),
        absent={other: f"{given} is given instead: leave it out."},
    )


def _a1_form(value: object) -> str:
    """The field that places A1 in a deformity (a JSON object or a :class:`Deformity`)."""
    if isinstance(value, Mapping):
        direction = value.get("a1_direction")
    else:
        direction = getattr(value, "a1_direction", None)
    return "a1_direction" if direction is not None else "a1_angle_deg"


@cache
def deformity_union() -> Any:
    """A deformity as the union of its two ways of placing A1, each a :class:`Deformity` whose
    JSON schema requires its field and leaves the other out."""
    return tagged_union({name: _a1_variant(name) for name in _A1_FIELDS}, _a1_form)
