"""The clinical deformity in a surgeon's words, for refusals and reports."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

from gsfixator_core.inputs import anatomy

__all__ = ["deformity_parts", "deformity_words"]


def _named(component: anatomy.ClinicalComponent, word: str) -> str:
    """A component's word as a surgeon says it: an angulation's alone (``varus``), as are
    ``short`` and ``long``; a rotation's and a translation's with the kind (``medial
    translation``)."""
    if component.part.endswith("_angulation") or component.part == "axial_translation":
        return word
    return f"{word} {component.part.rsplit('_', 1)[1]}"


#: The six clinical components as the core signs them (varus, procurvatum, internal
#: rotation, medial, anterior and short positive): the request's part, the type of a
#: positive value, of a negative one, the unit.
_PARTS: Final = {
    c.name: (c.part, c.positive, c.negative, c.unit) for c in anatomy.CLINICAL_COMPONENTS
}
#: ... and in words: the word of a positive value, of a negative one, the unit.
_WORDS: Final = {
    c.name: (_named(c, c.positive), _named(c, c.negative), c.unit)
    for c in anatomy.CLINICAL_COMPONENTS
}


def deformity_words(signed: Mapping[str, float]) -> str:
    """``{"varus_deg": 5.04, "short_mm": -1.0, ...}`` -> "5.0 deg varus, 1.0 mm long" (one
    decimal; components that round to zero left out; "no deformity" if all do)."""
    parts = []
    for key, (positive, negative, unit) in _WORDS.items():
        value = float(signed.get(key, 0.0))
        if round(abs(value), 1) == 0:
            continue
        parts.append(f"{abs(value):.1f} {unit} {positive if value > 0 else negative}")
    return ", ".join(parts) or "no deformity"


def deformity_parts(signed: Mapping[str, float], decimals: int = 2) -> dict[str, dict[str, Any]]:
    """The request's clinical deformity parts of signed components, JSON values
    (``{"varus_deg": -2.0}`` -> ``{"coronal_angulation": {"deg": 2.0, "type": "valgus"}}``),
    each magnitude rounded to ``decimals``; components that round to zero left out."""
    out: dict[str, dict[str, Any]] = {}
    for key, (part, positive, negative, unit) in _PARTS.items():
        value = round(float(signed.get(key, 0.0)), decimals)
        if value != 0:
            out[part] = {unit: abs(value), "type": positive if value > 0 else negative}
    return out
