"""The form's groups of fields read from the request models: the measurements (from the
:class:`~service.schemas.Measurements` model, with the mounting cases that use each), the
limb and each part of a clinical deformity (from its model's fields, allowed words and
descriptions), the struts, the joints and the structures at risk."""

from __future__ import annotations

import types
import typing
from collections.abc import Sequence
from typing import Any, Final, Literal

from pydantic import BaseModel

from service.schemas import REQUIRED, Measurements, PlanRequest
from service.schemas.deformity import Deformity
from service.schemas.measurements import DEFORMITY_FIELDS
from service.schemas.plan import FrameStateIn
from service.web.forms.fields import (
    DEFORMITY_KINDS,
    DEFORMITY_PARTS,
    DEFORMITY_POINTER,
    FRAME_STATE_POINTER,
    STRUCTURES_POINTER,
    Choice,
    Field,
    Group,
    Section,
)


def _unit(name: str) -> str:
    if name.endswith("_mm"):
        return "mm"
    if name.endswith("_deg"):
        return "deg"
    return ""


#: Each measurement in clinical words (the label), its paper symbol the hint.
MEASUREMENT_LABELS: Final = {
    "e_x_mm": ("Fragment end offset along x (towards A1)", "e_x"),
    "e_y_mm": ("Fragment end offset along y", "e_y"),
    "e_z_mm": ("Fragment end offset along the limb (distal +)", "e_z"),
    "b_mm": ("Proximal fragment length, ring to fracture", "b"),
    "b_L_mm": ("Proximal fragment length on the lateral film", "b_L"),
    "c_L_mm": ("Distal fragment length on the lateral film", "c_L"),
    "beta_L_deg": ("Distal fragment angle on the lateral film", "beta_L"),
    "beta_AP_deg": ("Distal fragment angle on the AP film", "beta_AP"),
    "beta_L_prox_deg": ("Proximal fragment angle on the lateral film", "beta'_L"),
    "beta_AP_prox_deg": ("Proximal fragment angle on the AP film", "beta'_AP"),
    "q_x_mm": ("Proximal bone centre off the ring centre, along x", "q_x"),
    "q_y_mm": ("Proximal bone centre off the ring centre, along y", "q_y"),
    "r_x_mm": ("Distal bone centre off the ring centre, along x", "r_x"),
    "r_y_mm": ("Distal bone centre off the ring centre, along y", "r_y"),
    "delta_0_deg": ("Distal ring turned against the proximal ring", "delta_0"),
    "delta_Ax_deg": ("Axial rotation of the distal fragment", "delta_Ax"),
    "h_0_mm": ("Distance between the rings", "h_0"),
    "bone_diameter_mm": ("Bone diameter at the fracture", ""),
}
#: The offsets a new plan's form fills in as 0 (a centred bone and rings not turned).
ZERO_OFFSETS: Final = ("q_x_mm", "q_y_mm", "r_x_mm", "r_y_mm", "delta_0_deg")


def measurement_fields(*, deformity: bool) -> tuple[Field, ...]:
    """The measurement fields: the six a clinical deformity replaces (``deformity``), or the
    others."""
    fields = []
    for name, info in Measurements.model_fields.items():
        if (name in DEFORMITY_FIELDS) != deformity:
            continue
        cases = tuple(
            case
            for case, needed in REQUIRED.items()
            if name in needed or (case == 3 and name in ("b_mm", "b_L_mm"))
        )
        label, symbol = MEASUREMENT_LABELS.get(
            name, (name.removesuffix("_mm").removesuffix("_deg"), "")
        )
        fields.append(
            Field(
                f"/measurements/{name}",
                label,
                unit=_unit(name),
                help=info.description or "",
                cases=cases,
                symbol=symbol,
                required=tuple(case for case in cases if name in REQUIRED[case]),
            )
        )
    return tuple(fields)


def _words(annotation: Any) -> tuple[str, ...]:
    """The words a ``Literal`` annotation allows (inside an optional, too), in its order."""
    if typing.get_origin(annotation) is Literal:
        return tuple(str(value) for value in typing.get_args(annotation))
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return tuple(word for arg in typing.get_args(annotation) for word in _words(arg))
    return ()


def _model_of(annotation: Any) -> type[BaseModel]:
    """The model of an optional part (``CoronalAngulation | None`` -> ``CoronalAngulation``)."""
    for arg in typing.get_args(annotation):
        if isinstance(arg, type) and issubclass(arg, BaseModel):
            return arg
    raise TypeError(f"no model in {annotation!r}")


def _word_choices(annotation: Any, blank: str) -> tuple[tuple[str, str], ...]:
    """A select's options: ``blank`` (not given) first, then the words the model allows."""
    return (("", blank), *((word, word) for word in _words(annotation)))


