"""The fixator frame: two joint triangles (a 3-3 frame), twelve explicit joints (6-6), or two
rings of the ring catalogue and the holes the struts are on (3-3 or 6-6 from the holes)."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Annotated, Any, Final, Self

from pydantic import BeforeValidator, Field, StringConstraints, model_validator

from service.schemas.base import (
    InputModel,
    InputVec3,
    PositiveLength,
    integral_as_int,
    narrowed_model,
    raise_field_errors,
    tagged_union,
)

__all__ = [
    "CatalogueRing",
    "Frame",
    "SixJoints",
    "ThreeSides",
    "frame_union",
]

ThreeSides = Annotated[list[PositiveLength], Field(min_length=3, max_length=3)]
SixJoints = Annotated[list[InputVec3], Field(min_length=6, max_length=6)]
HoleLabel = (
    Annotated[str, StringConstraints(min_length=1, max_length=16)]
    | Annotated[int, Field(ge=0, le=999), BeforeValidator(integral_as_int)]
)

_SIDES = ("proximal_ring_sides_mm", "distal_ring_sides_mm")
_JOINTS = ("proximal_joints_mm", "distal_joints_mm")
_RINGS = ("proximal_ring", "distal_ring")


class CatalogueRing(InputModel):
    """A ring of the ring catalogue and the holes (or tabs) its struts are fixed to."""

    ring: Annotated[str, StringConstraints(min_length=1, max_length=64)] = Field(
        ..., description="The ring's name in the ring catalogue (GSFIXATOR_RING_CATALOGUE)."
    )
    holes: Annotated[list[HoleLabel], Field(min_length=3, max_length=6)] = Field(
        ...,
        description=(
            "The holes' labels as the ring is engraved: three (a 3-3 frame: joints 1, 2, 3 "
            "counter-clockwise, two struts on each) or six (a 6-6 frame: strut k on the k-th "
            "hole); the first hole lies on the ring frame's x (u) axis."
        ),
    )

    def labels(self) -> list[str]:
        """The hole labels as the catalogue spells them (numbers as their digits)."""
        return [str(h) for h in self.holes]


class Frame(InputModel):
    """The geometry of the fixator: give both ring triangles, OR both sets of six joints, OR
    both catalogue rings with their holes.

    The ring triangles describe the paper's 3-3 frame (each ring carries three double spherical
    joints, two struts meeting at each; eqs 19-28). Explicit joints describe a general 6-6 frame.
    Catalogue rings give either, from the holes: the plan names the triangles or joints they
    became (``catalogue_frame``) and plans exactly as that frame would.
    """

    proximal_ring_sides_mm: ThreeSides | None = Field(
        None,
        description=(
            "[a1, a2, a3]: side lengths of the proximal joint triangle A1A2A3 on the proximal "
            "ring (paper eqs 19-23), mm, each > 0. Needs distal_ring_sides_mm."
        ),
        examples=[[100, 100, 100]],
    )
    distal_ring_sides_mm: ThreeSides | None = Field(
        None,
        description=(
            "[b1, b2, b3]: side lengths of the distal joint triangle B1B2B3 on the distal ring "
            "(paper eqs 24-28), mm, each > 0. Needs proximal_ring_sides_mm."
        ),
        examples=[[100, 100, 100]],
    )
    proximal_joints_mm: SixJoints | None = Field(
        None,
        description=(
            "Six proximal joint centres [x, y, z] of struts 1..6 in the proximal ring frame Gxyz "
            "(origin at the ring centre G, xy the ring plane), mm. Needs distal_joints_mm."
        ),
    )
    distal_joints_mm: SixJoints | None = Field(
        None,
        description=(
            "Six distal joint centres [u, v, w] of struts 1..6 in the distal ring frame G1uvw "
            "(origin at the ring centre G1, uv the ring plane), mm. Needs proximal_joints_mm."
        ),
    )

    proximal_ring: CatalogueRing | None = Field(
        None,
        description=(
            "The proximal ring by its catalogue name and the holes of the struts (joint A1 on "
            "the first). Needs distal_ring, with as many holes."
        ),
    )
    distal_ring: CatalogueRing | None = Field(
        None,
        description=(
            "The distal ring by its catalogue name and the holes of the struts (joint B1 on "
            "the first); it may be another size than the proximal. Needs proximal_ring."
        ),
    )

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        given = {name for name in (*_SIDES, *_JOINTS, *_RINGS) if getattr(self, name) is not None}
        if given == set(_RINGS):
            assert self.proximal_ring is not None and self.distal_ring is not None
            if len(self.proximal_ring.holes) not in (3, 6):
                raise_field_errors(
                    "Frame",
                    [
                        (
                            ("proximal_ring", "holes"),
                            "frame_form",
                            "give three holes (a 3-3 frame) or six (a 6-6 frame)",
                            {},
                        )
                    ],
                )
            if len(self.distal_ring.holes) != len(self.proximal_ring.holes):
                raise_field_errors(
                    "Frame",
                    [
                        (
                            ("distal_ring", "holes"),
                            "frame_form",
                            f"give {len(self.proximal_ring.holes)} holes, as on the proximal "
                            "ring: a 3-3 frame has three on each ring, a 6-6 frame six",
                            {},
                        )
                    ],
                )
            return self
        if given in (set(_SIDES), set(_JOINTS)):
            return self
        if not given:
            raise_field_errors(
                "Frame",
                [
                    (
                        (),
                        "frame_form",
                        "give either proximal_ring_sides_mm and distal_ring_sides_mm, "
                        "or proximal_joints_mm and distal_joints_mm, or proximal_ring and "
                        "distal_ring",
                        {},
                    )
                ],
            )
        forms = [pair for pair in (_SIDES, _JOINTS, _RINGS) if given & set(pair)]
        if len(forms) > 1:
            raise_field_errors(
                "Frame",
                [
                    (
                        (name,),
                        "frame_form",
                        f"{name} cannot be combined with {forms[0][0]}: give one form of frame",
                        {},
                    )
                    for pair in forms[1:]
                    for name in pair
                    if name in given
                ],
            )
        pair = forms[0]
        raise_field_errors(
            "Frame",
            [
                ((name,), "missing_for_frame", f"{name} is required with {other}", {})
                for name, other in (pair, pair[::-1])
                if name not in given
            ],
        )
        return self


#: The forms of a frame: ``(name, fields given)``.
_FORMS: Final = (("Triangles", _SIDES), ("Joints", _JOINTS), ("Rings", _RINGS))


def _frame_variant(name: str, given: tuple[str, str]) -> type[Frame]:
    """The :class:`Frame` of one form: its pair of fields required, the other pair left out."""
    return narrowed_model(
        Frame,
        f"Frame{name}",
        f"The fixator frame given by {' and '.join(given)}.",
        required=given,
        absent={
            other: f"Only in another form of frame ({given[0]} is given): leave it out."
            for other in (*_SIDES, *_JOINTS, *_RINGS)
            if other not in given
        },
    )


def _frame_form(value: object) -> str:
    """The form of a frame (a JSON object or a :class:`Frame`): its union tag."""

    def get(name: str) -> object:
        return value.get(name) if isinstance(value, Mapping) else getattr(value, name, None)

    if get(_RINGS[0]) is not None:
        return "Rings"
    return "Joints" if get(_JOINTS[0]) is not None else "Triangles"


@cache
def frame_union() -> Any:
    """A frame as the union of its forms (ring triangles, explicit joints, catalogue rings), each a
    :class:`Frame` whose JSON schema requires its pair of fields and leaves the other out."""
    return tagged_union({name: _frame_variant(name, given) for name, given in _FORMS}, _frame_form)
