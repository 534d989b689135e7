"""The prescription as the printed pages show it: strings and rows, shared by HTML and PDF.

A prescription is two documents in one: the patient's sheet (plain words: side and bone, each
strut by its number and its clip colour, sizes by name, dates as "Mon 4 Jan 2027", the 1st or
2nd adjustment of the day, the latency, the check-up rows, the clinic and when to call it,
strut changes in words, an asterisk on readings near the end of their size) and then the
clinician's report (the paper's symbols, the measurements, the speeds of the points of
interest, the path figures, the warnings, the plots). Checks the surgeon overrode are named on
every page.

Nothing here is clinical: every number comes from the stored plan and is only formatted.
Scale readings and their changes get the decimals of their strut size's graduation (0.5 mm ->
one decimal), with more decimals only where that would hide a stored digit.
"""

from __future__ import annotations

import colorsys
import datetime as dt
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Final

from pydantic import TypeAdapter

from gsfixator_core.inputs.anatomy import CLINICAL_COMPONENTS, cortex_direction
from service.render import plot
from service.schemas import Frame, Measurements, Plan, Step
from service.schemas.checkup import CheckupOut
from service.schemas.plan import (
    MountingConsistencyOut,
    PointOfInterestOut,
    UncertaintyOut,
    VisitOut,
)

__all__ = [
    "DEFAULT_CALL_IF",
    "DEFAULT_STRUT_COLOURS",
    "ILLUSTRATIVE_BAND",
    "OVERRIDE_TEXT",
    "STRUTS",
    "Cell",
    "ChangeEntry",
    "Prescription",
    "Row",
    "SizeEntry",
    "StrutEntry",
    "colour_rgb",
    "consistency_sentence",
    "css_colour",
    "decimals_of",
    "error_sources",
    "fmt_change",
    "fmt_fixed",
    "fmt_mm",
    "fmt_number",
    "measurement_words",
    "ordinal",
    "plain_date",
    "prescription",
    "rows",
    "strut_colours",
    "uncertainty_sentence",
    "weekday",
]

#: Struts of a hexapod, numbered as the paper's L1..L6 (docs/conventions.md).
STRUTS = range(1, 7)

#: Printed on every page of a plan made on the illustrative strut catalogue.
ILLUSTRATIVE_BAND: Final = "ILLUSTRATIVE STRUT CATALOGUE: NOT FOR CLINICAL USE"

#: Clip colour of each strut number 1-6 when the plan names none.
DEFAULT_STRUT_COLOURS: Final = ("red", "orange", "yellow", "green", "blue", "violet")

#: How the pages name each check the surgeon may override.
OVERRIDE_TEXT: Final[dict[str, str]] = {
    "rate_limit": "Rate limit overridden by the surgeon",
    "bone_contact": "Bone contact check overridden by the surgeon",
    "measurement_mismatch": "Measurement mismatch check overridden by the surgeon",
}

#: "Stop and call the clinic if ..." when the clinic gave no notes of its own.
DEFAULT_CALL_IF: Final = (
    "pain or numbness gets worse, or the foot or hand feels cold or tingles",
    "a pin site is red, hot, swollen or discharging",
    "a strut is loose, broken or will not turn",
    "a reading on a strut does not match this sheet",
    "you have missed an adjustment or are not sure which row is next",
)

_HEX_COLOUR = re.compile(r"^#(?:[0-9a-fA-F]{3}){1,2}$")
#: Colour names a catalogue may use instead of #rrggbb (CSS names, lower case).
_NAMED_COLOURS: dict[str, tuple[int, int, int]] = {
    "black": (0, 0, 0),
    "white": (255, 255, 255),
    "grey": (128, 128, 128),
    "gray": (128, 128, 128),
    "silver": (192, 192, 192),
    "red": (255, 0, 0),
    "maroon": (128, 0, 0),
    "orange": (255, 165, 0),
    "yellow": (255, 255, 0),
    "gold": (255, 215, 0),
    "olive": (128, 128, 0),
    "lime": (0, 255, 0),
    "green": (0, 128, 0),
    "teal": (0, 128, 128),
    "cyan": (0, 255, 255),
    "aqua": (0, 255, 255),
    "blue": (0, 0, 255),
    "navy": (0, 0, 128),
    "purple": (128, 0, 128),
    "violet": (238, 130, 238),
    "magenta": (255, 0, 255),
    "fuchsia": (255, 0, 255),
    "pink": (255, 192, 203),
    "brown": (165, 42, 42),
}


def colour_rgb(colour: str) -> tuple[int, int, int] | None:
    """RGB of a catalogue colour (``#rgb``, ``#rrggbb`` or a CSS name), ``None`` if unknown."""
    text = colour.strip()
    if _HEX_COLOUR.match(text):
        digits = text[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))
    return _NAMED_COLOURS.get(text.lower())


#: Hue ranges (deg, upper bound) of the plain colour words a sheet names a colour by.
_HUES: Final = (
    (15.0, "red"),
    (38.0, "orange"),
    (70.0, "yellow"),
    (170.0, "green"),
    (255.0, "blue"),
    (290.0, "purple"),
    (340.0, "pink"),
    (360.0, "red"),
)


