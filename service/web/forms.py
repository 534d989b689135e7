"""The planning form: its fields, the request it posts, and where each error is shown.

The form is data: sections of groups (fieldsets) of fields, each field named by the JSON
Pointer of the request value it gives (``/measurements/beta_L_deg``; a vector's entries
``/frame/proximal_ring_sides_mm/0`` ...). :func:`request_data` turns the posted fields into
the request's JSON value (blank fields left out, so the request holds exactly what was
given), and :func:`validate` checks it as the API does (:func:`~service.schemas.plan_request`): the
errors come back as the API's problem pointers, and :func:`place_errors` puts each next to
the field (or fieldset) its pointer names. A new part of the request (a ``deformity`` in
clinical terms, say) is a new :class:`Section` whose fields carry its pointers; nothing else
changes.

A section may offer a :class:`Choice` between forms of one part of the request (the frame as
ring triangles or as six joints; the deformity in clinical terms or as the paper's six
measurements): its groups name the option they belong to (``Group.when``), and only the
chosen option's fields are read, whatever else was posted (without script every field is
shown; the choice decides).

The measurement fields are read from the :class:`~service.schemas.Measurements` model (its
descriptions are their help), with the mounting cases that use each one (``REQUIRED``); the
deformity's from the :class:`~service.schemas.deformity.Deformity` model (its fields, their
allowed words and their descriptions).
"""

from __future__ import annotations

import datetime as dt
import json
import re
import types
import typing
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final, Literal

from pydantic import BaseModel, ValidationError

from gsfixator_core.anatomy import CLINICAL_COMPONENTS
from gsfixator_core.errors import FixatorError
from service.problems import fixator_problem, validation_problem
from service.schemas import REQUIRED, Measurements, PlanRequest, plan_request
from service.schemas.deformity import Deformity
from service.schemas.measurements import DEFORMITY_FIELDS
from service.schemas.plan import MAX_STRUCTURES, FrameStateIn

__all__ = [
    "DEFORMITY_KINDS",
    "MEASUREMENT_LABELS",
    "ZERO_OFFSETS",
    "DEFORMITY_PARTS",
    "FRAME_KINDS",
    "STRUCTURE_ROWS",
    "Choice",
    "Field",
    "FieldError",
    "Group",
    "PlanForm",
    "Section",
    "combined",
    "fixator_errors",
    "form_values",
    "in_form_rows",
    "limb_group",
    "missing_fields",
    "new_plan_values",
    "parse_field",
    "part_group",
    "place_errors",
    "plan_form",
    "request_data",
    "validate",
    "vector_values",
]

Kind = Literal["text", "number", "integer", "date", "choice", "radio"]

#: The two ways of giving a frame, as the form's ``frame_kind`` field names them.
FRAME_KINDS: Final = {"triangles": "Ring triangles (3-3 frame)", "joints": "Six joints (6-6 frame)"}
#: The two ways of giving the deformity, as the form's ``deformity_kind`` field names them.
DEFORMITY_KINDS: Final = {
    "clinical": "In clinical terms: side, bone, angulations, rotation and translations",
    "paper": "As the paper's radiographic angles and offsets "
    "(beta_AP, beta_L, delta_Ax, e_x, e_y, e_z)",
}
_DEFORMITY: Final = "/deformity"
#: The parts of a clinical deformity, each a fieldset of its size and its direction.
DEFORMITY_PARTS: Final = tuple(c.part for c in CLINICAL_COMPONENTS)
#: Rows of the structures-at-risk table (blank rows are left out of the request).
STRUCTURE_ROWS: Final = min(4, MAX_STRUCTURES)
_STRUCTURES: Final = "/correction/structures_at_risk"
_FRAME_STATE: Final = "/frame_state"
_OVERRIDES: Final = "/correction/overrides"
#: The clinic's weekdays, typed as one line of names ("mon, wed, fri").
_WEEKDAYS: Final = "/clinic/weekdays"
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


def _measurement_fields(*, deformity: bool) -> tuple[Field, ...]:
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
            f"{_DEFORMITY}/{name}",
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
            f"{_DEFORMITY}/a1_angle_deg",
            "A1 angle from anterior",
            unit="deg",
            placeholder="a ring turned between them",
            help=model["a1_angle_deg"].description or "",
        )
    )
    return Group(
        "Limb and ring",
        tuple(fields),
        pointer=_DEFORMITY,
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
                f"{_DEFORMITY}/{name}/{size_name}",
                legend,
                unit=size_name,
                help=size.description or "",
            ),
            Field(
                f"{_DEFORMITY}/{name}/type",
                " or ".join(words).capitalize(),
                kind="choice",
                choices=_word_choices(kind.annotation, "not given"),
                help=kind.description or "",
            ),
        ),
        pointer=f"{_DEFORMITY}/{name}",
        note=(part.__doc__ or "").strip(),
        kind="deformity-part",
        when="clinical",
    )


