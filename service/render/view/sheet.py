"""The patient's sheet beyond the rows: the calendar, the latency, the mounting note, the label
of step 0 and of a provisional plan, the struts with their clips, the strut changes by day
and the check-up lines."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Final

from pydantic import TypeAdapter

from service.render.view.document import Cell, ChangeEntry, StrutEntry
from service.render.view.formats import colour_rgb, css_of, fmt_fixed, fmt_mm, plain_date
from service.render.view.rows import change_words, graduations, strut_colours, visit_words
from service.schemas import Plan
from service.schemas.checkup import CheckupOut


def calendar(plan: Plan) -> tuple[str, ...]:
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
                f"{visit_words(v)} ({', '.join(reasons[r] for r in v.reasons)})" for v in s.visits
            )
            + "."
        )
    return tuple(lines)


def latency(plan: Plan) -> tuple[str, ...]:
    """The latency and mounting lines of the sheet, and the provisional line if any."""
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


def struts(plan: Plan, mounted: tuple[Cell, ...]) -> tuple[StrutEntry, ...]:
    """Each strut with its colour and its cell as mounted (``mounted``: step 0's cells)."""
    colours = strut_colours(plan)
    return tuple(
        StrutEntry(
            strut=c.strut,
            colour=colours[c.strut - 1],
            css=css_of(_clip_rgb(colours[c.strut - 1])),
            rgb=_clip_rgb(colours[c.strut - 1]),
            size=c.size,
            reading=c.reading,
            near_end=c.near_end,
        )
        for c in mounted
    )


def adjustments_by_day(plan: Plan) -> dict[int, int]:
    """How many adjustments each adjustment day of the plan has (its rows), by day."""
    counts: dict[int, int] = {}
    for step in plan.steps[1:]:
        counts[step.day] = counts.get(step.day, 0) + 1
    return counts


def changes(plan: Plan) -> tuple[ChangeEntry, ...]:
    """Each strut change of the plan, its readings with its size's decimals."""
    decimals = graduations(plan)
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
            words=" ".join(change_words(plan).get(c.step, [])),
        )
        for c in plan.strut_changes
    )


#: How a time is written in a stored plan's JSON (pydantic's form: ``...T12:00:00.123456Z``).
INSTANT: Final = TypeAdapter(datetime)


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
