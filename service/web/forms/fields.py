"""The planning form as data: fields named by the JSON Pointer of the request value each gives,
groups (fieldsets), choices between forms of one part, sections, the form and a field's
error; the fixed choices it offers (frame and deformity kinds, overrides) and the pointers
of the parts the form reads in its own way."""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Final, Literal

from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS
from service.schemas.plan import MAX_STRUCTURES

Kind = Literal["text", "number", "integer", "date", "choice", "radio"]

#: The two ways of giving a frame, as the form's ``frame_kind`` field names them.
FRAME_KINDS: Final = {"triangles": "Ring triangles (3-3 frame)", "joints": "Six joints (6-6 frame)"}
#: The two ways of giving the deformity, as the form's ``deformity_kind`` field names them.
DEFORMITY_KINDS: Final = {
    "clinical": "In clinical terms: side, bone, angulations, rotation and translations",
    "paper": "As the paper's radiographic angles and offsets "
    "(beta_AP, beta_L, delta_Ax, e_x, e_y, e_z)",
}


DEFORMITY_POINTER: Final = "/deformity"


#: The parts of a clinical deformity, each a fieldset of its size and its direction.
DEFORMITY_PARTS: Final = tuple(c.part for c in CLINICAL_COMPONENTS)
#: Rows of the structures-at-risk table (blank rows are left out of the request).
STRUCTURE_ROWS: Final = min(4, MAX_STRUCTURES)


STRUCTURES_POINTER: Final = "/correction/structures_at_risk"


FRAME_STATE_POINTER: Final = "/frame_state"


OVERRIDES_POINTER: Final = "/correction/overrides"


#: The clinic's weekdays, typed as one line of names ("mon, wed, fri").
WEEKDAYS_POINTER: Final = "/clinic/weekdays"


#: The overrides a form offers: none, each alone, and the pair an acute correction needs
#: (values are the names, comma-separated).
OVERRIDE_CHOICES: Final = (
    ("", "none (default)"),
    ("rate_limit", "rate limit"),
    ("bone_contact", "bone contact"),
    ("measurement_mismatch", "measurement mismatch"),
    ("rate_limit,bone_contact", "rate limit and bone contact"),
)


@dataclass(frozen=True)
class Field:
    """One value of the request. ``size`` > 1: a vector of that many numbers, one input each
    (named ``pointer/0``, ``pointer/1``, ...)."""

    pointer: str
    label: str
    kind: Kind = "number"
    unit: str = ""
    help: str = ""
    size: int = 1
    choices: tuple[tuple[str, str], ...] = ()
    placeholder: str = ""
    cases: tuple[int, ...] = ()
    """For a measurement: the mounting cases that use it (the form shows only those)."""
    symbol: str = ""
    """The paper's symbol of a value the label names in clinical words (shown as a hint)."""
    required: tuple[int, ...] | bool = False
    """Whether the form needs it: ``True`` always (when its group is read), or the mounting
    cases that need it."""

    def required_in(self, case: int | None) -> bool:
        """Whether the form needs it when ``case`` is the mounting case chosen."""
        if isinstance(self.required, bool):
            return self.required
        return case in self.required

    @property
    def required_words(self) -> str:
        """The mark next to its label: "required", "required in case 2", or ``""``."""
        if self.required is True:
            return "required"
        if not self.required:
            return ""
        if set(self.required) >= set(self.cases):
            return "required"
        cases = " and ".join(str(case) for case in self.required)
        return f"required in case{'s' if len(self.required) > 1 else ''} {cases}"

    @property
    def id(self) -> str:
        """The HTML id of its (first) input."""
        return "f" + re.sub(r"[^A-Za-z0-9_]", "-", self.pointer)

    def names(self) -> tuple[str, ...]:
        """The names of its inputs."""
        if self.size == 1:
            return (self.pointer,)
        return tuple(f"{self.pointer}/{i}" for i in range(self.size))


@dataclass(frozen=True)
class Group:
    """A fieldset: a legend, its fields, and the pointer its own errors are shown at."""

    legend: str
    fields: tuple[Field, ...]
    pointer: str = ""
    note: str = ""
    kind: str = ""
    """What the page's script keys on: ``frame-triangles``, ``frame-joints``, ``structure``."""
    row: int | None = None
    """A row of a table of like groups (the structures at risk)."""
    always: bool = False
    """Send the object at ``pointer`` even when every field is blank (all defaults)."""
    when: str = ""
    """The option of its section's :class:`Choice` it belongs to (``""``: always read)."""


@dataclass(frozen=True)
class Choice:
    """A radio choice between forms of one part of the request: a form field that is not
    part of the request (``name`` is no pointer), whose value says which groups are read."""

    name: str
    legend: str
    options: Mapping[str, str]
    default: str

    def chosen(self, posted: Mapping[str, str]) -> str:
        """The option posted, or the default (for none or an unknown one)."""
        value = posted.get(self.name, "")
        return value if value in self.options else self.default


@dataclass(frozen=True)
class Section:
    """A part of the form under its own heading."""

    heading: str
    groups: tuple[Group, ...]
    pointer: str = ""
    note: str = ""
    choice: Choice | None = None

    def read(self, group: Group, posted: Mapping[str, str]) -> bool:
        """Whether ``group``'s fields are read from ``posted``: it belongs to no option, or to
        the one chosen."""
        return not group.when or self.choice is None or group.when == self.choice.chosen(posted)


@dataclass(frozen=True)
class FieldError:
    """An error as the page shows it: where (a field's or fieldset's pointer) and what."""

    pointer: str
    """The pointer the API's problem names."""
    detail: str


@dataclass(frozen=True)
class PlanForm:
    """The whole form."""

    sections: tuple[Section, ...]
    revision: bool = False

    def fields(self) -> Iterator[Field]:
        """Every field, in page order."""
        for section in self.sections:
            for group in section.groups:
                yield from group.fields

    def anchor_ids(self) -> dict[str, str]:
        """The HTML id of each anchor (:meth:`anchors`): a field's input, else ``g...``."""
        ids = {pointer: "g" + re.sub(r"[^A-Za-z0-9_]", "-", pointer) for pointer in self.anchors()}
        ids.update({f.pointer: f.id for f in self.fields()})
        return ids

    def labels(self) -> dict[str, str]:
        """What the error summary calls each anchor."""
        found: dict[str, str] = {"": "The request"}
        for section in self.sections:
            found[section.pointer] = section.heading
            for group in section.groups:
                if group.pointer:
                    found[group.pointer] = group.legend
                for f in group.fields:
                    found[f.pointer] = (
                        f.label
                        + (f" ({f.symbol})" if f.symbol else "")
                        + (f" ({group.legend})" if group.row is not None else "")
                    )
        found[""] = "The request"
        return found

    def anchors(self) -> list[str]:
        """Every pointer an error can be shown at: fields, fieldsets, sections, the form."""
        found = {""}
        for section in self.sections:
            found.add(section.pointer)
            for group in section.groups:
                found.add(group.pointer)
                found.update(f.pointer for f in group.fields)
        return sorted(found)