def _deformity_section() -> Section:
    """The deformity, in clinical terms or as the paper's six measurements."""
    return Section(
        "Deformity",
        (
            limb_group(),
            *(part_group(name) for name in DEFORMITY_PARTS),
            Group(
                "The paper's radiographic angles and offsets",
                _measurement_fields(deformity=True),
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


def _struts_section(strut_sizes: Sequence[str] = ()) -> Section:
    """The struts as mounted: each strut's size (chosen from ``strut_sizes``, the catalogue's
    names, when given) and scale reading, all six or none."""
    sizes = FrameStateIn.model_fields["strut_sizes"].description or ""
    readings = FrameStateIn.model_fields["strut_readings_mm"].description or ""
    fields = []
    for k in range(6):
        fields.append(
            Field(
                f"{_FRAME_STATE}/strut_sizes/{k}",
                f"Strut {k + 1} size",
                kind="choice" if strut_sizes else "text",
                choices=(("", "choose"), *((name, name) for name in strut_sizes)),
                placeholder="as the catalogue names it",
            )
        )
        fields.append(
            Field(f"{_FRAME_STATE}/strut_readings_mm/{k}", f"Strut {k + 1} reading", unit="mm")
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
        pointer=_FRAME_STATE,
        note=PlanRequest.model_fields["frame_state"].description or "",
    )


def _joint_fields(ring: str, frame_of: str) -> tuple[Field, ...]:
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


def _structure_group(row: int) -> Group:
    base = f"{_STRUCTURES}/{row}"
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


def plan_form(*, revision: bool = False, strut_sizes: Sequence[str] = ()) -> PlanForm:
    """The planning form (``revision``: the patient is the revised plan's, and the start
    date defaults to the day after its last adjustment; ``strut_sizes``: the catalogue's
    size names the struts as mounted are chosen from)."""
    patient = Section(
        "Patient",
        (
            Group(
                "Patient",
                (
                    Field(
                        "/patient_ref",
                        "Patient reference",
                        kind="text",
                        help="The hospital's reference (e.g. MRN); a revision keeps its plan's.",
                        required=True,
                    ),
                ),
            ),
        ),
    )
    frame = Section(
        "Frame",
        (
            Group(
                "Ring triangles (3-3 frame)",
                (
                    Field(
                        "/frame/proximal_ring_sides_mm",
                        "Proximal ring sides a1, a2, a3",
                        unit="mm",
                        size=3,
                        required=True,
                    ),
                    Field(
                        "/frame/distal_ring_sides_mm",
                        "Distal ring sides b1, b2, b3",
                        unit="mm",
                        size=3,
                        required=True,
                    ),
                ),
                kind="frame-triangles",
                note="Side lengths of the joint triangles on each ring.",
                when="triangles",
            ),
            Group(
                "Six joints (6-6 frame)",
                (
                    *_joint_fields("proximal", "the proximal ring frame Gxyz"),
                    *_joint_fields("distal", "the distal ring frame G1uvw"),
                ),
                pointer="/frame/proximal_joints_mm",
                kind="frame-joints",
                note="Joint centres of struts 1-6 on each ring.",
                when="joints",
            ),
        ),
        pointer="/frame",
        choice=Choice("frame_kind", "How the frame is given", FRAME_KINDS, "triangles"),
    )
    mounting = Section(
        "Mounting and measurements",
        (
            Group(
                "Mounting case",
                (
                    Field(
                        "/mounting_case",
                        "Mounting case",
                        kind="radio",
                        choices=(
                            ("1", "1: both fragments perpendicular to their rings"),
                            ("2", "2: proximal perpendicular, distal oblique, rings parallel"),
                            ("3", "3: both fragments oblique"),
                        ),
                        required=True,
                    ),
                ),
            ),
            Group(
                "Measurements",
                _measurement_fields(deformity=False),
                pointer="/measurements",
                note="Radiographic and clinical measurements; the mounting case says which.",
            ),
        ),
    )
    correction = Section(
        "Correction",
        (
            Group(
                "Calendar and rate",
                (
                    Field(
                        "/correction/steps",
                        "Adjustments",
                        kind="integer",
                        placeholder="fewest within the rate limits",
                        help="n, the number of adjustments; leave it blank for the fewest days "
                        "in which no point moves faster than its limit.",
                    ),
                    Field(
                        "/correction/start_date",
                        "Start date (day 1)",
                        kind="date",
                        placeholder="after the revised plan" if revision else "days only",
                    ),
                    Field(
                        "/correction/latency_days",
                        "Latency",
                        kind="integer",
                        unit="days",
                        placeholder="none printed",
                        help="Days between the surgery and day 1, printed on the sheet.",
                    ),
                    Field(
                        "/correction/checkup_every_days",
                        "Check-up every",
                        kind="integer",
                        unit="days",
                        placeholder="no check-ups marked",
                        help="The sheet marks a visit to the clinic after the last adjustment "
                        "of every this many days.",
                    ),
                    Field(
                        "/correction/adjustments_per_day",
                        "Adjustments a day",
                        kind="choice",
                        choices=(
                            ("", "1 (default)"),
                            ("1", "1"),
                            ("2", "2"),
                            ("3", "3"),
                            ("4", "4"),
                        ),
                    ),
                    Field(
                        "/correction/max_rate_mm_per_day",
                        "Speed limit",
                        unit="mm/day",
                        placeholder="1.0 (default)",
                        help="Of the distal fragment end and of every structure without its "
                        "own; given with a number of adjustments, a faster plan is refused.",
                    ),
                    Field(
                        _OVERRIDES,
                        "Overrides",
                        kind="choice",
                        choices=OVERRIDE_CHOICES,
                        help="Checks the surgeon overrides by name; the plan records them and "
                        "every page of the prescription shows them in red.",
                    ),
                    Field(
                        "/correction/trajectory",
                        "Trajectory",
                        kind="choice",
                        choices=(
                            ("", "equal strut increments (default)"),
                            ("equal_strut_increments", "equal strut increments"),
                            ("straight_line", "straight line"),
                        ),
                    ),
                ),
                pointer="/correction",
                always=True,
            ),
        ),
    )
    clinic = Section(
        "Clinic (printed on the patient's sheet)",
        (
            Group(
                "Clinic",
                (
                    Field("/clinic/name", "Clinic name", kind="text", placeholder="e.g. ward"),
                    Field("/clinic/phone", "Clinic phone", kind="text", placeholder="as dialled"),
                    Field("/clinic/surgeon", "Surgeon", kind="text", placeholder="optional"),
                    Field(
                        _WEEKDAYS,
                        "Clinic days",
                        kind="text",
                        placeholder="mon, tue, wed, thu, fri",
                        help="The days the clinic sees patients (mon ... sun, separated by "
                        "commas): check-ups, strut changes and the last visit fall on them. "
                        "Blank: the service's clinic days.",
                    ),
                ),
                pointer="/clinic",
                note="The name and phone the patient calls; left blank, the sheet has lines "
                "for the clinic to write them.",
            ),
        ),
        pointer="/clinic",
    )
    structures = Section(
        "Structures at risk",
        tuple(_structure_group(row) for row in range(STRUCTURE_ROWS)),
        pointer=_STRUCTURES,
        note="Points whose speed is limited besides the distal fragment end; blank rows are "
        "left out.",
    )
    return PlanForm(
        (
            patient,
            frame,
            _deformity_section(),
            mounting,
            _struts_section(strut_sizes),
            correction,
            clinic,
            structures,
        ),
        revision=revision,
    )


# --- posted form -> request ---------------------------------------------------------------------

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
                base = f"{_STRUCTURES}/{structure_index}"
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


def validate(data: Mapping[str, Any]) -> tuple[PlanRequest | None, list[FieldError]]:
    """The request, checked by the API's model; or its errors, at the API's pointers.

    When the request gives a deformity in clinical terms that is itself refused, the model
    also misses the six paper measurements it would have given; those errors are left out,
    since the form did not offer those fields (the deformity's own errors say what to fix).
    """
    try:
        return plan_request(dict(data)), []
    except ValidationError as exc:
        errors = [{**error, "loc": ("body", *error["loc"])} for error in exc.errors()]
        problem = validation_problem(errors)
        unsent = _unsent_paper_measurements(data)
        return None, [
            FieldError(entry.get("pointer") or "", entry["detail"])
            for entry in problem.get("errors", [])
            if (entry.get("pointer") or "") not in unsent
        ]


def _unsent_paper_measurements(data: Mapping[str, Any]) -> frozenset[str]:
    """The pointers of the paper's six measurements a clinical request does not hold."""
    if "deformity" not in data:
        return frozenset()
    given = data.get("measurements") or {}
    return frozenset(f"/measurements/{name}" for name in DEFORMITY_FIELDS if name not in given)


def fixator_errors(exc: FixatorError) -> list[FieldError]:
    """A domain error of the planning as the API's problem says it (at its field's pointer)."""
    problem = fixator_problem(exc)
    entries = problem.get("errors") or [{"pointer": "", "detail": problem["detail"]}]
    return [FieldError(entry.get("pointer") or "", entry["detail"]) for entry in entries]


def _remap(pointer: str, rows: Mapping[int, int]) -> str:
    prefix = _STRUCTURES + "/"
    if not pointer.startswith(prefix):
        return pointer
    index, _, rest = pointer[len(prefix) :].partition("/")
    if not index.isdigit() or int(index) not in rows:
        return pointer
    return f"{prefix}{rows[int(index)]}" + (f"/{rest}" if rest else "")


def in_form_rows(errors: Iterable[FieldError], rows: Mapping[int, int]) -> list[FieldError]:
    """The request's errors with each structure at risk named by its form row again (blank
    rows were left out of the request, so its indices may differ)."""
    return [FieldError(_remap(error.pointer, rows), error.detail) for error in errors]


def combined(
    own: Sequence[FieldError], api: Iterable[FieldError], rows: Mapping[int, int]
) -> list[FieldError]:
    """The form's own errors, then the API model's (in form rows), less those the form's own
    explain already (a required value whose text was not a number)."""
    covered = [error.pointer for error in own]
    # an API error at a field the form's own errors name, inside it, or around it (the
    # model's "Field required" of a whole part whose fields the form lists one by one)
    rest = [
        error
        for error in in_form_rows(api, rows)
        if not any(
            error.pointer == c
            or error.pointer.startswith(c + "/")
            or (error.pointer and c.startswith(error.pointer + "/"))
            for c in covered
        )
    ]
    return [*own, *rest]


def place_errors(form: PlanForm, errors: Iterable[FieldError]) -> dict[str, list[str]]:
    """Each error under the pointer of the field or fieldset it is shown at: the longest
    anchor that is its pointer or a parent of it (``/frame/distal_ring_sides_mm/1`` at the
    distal sides field, ``/frame`` at the frame section, anything else at the form's top)."""
    anchors = form.anchors()
    placed: dict[str, list[str]] = {}
    for error in errors:
        pointer = error.pointer
        where = max(
            (a for a in anchors if pointer == a or pointer.startswith(a + "/") or a == ""),
            key=len,
        )
        detail = error.detail
        if pointer != where and where:
            detail = f"{pointer[len(where) + 1 :]}: {detail}"
        placed.setdefault(where, []).append(detail)
    return placed


def form_values(request: Mapping[str, Any]) -> dict[str, str]:
    """A request's JSON value as the form's field texts (to fill in a revision's form)."""
    values: dict[str, str] = {}

    def walk(value: Any, pointer: str) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{pointer}/{key}")
        elif isinstance(value, list) and pointer == _OVERRIDES:
            values[pointer] = ",".join(str(item) for item in value)
        elif isinstance(value, list) and pointer == _WEEKDAYS:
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


def _blank(f: Field, posted: Mapping[str, str]) -> bool:
    return not any(posted.get(name, "").strip() for name in f.names())


def _missing_words(f: Field, label: str) -> str:
    verb = "choose" if f.kind in ("choice", "radio") else "enter"
    return f"{verb} the {label[0].lower()}{label[1:]}" + (f" ({f.symbol})" if f.symbol else "")


def missing_fields(form: PlanForm, posted: Mapping[str, str]) -> list[FieldError]:
    """Every value the form needs that ``posted`` leaves blank, each at its field in the
    form's own words (so that one submit lists them all): the fields marked required of the
    options chosen and of the mounting case chosen, where A1 points (a direction or an
    angle), and in case 3 one of the proximal fragment's two lengths."""
    case_text = posted.get("/mounting_case", "").strip()
    case = int(case_text) if case_text in ("1", "2", "3") else None
    errors: list[FieldError] = []
    for section in form.sections:
        for group in section.groups:
            if not section.read(group, posted):
                continue
            by_name = {f.pointer.rsplit("/", 1)[-1]: f for f in group.fields}
            for f in group.fields:
                if f.cases and case not in f.cases:
                    continue
                if f.required_in(case) and _blank(f, posted):
                    errors.append(FieldError(f.pointer, _missing_words(f, f.label)))
            if group.kind == "deformity-clinical":
                direction, angle = by_name["a1_direction"], by_name["a1_angle_deg"]
                if _blank(direction, posted) and _blank(angle, posted):
                    errors.append(
                        FieldError(
                            direction.pointer,
                            "choose where joint A1 points, or give its angle from anterior",
                        )
                    )
                elif not _blank(direction, posted) and not _blank(angle, posted):
                    errors.append(
                        FieldError(
                            direction.pointer,
                            "choose where joint A1 points or give its angle, not both",
                        )
                    )
            lengths = [by_name.get("b_mm"), by_name.get("b_L_mm")]
            if case == 3 and all(lengths) and all(_blank(f, posted) for f in lengths if f):
                errors.append(
                    FieldError(
                        "/measurements/b_mm",
                        "enter the proximal fragment length (b) or its length on the lateral "
                        "film (b_L) for mounting case 3",
                    )
                )
    return errors


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def vector_values(values: Mapping[str, str], f: Field) -> Sequence[str]:
    """The texts of a field's inputs."""
    return [values.get(name, "") for name in f.names()]
