"""The fixator frame: two joint triangles (a 3-3 frame) or twelve explicit joints (6-6)."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Annotated, Any, Final, Self

from pydantic import Field, model_validator

from service.schemas.base import (
    InputModel,
    InputVec3,
    PositiveLength,
    narrowed_model,
    raise_field_errors,
    tagged_union,
)

__all__ = [
    "Frame",
    "SixJoints",
    "ThreeSides",
    "frame_union",
]

ThreeSides = Annotated[list[PositiveLength], Field(min_length=3, max_length=3)]
SixJoints = Annotated[list[InputVec3], Field(min_length=6, max_length=6)]

_SIDES = ("proximal_ring_sides_mm", "distal_ring_sides_mm")
_JOINTS = ("proximal_joints_mm", "distal_joints_mm")


class Frame(InputModel):
    """The geometry of the fixator: give EITHER both ring triangles OR both sets of six joints.

    The ring triangles describe the paper's 3-3 frame (each ring carries three double spherical
    joints, two struts meeting at each; eqs 19-28). Explicit joints describe a general 6-6 frame.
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

    @model_validator(mode="after")
    def _one_form(self) -> Self:
        given = {name for name in (*_SIDES, *_JOINTS) if getattr(self, name) is not None}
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
                        "or proximal_joints_mm and distal_joints_mm",
                        {},
                    )
                ],
            )
        if given & set(_SIDES) and given & set(_JOINTS):
            raise_field_errors(
                "Frame",
                [
                    (
                        (name,),
                        "frame_form",
                        f"{name} cannot be combined with ring sides: give one form of frame",
                        {},
                    )
                    for name in _JOINTS
                    if name in given
                ],
            )
        pair = _SIDES if given & set(_SIDES) else _JOINTS
        raise_field_errors(
            "Frame",
            [
                ((name,), "missing_for_frame", f"{name} is required with {other}", {})
                for name, other in (pair, pair[::-1])
                if name not in given
            ],
        )
        return self


#: The two forms of a frame: ``(name, fields given)``.
_FORMS: Final = (("Triangles", _SIDES), ("Joints", _JOINTS))


def _frame_variant(name: str, given: tuple[str, str]) -> type[Frame]:
    """The :class:`Frame` of one form: its pair of fields required, the other pair left out."""
    return narrowed_model(
        Frame,
        f"Frame{name}",
        f"The fixator frame given by {' and '.join(given)}.",
        required=given,
        absent={
            other: f"Only in the other form of frame ({given[0]} is given): leave it out."
            for other in (*_SIDES, *_JOINTS)
            if other not in given
        },
    )


def _frame_form(value: object) -> str:
    """The form of a frame (a JSON object or a :class:`Frame`): its union tag."""
    joints = value.get(_JOINTS[0]) if isinstance(value, Mapping) else getattr(value, _JOINTS[0])
    return "Joints" if joints is not None else "Triangles"


@cache
def frame_union() -> Any:
    """A frame as the union of its two forms (ring triangles, explicit joints), each a
    :class:`Frame` whose JSON schema requires its pair of fields and leaves the other out."""
    return tagged_union({name: _frame_variant(name, given) for name, given in _FORMS}, _frame_form)