def limb_group() -> Group:
    """Side, bone and where A1 points; its errors of the whole deformity (one of A1's two
    forms) are shown at its fieldset."""
    model = Deformity.model_fields
    labels = {
        "side": ("Side", "choose"),
        "bone": ("Bone", "choose"),
        "a1_direction": ("Where joint A1 points", "not given (an angle below)"),
    }
    helps = {
        "a1_direction": "The direction the proximal ring's joint A1 (where struts 1 and 6 "
        "meet the ring) faces on the patient; for a ring turned between them, give the angle "
        "instead.",
    }
    fields = [
        Field(
            f"{DEFORMITY_POINTER}/{name}",
            label,
            kind="choice",
            choices=_word_choices(model[name].annotation, blank),
            help=helps.get(name, model[name].description or ""),
            required=name != "a1_direction",
        )
        for name, (label, blank) in labels.items()
    ]
    fields.append(
        Field(
            f"{DEFORMITY_POINTER}/a1_angle_deg",
            "A1 angle from anterior",
            unit="deg",
            placeholder="a ring turned between them",
            help=model["a1_angle_deg"].description or "",
        )
    )
    return Group(
        "Limb and ring",
        tuple(fields),
        pointer=DEFORMITY_POINTER,
        kind="deformity-clinical",
        # a clinical deformity left blank is sent empty, so that its own fields say what is
        # missing (rather than the paper's measurements, which are not on show)
        always=True,
        when="clinical",
    )


def part_group(name: str) -> Group:
    """One part of a clinical deformity: its size and its direction (blank: not given)."""
    part = _model_of(Deformity.model_fields[name].annotation)
    size_name = "deg" if "deg" in part.model_fields else "mm"
    size, kind = part.model_fields[size_name], part.model_fields["type"]
    legend = name.replace("_", " ").capitalize()
    words = _words(kind.annotation)
    return Group(
        legend,
        (
            Field(
                f"{DEFORMITY_POINTER}/{name}/{size_name}",
                legend,
                unit=size_name,
                help=size.description or "",
            ),
            Field(
                f"{DEFORMITY_POINTER}/{name}/type",
                " or ".join(words).capitalize(),
                kind="choice",
                choices=_word_choices(kind.annotation, "not given"),
                help=kind.description or "",
            ),
        ),
        pointer=f"{DEFORMITY_POINTER}/{name}",
        note=(part.__doc__ or "").strip(),
        kind="deformity-part",
        when="clinical",
    )


def deformity_section() -> Section:
    """The deformity, in clinical terms or as the paper's six measurements."""
    return Section(
        "Deformity",
        (
            limb_group(),
            *(part_group(name) for name in DEFORMITY_PARTS),
            Group(
                "The paper's radiographic angles and offsets",
                measurement_fields(deformity=True),
                kind="deformity-paper",
                note="The distal fragment against the proximal fragment in the proximal ring "
                "frame Gxyz (docs/conventions.md).",
                when="paper",
            ),
        ),
        note="The distal (moving) fragment relative to the proximal (reference) fragment; a "
        "part left blank is zero.",
        choice=Choice("deformity_kind", "How the deformity is given", DEFORMITY_KINDS, "clinical"),
    )


def struts_section(strut_sizes: Sequence[str] = ()) -> Section:
    """The struts as mounted: each strut's size (chosen from ``strut_sizes``, the catalogue's
    names, when given) and scale reading, all six or none."""
    sizes = FrameStateIn.model_fields["strut_sizes"].description or ""
    readings = FrameStateIn.model_fields["strut_readings_mm"].description or ""
    fields = []
    for k in range(6):
        fields.append(
            Field(
                f"{FRAME_STATE_POINTER}/strut_sizes/{k}",
                f"Strut {k + 1} size",
                kind="choice" if strut_sizes else "text",
                choices=(("", "choose"), *((name, name) for name in strut_sizes)),
                placeholder="as the catalogue names it",
            )
        )
        fields.append(
            Field(
                f"{FRAME_STATE_POINTER}/strut_readings_mm/{k}", f"Strut {k + 1} reading", unit="mm"
            )
        )
    return Section(
        "Struts as mounted (optional)",
        (
            Group(
                "Struts 1-6 as read after surgery",
                tuple(fields),
                kind="struts",
                note=f"{sizes} {readings} Give all six or none.",
            ),
        ),
        pointer=FRAME_STATE_POINTER,
        note=PlanRequest.model_fields["frame_state"].description or "",
    )


def joint_fields(ring: str, frame_of: str) -> tuple[Field, ...]:
    """The fields of one ring's six joints (``ring``: proximal or distal), each [x, y, z] in mm
    in the coordinate frame ``frame_of`` names."""
    letter = "A" if ring == "proximal" else "B"
    return tuple(
        Field(
            f"/frame/{ring}_joints_mm/{k}",
            f"{letter}{k + 1} of strut {k + 1}",
            unit="mm",
            size=3,
            help=f"[x, y, z] in {frame_of}",
        )
        for k in range(6)
    )


def structure_group(row: int) -> Group:
    """The fieldset of the structure at risk of row ``row`` (from 0)."""
    base = f"{STRUCTURES_POINTER}/{row}"
    return Group(
        f"Structure {row + 1}",
        (
            Field(f"{base}/name", "Name", kind="text", placeholder="e.g. common peroneal nerve"),
            Field(
                f"{base}/position_mm",
                "Position",
                unit="mm",
                size=3,
                help="[x, y, z] in the distal fragment frame (origin at the fragment end)",
            ),
            Field(
                f"{base}/max_rate_mm_per_day",
                "Speed limit",
                unit="mm/day",
                placeholder="the correction's",
            ),
        ),
        pointer=base,
        kind="structure",
        row=row,
    )
