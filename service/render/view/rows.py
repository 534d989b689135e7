"""The schedule's rows as the patient's sheet prints them: each strut's reading in its cell,
the sizes and their changes in words, the visits and the notes of a row, the strut colours."""

from __future__ import annotations

from collections.abc import Mapping

from service.render.view.document import DEFAULT_STRUT_COLOURS, Cell, Row, SizeEntry
from service.render.view.formats import (
    colour_name,
    colour_rgb,
    css_colour,
    decimals_of,
    fmt_change,
    fmt_mm,
    fmt_number,
    ordinal,
    plain_date,
    weekday,
)
from service.schemas import Plan, Step
from service.schemas.plan import (
    VisitOut,
)


def size_entries(plan: Plan) -> dict[str, SizeEntry]:
    """Each strut size of the plan by its name, as the sheet lists it."""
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


def graduations(plan: Plan) -> dict[str, int]:
    """The decimals of each strut size's graduation, by size name."""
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


def change_words(plan: Plan) -> dict[int, list[str]]:
    """Each strut change in the patient's words, by the adjustment it comes before: made by
    the clinic at a visit, unless the request lets the patient change struts."""
    colours = strut_colours(plan)
    decimals = graduations(plan)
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


def visit_words(visit: VisitOut) -> str:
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
        visit = "" if end is None else f" Come to the clinic on {visit_words(end)}."
        notes.append(
            f"STOP TURNING AFTER THIS ROW: adjustment {step.step} is the last of the "
            f"correction.{visit}"
        )
    return tuple(notes)


def rows(plan: Plan) -> tuple[Row, ...]:
    """One row per step, with the strut-change instructions due before it."""
    sizes = size_entries(plan)
    decimals = graduations(plan)
    due: dict[int, list[str]] = {}
    for change in plan.strut_changes:
        due.setdefault(change.step, []).append(change.instruction)
    words = change_words(plan)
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
