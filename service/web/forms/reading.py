"""The posted fields read into the request's JSON value (:func:`request_data`): blank fields
left out, so that the request holds exactly what was given; only the chosen option's fields
of a choice."""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

from service.web.forms.fields import STRUCTURES_POINTER, Field, FieldError, Group, Kind, PlanForm

_NUMBER: Final = re.compile(r"^[+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?$")


def parse_field(kind: Kind, text: str) -> tuple[Any, str | None]:
    """``(value, None)`` of a field's text, or ``(None, what is wrong)``."""
    text = text.strip()
    if kind == "text":
        return text, None
    if kind == "date":
        try:
            return dt.date.fromisoformat(text).isoformat(), None
        except ValueError:
            return None, "enter a date as YYYY-MM-DD"
    if kind in ("integer", "radio", "choice") and re.fullmatch(r"[+-]?\d{1,9}", text):
        return int(text), None
    if kind in ("radio", "choice"):
        return text, None
    if kind == "integer":
        return None, "enter a whole number"
    if not _NUMBER.match(text):
        return None, "enter a number"
    return float(text.replace(",", ".")), None


def _set(target: dict[str, Any], pointer: str, value: Any) -> None:
    parts = pointer.strip("/").split("/")
    node: Any = target
    for part, following in zip(parts, [*parts[1:], None], strict=True):
        key: Any = int(part) if part.isdigit() else part
        if following is None:
            node[key] = value
            return
        node = node.setdefault(key, {})


def _lists(value: Any) -> Any:
    """Nested dicts with integer keys 0..k-1 as lists."""
    if isinstance(value, dict):
        converted = {key: _lists(item) for key, item in value.items()}
        if converted and all(isinstance(key, int) for key in converted):
            return [converted[key] for key in sorted(converted)]
        return converted
    return value


@dataclass
class _Posted:
    data: dict[str, Any] = field(default_factory=dict)
    errors: list[FieldError] = field(default_factory=list)
    rows: dict[int, int] = field(default_factory=dict)
    """Structures at risk: request index -> form row."""


def request_data(
    form: PlanForm, posted: Mapping[str, str]
) -> tuple[dict[str, Any], list[FieldError], dict[int, int]]:
    """The request's JSON value of a posted form, the form's own errors (a number that is not
    one, a vector given in part; at the form's pointers), and which form row each structure
    at risk of the request came from."""
    out = _Posted()
    structure_index = 0
    for section in form.sections:
        for group in section.groups:
            if not section.read(group, posted):
                continue
            if group.kind == "frame-joints":
                _read_joints(group, posted, out)
                continue
            if group.kind == "struts":
                _read_struts(group, posted, out)
                continue
            if group.kind == "structure":
                if not any(
                    posted.get(name, "").strip() for f in group.fields for name in f.names()
                ):
                    continue
                assert group.row is not None
                out.rows[structure_index] = group.row
                base = f"{STRUCTURES_POINTER}/{structure_index}"
                for f in group.fields:
                    _read(f, posted, out, f.pointer.replace(group.pointer, base, 1))
                structure_index += 1
                continue
            if group.always:
                _ensure(out.data, group.pointer)
            for f in group.fields:
                _read(f, posted, out, f.pointer)
    data = _lists(out.data)
    chosen = data.get("correction", {}).get("overrides")
    if isinstance(chosen, str):
        data["correction"]["overrides"] = [name for name in chosen.split(",") if name]
    days = data.get("clinic", {}).get("weekdays")
    if isinstance(days, str):
        data["clinic"]["weekdays"] = [d.lower() for d in re.split(r"[\s,;]+", days) if d]
    # a hidden field: the radiograph landmark set the form was filled from
    landmarks_id = posted.get("/radiograph_landmarks_id", "").strip()
    if landmarks_id:
        data["radiograph_landmarks_id"] = landmarks_id
    return data, out.errors, out.rows


def _ensure(target: dict[str, Any], pointer: str) -> None:
    node = target
    for part in pointer.strip("/").split("/"):
        node = node.setdefault(part, {})


def _read(f: Field, posted: Mapping[str, str], out: _Posted, pointer: str) -> None:
    texts = [posted.get(name, "").strip() for name in f.names()]
    if not any(texts):
        return
    if f.size > 1 and not all(texts):
        out.errors.append(FieldError(f.pointer, f"enter all {f.size} values"))
        return
    values = []
    for text in texts:
        value, problem = parse_field(f.kind, text)
        if problem is not None:
            out.errors.append(FieldError(f.pointer, problem))
            return
        values.append(value)
    _set(out.data, pointer, values if f.size > 1 else values[0])


def _read_joints(group: Group, posted: Mapping[str, str], out: _Posted) -> None:
    for ring in ("proximal", "distal"):
        fields = [f for f in group.fields if f.pointer.startswith(f"/frame/{ring}_joints_mm/")]
        given = [f for f in fields if any(posted.get(n, "").strip() for n in f.names())]
        if not given:
            continue
        for f in fields:
            if f not in given:
                out.errors.append(FieldError(f.pointer, "enter x, y and z"))
            else:
                _read(f, posted, out, f.pointer)


def _read_struts(group: Group, posted: Mapping[str, str], out: _Posted) -> None:
    """The struts as mounted: all twelve values, or none (a blank one is asked for, and none
    is sent, so that the request's own errors do not repeat it)."""
    blank = [f for f in group.fields if not posted.get(f.pointer, "").strip()]
    if len(blank) == len(group.fields):
        return
    if blank:
        out.errors.extend(
            FieldError(f.pointer, "give the size and reading of every strut") for f in blank
        )
        return
    for f in group.fields:
        _read(f, posted, out, f.pointer)
