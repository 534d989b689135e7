"""The planning form's parts in the surgeon's words: the frame from catalogue rings and holes,
the frame offsets, and where a structure at risk lies in anatomical words.

Each is offered beside the paper's symbols (ring triangles or joints; ``b_mm``, ``q_x_mm``,
``q_y_mm``; ``position_mm``), which stay the alternative: a part left blank is left out of the
request. Two of them are typed in a form the request does not take as such, and are turned into
it here after the form's fields are read (:func:`clinical_frame_data`) and back when a stored
request fills the form again (:func:`clinical_frame_values`): the holes as one text
(``1, 9, 17``), and each pair of anatomical words as a distance and a choice of word.

The pages take the form, the request it posts and the texts a stored request fills it with from
here (:func:`plan_form`, :func:`request_data`, :func:`form_values`): the planning form of
:mod:`service.web.forms` with these parts added.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from typing import Any, Final

from service.schemas.frame_offsets import FrameOffsets
from service.schemas.measurements import OFFSET_FIELDS
from service.schemas.plan import ANATOMICAL_PAIRS
from service.web import forms
from service.web.forms import Field, FieldError, Group, PlanForm, Section

__all__ = [
    "anatomical_structure_fields",
    "clinical_frame_data",
    "clinical_frame_sections",
    "clinical_frame_values",
    "form_values",
    "missing_fields",
    "plan_form",
    "request_data",
]

_RINGS: Final = ("proximal_ring", "distal_ring")
#: Each pair of a structure's anatomical words as the form names its choice.
_PAIR_FIELDS: Final = {
    "across_ml": ("lateral_mm", "medial_mm"),
    "across_ap": ("anterior_mm", "posterior_mm"),
    "along": ("distal_mm", "proximal_mm"),
}
assert set(_PAIR_FIELDS.values()) == set(ANATOMICAL_PAIRS)


def _ring_group(ring: str) -> Group:
    where = "proximal" if ring == "proximal_ring" else "distal"
    return Group(
        f"{where.capitalize()} ring from the catalogue",
        (
            Field(
                f"/frame/{ring}/ring",
                "Ring",
                kind="text",
                placeholder="e.g. generic 160",
                help="The ring's name in the hospital's ring catalogue.",
            ),
            Field(
                f"/frame/{ring}/holes",
                "Holes of the struts",
                kind="text",
                placeholder="e.g. 1, 9, 17",
                help="Three holes (a 3-3 frame, counter-clockwise) or six (a 6-6 frame, strut "
                "1 to 6), as engraved, separated by commas; the first is joint "
                + ("A1." if where == "proximal" else "B1."),
            ),
        ),
        pointer=f"/frame/{ring}",
    )


def _offset_group(name: str, legend: str, unit: str) -> Group:
    model = FrameOffsets.model_fields[name]
    words = {
        "ap": ("medial", "lateral"),
        "lateral": ("anterior", "posterior"),
        "axial": ("proximal", "distal"),
        "rotary": ("external", "internal"),
    }[name]
    return Group(
        legend,
        (
            Field(
                f"/frame_offsets/{name}/{unit}",
                "Distance" if unit == "mm" else "Angle",
                unit=unit,
            ),
            Field(
                f"/frame_offsets/{name}/type",
                "Direction",
                kind="choice",
                choices=(("", "choose"), *((w, w) for w in words)),
            ),
        ),
        pointer=f"/frame_offsets/{name}",
        note=model.description or "",
    )


def clinical_frame_sections() -> tuple[Section, ...]:
    """The form's sections of catalogue rings and of frame offsets."""
    rings = Section(
        "Frame from the ring catalogue (instead of the ring triangles or joints)",
        tuple(_ring_group(ring) for ring in _RINGS),
        note="Rings by their catalogue name and the holes the struts are fixed to; leave the "
        "ring triangles and joints blank. Rings of different sizes above and below work.",
    )
    offsets = Section(
        "Frame offsets (instead of b, q_x and q_y)",
        (
            _offset_group("ap", "AP view: ring centre from the osteotomy", "mm"),
            _offset_group("lateral", "Lateral view: ring centre from the osteotomy", "mm"),
            _offset_group("axial", "Along the bone: ring centre from the osteotomy", "mm"),
            _offset_group("rotary", "Rotary offset: the ring turned from where A1 points", "deg"),
        ),
        pointer="/frame_offsets",
        note="Where the proximal ring's centre lies from the proximal fragment's end at the "
        "osteotomy, with the deformity in clinical terms (its side and A1 direction); leave "
        "b, q_x and q_y blank. The rotary offset is optional.",
    )
    return rings, offsets


def anatomical_structure_fields(base: str) -> tuple[Field, ...]:
    """A structure at risk's position in anatomical words (instead of ``position_mm``)."""
    fields = []
    for key, (first, other) in _PAIR_FIELDS.items():
        a, b = first.removesuffix("_mm"), other.removesuffix("_mm")
        fields.append(Field(f"{base}/position/{key}_mm", f"{a} or {b}", unit="mm"))
        fields.append(
            Field(
                f"{base}/position/{key}",
                "which way",
                kind="choice",
                choices=(("", "choose"), (a, a), (b, b)),
            )
        )
    return tuple(fields)


