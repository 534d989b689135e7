"""A request written back into the form's fields (:func:`form_values`), and the values a new
plan's form starts with."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

from service.web.forms.fields import OVERRIDES_POINTER, WEEKDAYS_POINTER, Field
from service.web.forms.groups import ZERO_OFFSETS
from service.web.forms.layout import plan_form


def form_values(request: Mapping[str, Any]) -> dict[str, str]:
    """A request's JSON value as the form's field texts (to fill in a revision's form)."""
    values: dict[str, str] = {}

    def walk(value: Any, pointer: str) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{pointer}/{key}")
        elif isinstance(value, list) and pointer == OVERRIDES_POINTER:
            values[pointer] = ",".join(str(item) for item in value)
        elif isinstance(value, list) and pointer == WEEKDAYS_POINTER:
            values[pointer] = ", ".join(str(item) for item in value)
        elif isinstance(value, list):
            for index, item in enumerate(value):
                walk(item, f"{pointer}/{index}")
        elif value is not None:
            values[pointer] = _text(value)

    walk(dict(request), "")
    frame = request.get("frame", {})
    values["frame_kind"] = "joints" if frame.get("proximal_joints_mm") else "triangles"
    values["deformity_kind"] = "clinical" if request.get("deformity") else "paper"
    return values


def new_plan_values() -> dict[str, str]:
    """The field texts of a new plan's form: the choices at their defaults (a new plan is
    given in clinical terms), mounting case 1, and the offsets 0 (a centred bone, rings not
    turned), which the surgeon changes where the radiographs say otherwise."""
    values = {
        section.choice.name: section.choice.default
        for section in plan_form().sections
        if section.choice is not None
    }
    values["/mounting_case"] = "1"
    values.update({f"/measurements/{name}": "0" for name in ZERO_OFFSETS})
    return values


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def vector_values(values: Mapping[str, str], f: Field) -> Sequence[str]:
    """The texts of a field's inputs."""
    return [values.get(name, "") for name in f.names()]