def colour_name(colour: str) -> str:
    """A catalogue colour in a word the patient and the nurse say: a CSS name as given, a
    ``#rrggbb`` code by its hue ("#2f855a" -> "green"; grey, black or white when it has
    little colour); an unknown text as given."""
    text = colour.strip()
    if not _HEX_COLOUR.match(text):
        return text
    rgb = colour_rgb(text)
    assert rgb is not None
    hue, lightness, saturation = colorsys.rgb_to_hls(*(v / 255.0 for v in rgb))
    if lightness < 0.12:
        return "black"
    if lightness > 0.92:
        return "white"
    if saturation < 0.15:
        return "grey"
    degrees = hue * 360.0
    return next(name for bound, name in _HUES if degrees < bound + 1e-9)


def css_colour(colour: str) -> str | None:
    """The colour as ``#rrggbb`` (safe in a style attribute), ``None`` if unknown."""
    rgb = colour_rgb(colour)
    return None if rgb is None else "#{:02x}{:02x}{:02x}".format(*rgb)


def _css_of(rgb: tuple[int, int, int] | None) -> str | None:
    return None if rgb is None else "#{:02x}{:02x}{:02x}".format(*rgb)


def decimals_of(step: float) -> int:
    """Decimals a multiple of ``step`` needs (0.5 -> 1, 0.25 -> 2, 1 -> 0; at most 6)."""
    for decimals in range(7):
        if abs(round(step, decimals) - step) <= 1e-9 * max(1.0, abs(step)):
            return decimals
    return 6