def clinical_frame_data(data: dict[str, Any]) -> dict[str, Any]:
    """The request's value of the form's fields (``data`` as they were read): the holes as
    lists of labels, each structure's pairs of anatomical words as one word each."""
    frame = data.get("frame")
    if isinstance(frame, dict):
        for ring in _RINGS:
            part = frame.get(ring)
            if isinstance(part, dict) and isinstance(part.get("holes"), (str, int, float)):
                text = str(part["holes"])
                part["holes"] = [h for h in re.split(r"[,;\s]+", text.strip()) if h]
    structures = data.get("correction", {}).get("structures_at_risk")
    for structure in structures if isinstance(structures, list) else []:
        position = structure.get("position") if isinstance(structure, dict) else None
        if not isinstance(position, dict):
            continue
        words: dict[str, Any] = {}
        for key, (first, other) in _PAIR_FIELDS.items():
            distance, word = position.get(f"{key}_mm"), position.get(key)
            if distance is None and word in (None, ""):
                continue
            chosen = first if word == first.removesuffix("_mm") else other
            if word in (None, ""):
                chosen = first  # a distance without its word: the first, and the API says so
            words[chosen] = distance
        structure["position"] = words
    return data


def clinical_frame_values(request: Mapping[str, Any], values: dict[str, str]) -> dict[str, str]:
    """The form's texts of a stored request's catalogue holes and anatomical positions (the
    inverse of :func:`clinical_frame_data`), added to ``values``."""
    frame = request.get("frame") or {}
    for ring in _RINGS:
        part = frame.get(ring) or {}
        holes = part.get("holes")
        if isinstance(holes, list):
            for k in range(len(holes)):
                values.pop(f"/frame/{ring}/holes/{k}", None)
            values[f"/frame/{ring}/holes"] = ", ".join(str(h) for h in holes)
    structures = (request.get("correction") or {}).get("structures_at_risk") or []
    for k, structure in enumerate(structures):
        position = structure.get("position") if isinstance(structure, Mapping) else None
        if not isinstance(position, Mapping):
            continue
        base = f"/correction/structures_at_risk/{k}/position"
        for key, pair in _PAIR_FIELDS.items():
            for word in pair:
                if position.get(word) is not None:
                    values.pop(f"{base}/{word}", None)
                    values[f"{base}/{key}_mm"] = str(position[word])
                    values[f"{base}/{key}"] = word.removesuffix("_mm")
    return values


def plan_form(*, revision: bool = False, strut_sizes: Sequence[str] = ()) -> PlanForm:
    """:func:`service.web.forms.plan_form` with the catalogue rings after the frame, the frame
    offsets after the mounting, and each structure at risk's anatomical position."""
    base = forms.plan_form(revision=revision, strut_sizes=strut_sizes)
    rings, offsets = clinical_frame_sections()
    sections: list[Section] = []
    for section in base.sections:
        groups = tuple(
            dataclasses.replace(g, fields=(*g.fields, *anatomical_structure_fields(g.pointer)))
            if g.kind == "structure"
            else g
            for g in section.groups
        )
        sections.append(dataclasses.replace(section, groups=groups))
        if section.pointer == "/frame":
            sections.append(rings)
        if section.heading == "Mounting and measurements":
            sections.append(offsets)
    return dataclasses.replace(base, sections=tuple(sections))


def request_data(
    form: PlanForm, posted: Mapping[str, str]
) -> tuple[dict[str, Any], list[FieldError], dict[int, int]]:
    """:func:`service.web.forms.request_data`, its holes and anatomical words as the request
    takes them (:func:`clinical_frame_data`)."""
    data, errors, rows = forms.request_data(form, posted)
    if "frame_offsets" in data:
        # the offsets replace them: the zeros a new form is filled with are not given twice
        prefilled = forms.new_plan_values()
        for name in OFFSET_FIELDS:
            pointer = f"/measurements/{name}"
            if pointer in prefilled and posted.get(pointer, "").strip() == prefilled[pointer]:
                data.get("measurements", {}).pop(name, None)
    return clinical_frame_data(data), errors, rows


def form_values(request: Mapping[str, Any]) -> dict[str, str]:
    """:func:`service.web.forms.form_values` with the texts of :func:`clinical_frame_values`."""
    return clinical_frame_values(request, forms.form_values(request))


def missing_fields(form: PlanForm, posted: Mapping[str, str]) -> list[FieldError]:
    """:func:`service.web.forms.missing_fields`, but for what the parts typed here give
    instead: the ring triangles or joints when catalogue rings are typed, ``b``, ``b_L``,
    ``q_x`` and ``q_y`` when frame offsets are."""

    def typed(prefix: str) -> bool:
        return any(name.startswith(prefix) and text.strip() for name, text in posted.items())

    given_instead: tuple[str, ...] = ()
    if typed("/frame/proximal_ring/") or typed("/frame/distal_ring/"):
        given_instead += ("/frame/proximal_ring_sides_mm", "/frame/distal_ring_sides_mm")
        given_instead += ("/frame/proximal_joints_mm", "/frame/distal_joints_mm")
    if typed("/frame_offsets/"):
        given_instead += tuple(f"/measurements/{name}" for name in OFFSET_FIELDS)
    return [
        error
        for error in forms.missing_fields(form, posted)
        if not error.pointer.startswith(given_instead)
    ]