def fmt_mm(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, or more where fewer would change it (at most 6)."""
    text = f"{value:.6f}"
    for places in range(decimals, 7):
        text = f"{value:.{places}f}"
        if abs(float(text) - value) <= 1e-9 * max(1.0, abs(value)):
            break
    if float(text) == 0:
        text = text.lstrip("-")
    return text


def fmt_change(value: float, decimals: int) -> str:
    """A signed change (``+0.5``, ``-0.5``; ``0.0`` unsigned)."""
    text = fmt_mm(value, decimals)
    return text if text.startswith("-") or float(text) == 0 else "+" + text


def fmt_number(value: float) -> str:
    """A stored input number as short as it round-trips (``100`` for 100.0, ``-35.8``)."""
    number = float(value)
    return str(int(number)) if number.is_integer() and abs(number) < 1e15 else repr(number)


def fmt_fixed(value: float, decimals: int = 2) -> str:
    """A diagnostic figure to ``decimals`` decimals (rounding errors, speeds); a value that
    rounds to zero is unsigned (never ``-0.0``)."""
    text = f"{value:.{decimals}f}"
    return text.lstrip("-") if float(text) == 0 else text


def ordinal(number: int) -> str:
    """``1st``, ``2nd``, ``3rd``, ``4th``."""
    suffix = (
        "th" if 10 <= number % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(number % 10, "th")
    )
    return f"{number}{suffix}"


_MONTHS: Final = (
    "Jan",
    "Feb",
    "Mar",
    "Apr",
    "May",
    "Jun",
    "Jul",
    "Aug",
    "Sep",
    "Oct",
    "Nov",
    "Dec",
)


def plain_date(date: dt.date | None, *, with_weekday: bool = False) -> str:
    """``4 Jan 2027`` (``Mon 4 Jan 2027``), English whatever the locale; ``""`` for none."""
    if date is None:
        return ""
    text = f"{date.day} {_MONTHS[date.month - 1]} {date.year}"
    return f"{weekday(date)} {text}" if with_weekday else text


def weekday(date: dt.date | None) -> str:
    """``Mon`` for a date (English, whatever the locale), ``""`` for none."""
    if date is None:
        return ""
    return ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")[date.weekday()]


@dataclass(frozen=True)
class SizeEntry:
    """A strut size of the plan's catalogue, as printed."""

    name: str
    colour: str
    css: str | None
    rgb: tuple[int, int, int] | None
    min_length: str
    max_length: str
    offset: str
    graduation: str


@dataclass(frozen=True)
class Cell:
    """One strut of one step: its reading, the change since the previous step, its size."""

    strut: int
    reading: str
    change: str
    moves: bool
    size: str
    css: str | None
    rgb: tuple[int, int, int] | None
    new_size: bool
    near_end: bool = False


@dataclass(frozen=True)
class StrutEntry:
    """A strut of the patient's frame as the patient's sheet names it: number, clip colour."""

    strut: int
    colour: str
    css: str | None
    rgb: tuple[int, int, int] | None
    size: str
    reading: str
    near_end: bool


@dataclass(frozen=True)
class Row:
    """One step: step 0 is the frame as mounted, then one row per adjustment."""

    step: int
    mounting: bool
    date: str
    weekday: str
    day: str
    slot: str
    cells: tuple[Cell, ...]
    instructions: tuple[str, ...]
    new_day: bool
    shade: bool
    plain_date: str = ""
    adjustment: str = ""
    checkup: bool = False
    patient_changes: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    """What the sheet prints under the row: its check-up, the stop line of the last row."""
    last: bool = False


@dataclass(frozen=True)
class ChangeEntry:
    """A strut change as the list of changes prints it."""

    strut: int
    step: int
    day: str
    date: str
    from_size: str
    to_size: str
    set_reading: str
    instruction: str
    words: str = ""


@dataclass(frozen=True)
class Prescription:
    """Everything a printed prescription shows, as strings (and the plot layouts)."""

    patient_ref: str
    plan_id: str
    revision: str
    parent_id: str | None
    created_at: str
    software_version: str
    mounting_case: str
    frame: tuple[str, ...]
    measurements: tuple[tuple[str, str], ...]
    sizes: tuple[SizeEntry, ...]
    mounted: tuple[Cell, ...]
    facts: tuple[tuple[str, str], ...]
    """The calendar's facts, then the uncertainty's and the readings at mounting's."""
    points: tuple[str, ...]
    warnings: tuple[str, ...]
    changes: tuple[ChangeEntry, ...]
    rows: tuple[Row, ...]
    figures: tuple[plot.Figure, ...]
    limb: str = ""
    struts: tuple[StrutEntry, ...] = ()
    overrides: tuple[str, ...] = ()
    latency: tuple[str, ...] = ()
    clinic_name: str = ""
    clinic_phone: str = ""
    clinic_surgeon: str = ""
    call_if: tuple[str, ...] = DEFAULT_CALL_IF
    calendar: tuple[str, ...] = ()
    paper_measurements: tuple[tuple[str, str], ...] = ()
    deformity: tuple[str, ...] = ()
    path: tuple[tuple[str, str], ...] = ()
    any_near_end: bool = False
    any_checkup: bool = False
    checkups: tuple[str, ...] = ()
    schedule_facts: tuple[tuple[str, str], ...] = ()
    """The calendar's facts alone (the pages show the uncertainty in a section of its own)."""
    superseded_by: int | None = None
    """The revision that replaces this plan, as the reader found it when reading (plans are
    never updated, so it is not part of the plan); ``None`` while none does."""

    @property
    def checkup_dates(self) -> str:
        """The check-up visits in one line ("Check-ups: Mon 8 Mar 2027 (day 7), ..."), or
        ``""`` for a plan without any."""
        visits = [
            f"{row.plain_date} (day {row.day})" if row.plain_date else f"day {row.day}"
            for row in self.rows
            if row.checkup
        ]
        return "Check-ups at the clinic: " + ", ".join(visits) + "." if visits else ""

    @property
    def superseded_banner(self) -> str:
        """The warning every page of a superseded prescription carries (``""`` if current)."""
        if self.superseded_by is None:
            return ""
        return f"Superseded by revision {self.superseded_by} - do not use"

    step_0_label: str = ""
    """Where step 0's readings come from, as its row and column are headed."""
    provisional: str = ""
    """The provisional mark of a plan whose step 0 was not read ("" once it was)."""

    catalogue_band: str = ""
    """The band of a plan made on the illustrative catalogue ("" on a hospital's own)."""

    @property
    def identity(self) -> str:
        """Whose plan, which plan, which revision: the running header's first part."""
        return (
            f"Patient {self.patient_ref} \N{MIDDLE DOT} plan {self.plan_id} "
            f"\N{MIDDLE DOT} revision {self.revision}"
        )

    @property
    def running_header(self) -> str:
        """The line repeated at the top of every printed page (with the illustrative
        catalogue's band, when the plan used it)."""
        band = f" \N{MIDDLE DOT} {self.catalogue_band}" if self.catalogue_band else ""
        return self.identity + band

    @property
    def override_banner(self) -> str:
        """The red box's lines as one string (CSS content, PDF header)."""
        return "OVERRIDDEN: " + "; ".join(self.overrides) + "."


def _size_entries(plan: Plan) -> dict[str, SizeEntry]:
    entries: dict[str, SizeEntry] = {}
    for size in plan.strut_sizes:
        entries[size.name] = SizeEntry(
            name=size.name,
            colour=colour_name(size.colour),
            css=css_colour(size.colour),
            rgb=colour_rgb(size.colour),
            min_length=fmt_number(size.min_length_mm),
            max_length=fmt_number(size.max_length_mm),
            offset=fmt_number(size.reading_offset_mm),
            graduation=fmt_number(size.graduation_mm),
        )
    return entries


def _graduations(plan: Plan) -> dict[str, int]:
    return {size.name: decimals_of(size.graduation_mm) for size in plan.strut_sizes}


def _cells(
    step: Step,
    previous: Step | None,
    sizes: Mapping[str, SizeEntry],
    decimals: Mapping[str, int],
) -> tuple[Cell, ...]:
    cells = []
    for k in range(6):
        size = step.strut_sizes[k]
        places = decimals.get(size, 1)
        change = fmt_change(step.strut_reading_changes_mm[k], places)
        entry = sizes.get(size)
        near = step.near_range_end_struts or ()
        cells.append(
            Cell(
                strut=k + 1,
                reading=fmt_mm(step.strut_readings_mm[k], places),
                change=change,
                moves=float(change) != 0,
                size=size,
                css=None if entry is None else entry.css,
                rgb=None if entry is None else entry.rgb,
                new_size=previous is not None and previous.strut_sizes[k] != size,
                near_end=(k + 1) in near,
            )
        )
    return tuple(cells)


def strut_colours(plan: Plan) -> tuple[str, ...]:
    """The clip colour word of each strut number 1-6 (the plan's, else the default)."""
    colours = plan.schedule.strut_colours
    if colours is None or len(colours) != 6:
        return DEFAULT_STRUT_COLOURS
    return tuple(colours)


def _change_words(plan: Plan) -> dict[int, list[str]]:
    """Each strut change in the patient's words, by the adjustment it comes before: made by
    the clinic at a visit, unless the request lets the patient change struts."""
    colours = strut_colours(plan)
    decimals = _graduations(plan)
    by_step = {step.step: step for step in plan.steps}
    by_patient = plan.request.correction.patient_changes_struts
    words: dict[int, list[str]] = {}
    for c in plan.strut_changes:
        step = by_step.get(c.step)
        when = f"day {c.day}" + (f", {plain_date(c.date, with_weekday=True)}" if c.date else "")
        slot = f"the {ordinal(step.slot)} adjustment of the day" if step else "this adjustment"
        reading = fmt_mm(c.set_reading_mm, decimals.get(c.to_size, 1))
        strut = f"strut {c.strut} ({colours[c.strut - 1]}, size {c.from_size})"
        if by_patient:
            text = (
                f"On {when}, before {slot}: set a new size {c.to_size} strut to {reading} mm "
                f"on its scale, then take out {strut} and put the new strut in its place. "
                "Change one strut at a time."
            )
        else:
            text = (
                f"At your clinic visit on {when}, before {slot}: the clinic changes {strut} "
                f"for a new size {c.to_size} strut set to {reading} mm. Do not change struts "
                "yourself: come to the clinic."
            )
        words.setdefault(c.step, []).append(text)
    return words


def _visit_words(visit: VisitOut) -> str:
    """A clinic visit's day and date."""
    date = plain_date(visit.date, with_weekday=True)
    return f"day {visit.day}" + (f", {date}" if date else "")


def _row_notes(plan: Plan, step: Step, last: bool) -> tuple[str, ...]:
    """The lines printed under a row: its check-up; on the last row, the stop line and the
    end-of-correction visit."""
    notes = []
    when = plain_date(step.date, with_weekday=True)
    if step.checkup and step.step > 0:
        notes.append(
            f"CHECK-UP after adjustment {step.step}: come to the clinic"
            + (f" on {when}" if when else "")
            + " and bring this sheet."
        )
    if last and step.step > 0:
        end = next(
            (v for v in plan.schedule.visits or () if "end_of_correction" in v.reasons), None
        )
        visit = "" if end is None else f" Come to the clinic on {_visit_words(end)}."
        notes.append(
            f"STOP TURNING AFTER THIS ROW: adjustment {step.step} is the last of the "
            f"correction.{visit}"
        )
    return tuple(notes)


def rows(plan: Plan) -> tuple[Row, ...]:
    """One row per step, with the strut-change instructions due before it."""
    sizes = _size_entries(plan)
    decimals = _graduations(plan)
    due: dict[int, list[str]] = {}
    for change in plan.strut_changes:
        due.setdefault(change.step, []).append(change.instruction)
    words = _change_words(plan)
    result: list[Row] = []
    previous: Step | None = None
    shade = False
    final = plan.steps[-1].step if plan.steps else -1
    for step in plan.steps:
        mounting = step.step == 0
        new_day = previous is None or previous.day != step.day
        if new_day and not mounting:
            shade = not shade
        result.append(
            Row(
                step=step.step,
                mounting=mounting,
                date="" if step.date is None else step.date.isoformat(),
                weekday=weekday(step.date),
                day=str(step.day),
                slot=str(step.slot),
                cells=_cells(step, previous, sizes, decimals),
                instructions=tuple(due.get(step.step, ())),
                new_day=new_day,
                shade=shade and not mounting,
                plain_date=plain_date(step.date, with_weekday=True),
                adjustment="" if mounting else ordinal(step.slot),
                checkup=bool(step.checkup) and not mounting,
                patient_changes=tuple(words.get(step.step, ())),
                notes=_row_notes(plan, step, step.step == final),
                last=step.step == final and step.step > 0,
            )
        )
        previous = step
    return tuple(result)


def _frame_lines(frame: Frame) -> tuple[str, ...]:
    if frame.proximal_ring_sides_mm is not None:
        proximal = " / ".join(fmt_number(v) for v in frame.proximal_ring_sides_mm)
        distal = " / ".join(fmt_number(v) for v in frame.distal_ring_sides_mm or ())
        return (
            "3-3 frame (ring triangles)",
            f"proximal ring sides a1 / a2 / a3: {proximal} mm",
            f"distal ring sides b1 / b2 / b3: {distal} mm",
        )
    lines = ["6-6 frame (joints, mm)"]
    for label, joints in (
        ("proximal A", frame.proximal_joints_mm),
        ("distal B", frame.distal_joints_mm),
    ):
        points = "; ".join(
            f"{label}{i + 1} ({', '.join(fmt_number(v) for v in joint)})"
            for i, joint in enumerate(joints or ())
        )
        lines.append(points)
    return tuple(lines)


def _unit(name: str) -> tuple[str, str]:
    for suffix, unit in (("_mm", " mm"), ("_deg", "\N{DEGREE SIGN}")):
        if name.endswith(suffix):
            return name[: -len(suffix)], unit
    return name, ""


def _measurements(measurements: Measurements) -> tuple[tuple[str, str], ...]:
    """Each measurement the request gave (in the order of the model's fields), as printed."""
    entries = []
    for name, value in measurements.model_dump(exclude_unset=True).items():
        if value is None:
            continue
        symbol, unit = _unit(name)
        entries.append((symbol, fmt_number(value) + unit))
    return tuple(entries)


def _facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    return (*_schedule_facts(plan), *_uncertainty_facts(plan), *_consistency_facts(plan))


def _schedule_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    s = plan.schedule
    per_day = s.adjustments_per_day
    counts = set(adjustments_by_day(plan).values())
    start = "not given (days only)" if s.start_date is None else s.start_date.isoformat()
    end = f"day {s.last_day}" if s.end_date is None else s.end_date.isoformat()
    a_day = f"{per_day} (slots 1-{per_day})" if per_day > 1 else "1"
    if counts and counts != {per_day}:
        a_day = (
            f"{per_day} asked; {min(counts)} to {max(counts)} on the sheet (an adjustment "
            "that would change no reading is left out)"
        )
    exact: tuple[tuple[str, str], ...] = ()
    if s.exact_days is not None and s.days_added_by_rounding is not None:
        exact = (
            (
                "Days",
                f"{s.days}: {s.exact_days} turned exactly, {s.days_added_by_rounding} added "
                "for the whole graduations of the readings",
            ),
        )
    return (
        ("Start date (day 1)", start),
        ("Last adjustment", end),
        ("Adjustments", f"{s.adjustments} on days {s.first_day}-{s.last_day}"),
        *exact,
        ("Adjustments a day", a_day),
        ("Trajectory", s.trajectory.replace("_", " ")),
        ("Strut catalogue", s.strut_catalogue),
        ("Largest rounding error", f"{fmt_fixed(s.max_rounding_error_mm)} mm"),
        ("Line deviation, max", f"{fmt_fixed(s.max_deviation_from_line_mm)} mm"),
        *((("Latency", f"{s.latency_days} days"),) if s.latency_days is not None else ()),
        *((("Surgery", s.surgery_date.isoformat()),) if s.surgery_date is not None else ()),
        *((("Check-ups", f"every {s.checkup_every_days} days"),) if s.checkup_every_days else ()),
    )


#: How the clinician's report names a measurement whose estimate drives the uncertainty.
_MEASUREMENT_WORDS = {
    "delta_Ax_deg": "the axial rotation estimate (delta_Ax)",
    "delta_0_deg": "the ring rotation (delta_0)",
    "beta_L_deg": "the lateral-view angle (beta_L)",
    "beta_AP_deg": "the AP-view angle (beta_AP)",
    "beta_L_prox_deg": "the proximal lateral-view angle",
    "beta_AP_prox_deg": "the proximal AP-view angle",
    "c_L_mm": "the distal fragment length (c_L)",
    "b_mm": "the proximal fragment length (b)",
    "b_L_mm": "the proximal fragment length (b_L)",
    "h_0_mm": "the mounting height (h_0)",
}
#: What to do about a measurement that drives the uncertainty.
_CONFIRM = {
    "delta_Ax_deg": "confirm it on CT",
    "delta_0_deg": "check the ring rotation on the axial view",
}


def measurement_words(name: str) -> str:
    """How the clinician's report names a measurement (``delta_Ax_deg``: "the axial rotation
    estimate (delta_Ax)"); a name it has no words for is itself."""
    if name in _MEASUREMENT_WORDS:
        return _MEASUREMENT_WORDS[name]
    if name[:2] in ("q_", "r_"):
        ring = "proximal" if name.startswith("q_") else "distal"
        return f"the {ring} bone-to-ring offset ({name.removesuffix('_mm')})"
    return name


def uncertainty_sentence(u: UncertaintyOut) -> str:
    """The Monte Carlo figures in one line: p50 and p95 of the residual at the fracture and of
    its angle (one decimal), and the trials."""
    return (
        f"residual at the fracture {fmt_fixed(u.residual_mm.p50, 1)} mm (p50), "
        f"{fmt_fixed(u.residual_mm.p95, 1)} mm (p95); angle {fmt_fixed(u.residual_deg.p50, 1)}"
        f" deg (p50), {fmt_fixed(u.residual_deg.p95, 1)} deg (p95); {u.trials} trials"
    )


def error_sources(u: UncertaintyOut, count: int = 3) -> tuple[str, ...]:
    """The ``count`` largest sources of the residual at the fracture in words, each with its
    share and what to do about it (a source without a share left out)."""
    sentences = []
    for name in u.largest_mm[:count]:
        share = u.share_mm.get(name, 0.0)
        if share <= 0.0:
            continue
        advice = _CONFIRM.get(name, "measure it again")
        sentences.append(
            f"{measurement_words(name)} gives {share * 100:.0f} % of the expected error at "
            f"the fracture: {advice}"
        )
    return tuple(sentences)


def _uncertainty_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The Monte Carlo figures, and the largest sources of error said in words."""
    u = plan.uncertainty
    if u is None:
        return ()
    return (
        ("Uncertainty", uncertainty_sentence(u)),
        *(("Source of error", sentence) for sentence in error_sources(u)),
    )


def consistency_sentence(m: MountingConsistencyOut) -> str:
    """How far the strut readings at mounting put the fragment end and the ring from where
    the radiographs put them (one decimal)."""
    return (
        f"the struts as read put the fragment end {fmt_fixed(m.distance_mm, 1)} mm and the "
        f"ring {fmt_fixed(m.angle_deg, 1)} deg from where the radiographs put them"
    )


def _consistency_facts(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The readings at mounting against the radiographs."""
    m = plan.mounting_consistency
    if m is None:
        return ()
    return (("Readings at mounting", consistency_sentence(m)),)


def _calendar(plan: Plan) -> tuple[str, ...]:
    """The schedule in the patient's words."""
    s = plan.schedule
    counts = set(adjustments_by_day(plan).values()) or {s.adjustments_per_day}
    words = {1: "once a day", 2: "twice a day"}
    if len(counts) == 1:
        (count,) = counts
        per_day = words.get(count, f"{count} times a day")
    else:
        per_day = f"{min(counts)} to {max(counts)} times a day (each day's rows below say how many)"
    span = f"days {s.first_day} to {s.last_day}"
    if s.start_date is not None and s.end_date is not None:
        span += f" ({plain_date(s.start_date)} to {plain_date(s.end_date)})"
    lines = [f"{s.adjustments} adjustments, {per_day}, on {span}."]
    if s.checkup_every_days:
        lines.append(
            f"Check-up at the clinic about every {s.checkup_every_days} days, on a clinic "
            "day: the rows marked CHECK-UP."
        )
    reasons = {
        "checkup": "check-up",
        "strut_change": "strut change",
        "end_of_correction": "end of the correction",
    }
    if s.visits:
        lines.append(
            "Clinic visits: "
            + "; ".join(
                f"{_visit_words(v)} ({', '.join(reasons[r] for r in v.reasons)})" for v in s.visits
            )
            + "."
        )
    return tuple(lines)


def _latency(plan: Plan) -> tuple[str, ...]:
    provisional = provisional_line(plan)
    return (*_latency_lines(plan), _mounting_note(plan), *((provisional,) if provisional else ()))


def _latency_lines(plan: Plan) -> tuple[str, ...]:
    s = plan.schedule
    start = plain_date(s.start_date, with_weekday=True)
    if plan.parent_id is not None:
        # a revision keeps the course's day numbers: its rows start where the course is
        when = f"day {s.first_day}" + (f", {start}" if start else "")
        return (f"This plan continues the correction: it continues on {when}.",)
    if s.latency_days is not None and s.surgery_date is not None:
        return (
            f"Surgery on {plain_date(s.surgery_date)}; start {s.latency_days} days later, "
            f"on {start} (day 1).",
        )
    if s.latency_days is not None:
        return (f"Day 1 is {s.latency_days} days after surgery.",)
    if s.start_date is not None:
        return (f"Day 1 is {start}.",)
    return ("Day 1 is the day the clinic tells you to start.",)


def _mounting_note(plan: Plan) -> str:
    """What the sheet says of step 0, the readings the plan starts from."""
    c = plan.start_checkup
    if c is not None:
        date = plain_date(c.date, with_weekday=True)
        when = f"day {c.day}" + (f", {date}" if date else "")
        return f"Step 0 is read at the check-up of {when}: your struts as the clinic read them."
    if plan.step_0_from_readings:
        return "Step 0 is read at the operation: your struts as the clinic read them."
    first = plan.schedule.first_day
    return (
        f"Step 0: check that the struts read these numbers before day {first}; if any "
        "differs by half a graduation or more, do not start: call the clinic."
    )


def step_0_label(plan: Plan) -> str:
    """Where step 0's readings come from, as its row is labelled (short: a table cell)."""
    c = plan.start_checkup
    if c is not None:
        return f"Read at the check-up of day {c.day}"
    if plan.step_0_from_readings:
        return "Read at the operation"
    return f"Check before day {plan.schedule.first_day}"


def provisional_line(plan: Plan) -> str:
    """The mark of a plan whose step 0 is computed, not read ("" when it was read)."""
    if plan.step_0_from_readings or plan.start_checkup is not None:
        return ""
    return (
        "PROVISIONAL: step 0 is computed from the X-rays, not read from the struts. Give the "
        "struts' readings as mounted to make the plan final."
    )


def _limb(plan: Plan) -> str:
    if plan.patient is None:
        return ""
    return f"{plan.patient.side} {plan.patient.bone}".capitalize()


def _deformity(plan: Plan) -> tuple[str, ...]:
    d = plan.request.deformity
    if d is None:
        return ()
    a1 = d.a1_direction if d.a1_direction is not None else f"{fmt_number(d.a1_angle)} deg"
    lines = [f"{d.side} {d.bone}".capitalize(), f"A1 points {a1}"]
    for component in CLINICAL_COMPONENTS:
        part = getattr(d, component.part)
        if part is None:
            continue
        value = fmt_number(getattr(part, component.unit))
        shown = f"{value}\N{DEGREE SIGN}" if component.unit == "deg" else f"{value} mm"
        lines.append(f"{component.label} {shown} {part.type}")
    offsets = plan.request.frame_offsets
    if offsets is not None:
        lines.append(
            f"ring centre {fmt_number(offsets.ap.mm)} mm {offsets.ap.type} (AP), "
            f"{fmt_number(offsets.lateral.mm)} mm {offsets.lateral.type} (lateral), "
            f"{fmt_number(offsets.axial.mm)} mm {offsets.axial.type} of the osteotomy"
        )
        if offsets.rotary is not None:
            lines.append(
                f"ring turned {fmt_number(offsets.rotary.deg)}\N{DEGREE SIGN} "
                f"{offsets.rotary.type} from where A1 is said to point"
            )
    return tuple(lines)


def _paper_measurements(plan: Plan) -> tuple[tuple[str, str], ...]:
    if plan.paper_measurements is None:
        return ()
    entries = []
    for name, value in plan.paper_measurements.model_dump().items():
        if value is None:
            continue
        symbol, unit = _unit(name)
        entries.append((symbol, fmt_fixed(value) + unit))
    return tuple(entries)


def _path(plan: Plan) -> tuple[tuple[str, str], ...]:
    """The path figures: smallest gap between the bone ends and strut clearance, largest
    joint angle."""
    s = plan.schedule
    entries: list[tuple[str, str]] = []
    if plan.bone_diameter_mm is not None:
        entries.append(("Bone diameter", f"{fmt_number(plan.bone_diameter_mm)} mm"))

    def extreme(values: list[tuple[float, int]], lowest: bool) -> tuple[float, int] | None:
        if not values:
            return None
        return min(values) if lowest else max(values)

    separation = extreme(
        [
            (v.bone_end_separation_mm, v.step)
            for v in plan.steps
            if v.bone_end_separation_mm is not None
        ],
        lowest=True,
    )
    if separation is not None:
        overlap = " (negative: the ends overlap)" if separation[0] < 0 else ""
        first, last = plan.steps[0], plan.steps[-1]
        ends = ""
        if first.bone_end_separation_mm is not None and last.bone_end_separation_mm is not None:
            ends = (
                f"; {fmt_fixed(first.bone_end_separation_mm)} mm at mounting, "
                f"{fmt_fixed(last.bone_end_separation_mm)} mm at the end"
            )
        entries.append(
            (
                "Gap between the bone ends",
                f"smallest {fmt_fixed(separation[0])} mm at step {separation[1]}{overlap}{ends}",
            )
        )
    clearance = extreme(
        [(v.strut_clearance_mm, v.step) for v in plan.steps if v.strut_clearance_mm is not None],
        lowest=True,
    )
    if clearance is not None:
        against = (
            ""
            if s.strut_diameter_mm is None
            else f"; strut diameter {fmt_number(s.strut_diameter_mm)} mm"
        )
        entries.append(
            (
                "Smallest strut clearance",
                f"{fmt_fixed(clearance[0])} mm at step {clearance[1]}{against}",
            )
        )
    angle = extreme(
        [(v.max_joint_angle_deg, v.step) for v in plan.steps if v.max_joint_angle_deg is not None],
        lowest=False,
    )
    if angle is not None:
        limit = (
            ""
            if s.max_joint_angle_deg is None
            else f"; limit {fmt_number(s.max_joint_angle_deg)}\N{DEGREE SIGN}"
        )
        entries.append(
            (
                "Largest joint angle",
                f"{fmt_fixed(angle[0], 1)}\N{DEGREE SIGN} at step {angle[1]}{limit}",
            )
        )
    return tuple(entries)


#: Print-friendly shades of the clip colour words (pure yellow vanishes on white paper).
_CLIP_RGB: Final[dict[str, tuple[int, int, int]]] = {
    "red": (214, 40, 40),
    "orange": (240, 140, 0),
    "yellow": (230, 194, 0),
    "green": (47, 158, 68),
    "blue": (28, 126, 214),
    "violet": (138, 79, 208),
}


def _clip_rgb(colour: str) -> tuple[int, int, int] | None:
    return _CLIP_RGB.get(colour.strip().lower()) or colour_rgb(colour)


def _struts(plan: Plan, mounted: tuple[Cell, ...]) -> tuple[StrutEntry, ...]:
    colours = strut_colours(plan)
    return tuple(
        StrutEntry(
            strut=c.strut,
            colour=colours[c.strut - 1],
            css=_css_of(_clip_rgb(colours[c.strut - 1])),
            rgb=_clip_rgb(colours[c.strut - 1]),
            size=c.size,
            reading=c.reading,
            near_end=c.near_end,
        )
        for c in mounted
    )


#: The points of interest the core names first: the distal fragment end, then its cortex
#: every 45 deg from u' (:func:`gsfixator_core.planning.delivery.points_of_interest`).
_CORTEX_POINTS: Final = range(1, 9)


def point_name(plan: Plan, index: int) -> str:
    """How the report names point of interest ``index``: a cortex point by its anatomical
    side when the plan knows the limb's side and where A1 points ("the anteromedial
    cortex"), else as the plan names it."""
    d = plan.request.deformity
    name = plan.points_of_interest[index].name
    if d is None or index not in _CORTEX_POINTS or not name.startswith("the cortex at "):
        return name
    return f"the {cortex_direction(45.0 * (index - 1), d.side, d.a1_angle)} cortex"


def _points(plan: Plan) -> tuple[str, ...]:
    """Each point's worst day, worst run of days and limit (docs/pace.md)."""
    window = plan.schedule.pace_window_days

    def run(p: PointOfInterestOut) -> str:
        if p.worst_window_mean_mm_per_day is None or window is None:
            return ""
        return f", {fmt_fixed(p.worst_window_mean_mm_per_day)} mm/day over its worst {window} days"

    return tuple(
        f"{point_name(plan, k)}: at most {fmt_fixed(p.max_speed_mm_per_day)} mm on a day{run(p)} "
        f"(limit {fmt_fixed(p.max_rate_mm_per_day)} mm/day)"
        for k, p in enumerate(plan.points_of_interest)
    )


def adjustments_by_day(plan: Plan) -> dict[int, int]:
    """How many adjustments each adjustment day of the plan has (its rows), by day."""
    counts: dict[int, int] = {}
    for step in plan.steps[1:]:
        counts[step.day] = counts.get(step.day, 0) + 1
    return counts


def _changes(plan: Plan) -> tuple[ChangeEntry, ...]:
    decimals = _graduations(plan)
    return tuple(
        ChangeEntry(
            strut=c.strut,
            step=c.step,
            day=str(c.day),
            date="" if c.date is None else c.date.isoformat(),
            from_size=c.from_size,
            to_size=c.to_size,
            set_reading=fmt_mm(c.set_reading_mm, decimals.get(c.to_size, 1)),
            instruction=c.instruction,
            words=" ".join(_change_words(plan).get(c.step, [])),
        )
        for c in plan.strut_changes
    )


#: How a time is written in a stored plan's JSON (pydantic's form: ``...T12:00:00.123456Z``).
_INSTANT: Final = TypeAdapter(datetime)


def checkup_lines(checkups: Sequence[CheckupOut]) -> tuple[str, ...]:
    """The plan's check-ups in the order recorded, one line each, in the clinician's words."""
    lines = []
    for c in checkups:
        when = f"day {c.day}" + ("" if c.date is None else f" ({plain_date(c.date)})")
        off = (
            "all struts on plan"
            if not c.off_plan_struts
            else "off plan: strut " + ", ".join(str(s) for s in c.off_plan_struts)
        )
        causes = "; ".join(c.likely_causes)
        lines.append(
            f"{when}: {off}; the frame {fmt_fixed(c.distance_mm, 1)} mm and "
            f"{fmt_fixed(c.angle_deg, 1)} deg from the plan" + (f"; {causes}" if causes else "")
        )
    return tuple(lines)


def prescription(plan: Plan, checkups: Sequence[CheckupOut] = ()) -> Prescription:
    """The printed prescription of a stored plan (and the check-ups recorded on it)."""
    request = plan.request
    table = rows(plan)
    mounted = table[0].cells if plan.steps else ()
    clinic = request.clinic
    return Prescription(
        checkups=checkup_lines(checkups),
        patient_ref=plan.patient_ref,
        plan_id=plan.id,
        revision=str(plan.revision),
        parent_id=plan.parent_id,
        created_at=str(_INSTANT.dump_python(plan.created_at, mode="json")),
        software_version=plan.software_version,
        mounting_case=str(request.mounting_case),
        frame=_frame_lines(request.frame),
        measurements=_measurements(request.measurements),
        sizes=tuple(_size_entries(plan).values()),
        mounted=mounted,
        facts=_facts(plan),
        schedule_facts=_schedule_facts(plan),
        points=_points(plan),
        warnings=tuple(w.message for w in plan.warnings),
        changes=_changes(plan),
        rows=table,
        figures=plot.figures(plan),
        limb=_limb(plan),
        struts=_struts(plan, mounted),
        overrides=tuple(
            OVERRIDE_TEXT.get(o, f"{o.replace('_', ' ').capitalize()} overridden by the surgeon")
            for o in plan.overrides or ()
        ),
        latency=_latency(plan),
        clinic_name="" if clinic is None else clinic.name,
        clinic_phone="" if clinic is None else clinic.phone,
        clinic_surgeon="" if clinic is None or clinic.surgeon is None else clinic.surgeon,
        call_if=DEFAULT_CALL_IF if clinic is None or not clinic.call_if else tuple(clinic.call_if),
        calendar=_calendar(plan),
        paper_measurements=_paper_measurements(plan),
        deformity=_deformity(plan),
        path=_path(plan),
        any_near_end=any(c.near_end for r in table for c in r.cells),
        any_checkup=any(r.checkup for r in table),
        step_0_label=step_0_label(plan),
        provisional=provisional_line(plan),
        catalogue_band=(ILLUSTRATIVE_BAND if plan.schedule.strut_catalogue_illustrative else ""),
    )
