"""What the pages say of plans: a patient's timeline, a plan's status, two plans compared,
how sure a plan is and how its readings at mounting agree with the radiographs.

Nothing clinical is computed: days, dates, readings, warnings, the uncertainty's figures and
the implied deformity are the stored plans'; the status only sets today's date against the
plan's calendar, and a difference is one stored reading less another. The uncertainty's
sentences are the clinician's report's (:mod:`service.render.view`), written once.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

from gsfixator_core.inputs import anatomy
from service.render.view import (
    consistency_sentence,
    decimals_of,
    error_sources,
    fmt_change,
    fmt_fixed,
    fmt_mm,
    fmt_number,
    measurement_words,
    plain_date,
)
from service.schemas import Plan
from service.web.views import STRUT_COLOURS

__all__ = [
    "CLINICAL_COMPONENT_WORDS",
    "Agreement",
    "Comparison",
    "MountingSummary",
    "PlanFacts",
    "Share",
    "Status",
    "StrutComparison",
    "UncertaintySummary",
    "InputDifference",
    "calendar_sentences",
    "compare",
    "INFO_WARNINGS",
    "WarningGroup",
    "checkup_days",
    "facts",
    "input_differences",
    "mounting",
    "signed_words",
    "status",
    "timeline",
    "uncertainty",
    "warning_groups",
]


@dataclass(frozen=True)
class Status:
    """Where the correction stands today: ``planned``, ``in progress``, ``done``, or
    ``undated`` (a plan without a start date has days only)."""

    name: str
    detail: str

    @property
    def css(self) -> str:
        """The CSS class of the badge."""
        return "status-" + self.name.replace(" ", "-")


def status(plan: Plan, today: dt.date) -> Status:
    """The plan's status on ``today`` from its first and last adjustment dates."""
    s = plan.schedule
    if s.start_date is None or s.end_date is None:
        return Status("undated", f"{s.days} days, no start date")
    if today < s.start_date:
        days = (s.start_date - today).days
        return Status("planned", f"starts in {days} day{'s' if days != 1 else ''}")
    if today > s.end_date:
        return Status("done", f"last adjustment {s.end_date.isoformat()}")
    day = s.first_day + (today - s.start_date).days
    return Status("in progress", f"day {day} of {s.first_day}-{s.last_day}")


@dataclass(frozen=True)
class PlanFacts:
    """A plan as a line of the timeline (and a column of a comparison)."""

    id: str
    revision: int
    parent_id: str | None
    parent_revision: int | None
    created: str
    adjustments: int
    days: int
    first_day: int
    last_day: int
    start: str
    end: str
    status: Status
    warnings: tuple[str, ...]
    software_version: str
    superseded_by: int | None = None
    """The revision of the newest plan revising it, found when read; ``None``: none does."""
    current: bool = False
    """The patient's newest plan that no other revises (a timeline marks it)."""


def facts(
    plan: Plan,
    today: dt.date,
    revisions: dict[str, int] | None = None,
    superseded_by: int | None = None,
) -> PlanFacts:
    """The plan's line (``revisions``: revision of each known plan id, for the parent's;
    ``superseded_by``: the revision of the newest plan revising it)."""
    s = plan.schedule
    state = (
        status(plan, today)
        if superseded_by is None
        else Status("superseded", f"superseded by revision {superseded_by} - do not use")
    )
    return PlanFacts(
        id=plan.id,
        revision=plan.revision,
        parent_id=plan.parent_id,
        parent_revision=None
        if plan.parent_id is None
        else (revisions or {}).get(plan.parent_id, plan.revision - 1),
        created=plan.created_at.astimezone(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        adjustments=s.adjustments,
        days=s.days,
        first_day=s.first_day,
        last_day=s.last_day,
        start="" if s.start_date is None else s.start_date.isoformat(),
        end="" if s.end_date is None else s.end_date.isoformat(),
        status=state,
        warnings=tuple(w.message for w in plan.warnings),
        software_version=plan.software_version,
        superseded_by=superseded_by,
    )


def timeline(plans: Sequence[Plan], today: dt.date) -> list[PlanFacts]:
    """A patient's plans, oldest first (each revision after the plan it revises): each one
    another listed plan revises marked superseded (by the newest such), and the newest of
    the others marked current."""
    revisions = {plan.id: plan.revision for plan in plans}
    ordered = sorted(plans, key=lambda plan: (plan.created_at, plan.id))
    newer: dict[str, int] = {}
    for plan in ordered:
        if plan.parent_id is not None:
            newer[plan.parent_id] = max(plan.revision, newer.get(plan.parent_id, 0))
    lines = [facts(plan, today, revisions, newer.get(plan.id)) for plan in ordered]
    current = [i for i, line in enumerate(lines) if line.superseded_by is None]
    if current:
        lines[current[-1]] = dataclasses.replace(lines[current[-1]], current=True)
    return lines


#: Warnings that inform rather than ask for a check (an assumption stated, a consequence of
#: the struts' graduation, Monte Carlo trials that did not converge); every other warning,
#: and any code not named here, is one to check before the plan is used.
INFO_WARNINGS: Final = frozenset(
    {"bone_diameter_assumed", "graduation_lengthens_schedule", "uncertainty_trials_failed"}
)


@dataclass(frozen=True)
class WarningGroup:
    """The warnings of one severity: its word (shown, not only its colour), CSS class and
    messages."""

    severity: str
    heading: str
    css: str
    messages: tuple[str, ...]


def warning_groups(plan: Plan) -> tuple[WarningGroup, ...]:
    """The plan's warnings by severity, those to check first; a group without any is left
    out."""
    check = tuple(w.message for w in plan.warnings if w.code not in INFO_WARNINGS)
    info = tuple(w.message for w in plan.warnings if w.code in INFO_WARNINGS)
    groups = (
        WarningGroup("Check", "Check before use", "severity-warn", check),
        WarningGroup("Note", "For information", "severity-info", info),
    )
    return tuple(group for group in groups if group.messages)


def checkup_days(plan: Plan) -> tuple[str, ...]:
    """The plan's check-up days as its page lists them: "day 7, Mon 8 Mar 2027" (the day's
    last adjustment marked ``checkup``)."""
    return tuple(
        f"day {step.day}" + (f", {plain_date(step.date, with_weekday=True)}" if step.date else "")
        for step in plan.steps
        if step.checkup
    )


@dataclass(frozen=True)
class StrutComparison:
    """One strut in two plans: sizes and readings at mounting and at the end, and the
    differences (second less first) of the joint-to-joint lengths set."""

    strut: int
    colour_name: str
    colour: str
    first_size: str
    first_start: str
    first_final: str
    second_size: str
    second_start: str
    second_final: str
    start_difference: str
    final_difference: str
    final_reading_difference: str
    """Second final reading less first, when both end on the same size (else empty)."""


@dataclass(frozen=True)
class InputDifference:
    """One value of the two requests that differs: where (a JSON Pointer into the request)
    and each plan's value as the request gave it (``"not given"`` where it gave none)."""

    pointer: str
    first: str
    second: str


@dataclass(frozen=True)
class Comparison:
    """Two plans side by side."""

    first: PlanFacts
    second: PlanFacts
    struts: tuple[StrutComparison, ...]
    days_difference: int
    adjustments_difference: int
    inputs: tuple[InputDifference, ...] = ()
    """The request values that differ (the patient reference aside), in pointer order."""
    sentences: tuple[str, ...] = ()
    """How the second plan's calendar stands against the first's, in words."""


def _leaves(value: Any, pointer: str = "") -> dict[str, Any]:
    """Every leaf of a JSON value by its JSON Pointer (a list of numbers is one leaf)."""
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(_leaves(item, f"{pointer}/{key}"))
        return out
    if isinstance(value, list) and any(isinstance(item, (dict, list)) for item in value):
        out = {}
        for index, item in enumerate(value):
            out.update(_leaves(item, f"{pointer}/{index}"))
        return out
    return {pointer: value}


def _input_text(value: Any) -> str:
    if value is None:
        return "not given"
    if isinstance(value, list):
        return ", ".join(_input_text(item) for item in value)
    if isinstance(value, float):
        return fmt_number(value)
    return str(value)


def input_differences(first: Plan, second: Plan) -> tuple[InputDifference, ...]:
    """The values the two plans' requests give differently (each as given, or not given)."""
    a = _leaves(first.request.model_dump(mode="json", exclude_unset=True))
    b = _leaves(second.request.model_dump(mode="json", exclude_unset=True))
    return tuple(
        InputDifference(pointer, _input_text(a.get(pointer)), _input_text(b.get(pointer)))
        for pointer in sorted(set(a) | set(b))
        if pointer != "/patient_ref" and a.get(pointer) != b.get(pointer)
    )


def _count(number: int, word: str) -> str:
    return f"{number} {word}{'' if number == 1 else 's'}"


def calendar_sentences(first: Plan, second: Plan) -> tuple[str, ...]:
    """The second plan's adjustments and end against the first's, in words (never a
    negative count)."""
    a, b = first.schedule, second.schedule
    names = (f"Revision {second.revision}", f"revision {first.revision}")
    more = b.adjustments - a.adjustments
    if more == 0:
        count = f"{names[0]} has as many adjustments as {names[1]} ({a.adjustments})."
    else:
        word = "more" if more > 0 else "fewer"
        count = (
            f"{names[0]} has {_count(b.adjustments, 'adjustment')}, {abs(more)} {word} than "
            f"{names[1]} ({a.adjustments})."
        )
    if a.end_date is not None and b.end_date is not None:
        later = (b.end_date - a.end_date).days
        where = f"{plain_date(b.end_date, with_weekday=True)}, day {b.last_day}"
    else:
        later = b.last_day - a.last_day
        where = f"day {b.last_day}"
    if later == 0:
        ends = f"{names[0]} ends on the same day as {names[1]} ({where})."
    else:
        when = "later" if later > 0 else "earlier"
        ends = f"{names[0]} ends {_count(abs(later), 'day')} {when} than {names[1]} ({where})."
    return count, ends


def _decimals(plan: Plan, size: str) -> int:
    for entry in plan.strut_sizes:
        if entry.name == size:
            return decimals_of(entry.graduation_mm)
    return 1


def compare(first: Plan, second: Plan, today: dt.date) -> Comparison:
    """``second`` against ``first`` (e.g. a revision against its parent)."""
    revisions = {first.id: first.revision, second.id: second.revision}
    a0, a1 = first.steps[0], first.steps[-1]
    b0, b1 = second.steps[0], second.steps[-1]
    struts = []
    for k in range(6):
        da = _decimals(first, a1.strut_sizes[k])
        db = _decimals(second, b1.strut_sizes[k])
        places = max(da, db, 1)
        same_size = a1.strut_sizes[k] == b1.strut_sizes[k]
        struts.append(
            StrutComparison(
                strut=k + 1,
                colour_name=STRUT_COLOURS[k][0],
                colour=STRUT_COLOURS[k][1],
                first_size=a1.strut_sizes[k],
                first_start=fmt_mm(a0.strut_readings_mm[k], _decimals(first, a0.strut_sizes[k])),
                first_final=fmt_mm(a1.strut_readings_mm[k], da),
                second_size=b1.strut_sizes[k],
                second_start=fmt_mm(b0.strut_readings_mm[k], _decimals(second, b0.strut_sizes[k])),
                second_final=fmt_mm(b1.strut_readings_mm[k], db),
                start_difference=fmt_change(
                    b0.set_strut_lengths_mm[k] - a0.set_strut_lengths_mm[k], places
                ),
                final_difference=fmt_change(
                    b1.set_strut_lengths_mm[k] - a1.set_strut_lengths_mm[k], places
                ),
                final_reading_difference=fmt_change(
                    b1.strut_readings_mm[k] - a1.strut_readings_mm[k], places
                )
                if same_size
                else "",
            )
        )
    return Comparison(
        first=facts(first, today, revisions),
        second=facts(second, today, revisions),
        struts=tuple(struts),
        days_difference=second.schedule.days - first.schedule.days,
        adjustments_difference=second.schedule.adjustments - first.schedule.adjustments,
        inputs=input_differences(first, second),
        sentences=calendar_sentences(first, second),
    )


@dataclass(frozen=True)
class Share:
    """One measurement's part in the uncertainty: its error's standard deviation and its
    shares of the residual's variance at the fracture and of its angle."""

    name: str
    words: str
    sd: str
    share_mm: str
    share_deg: str


@dataclass(frozen=True)
class UncertaintySummary:
    """How sure the correction is, as the page shows it (figures to one decimal, as the
    clinician's report rounds them)."""

    trials: int
    failed_trials: int
    residual_mm_p50: str
    residual_mm_p95: str
    residual_deg_p50: str
    residual_deg_p95: str
    sources: tuple[str, ...]
    """The three largest sources in the report's words."""
    shares: tuple[Share, ...]
    """Every measurement, largest share of the residual at the fracture first."""


def _percent(share: float) -> str:
    return f"{share * 100:.0f} %"


def _with_unit(name: str, text: str) -> str:
    """``text`` with the unit of measurement ``name`` (``_mm``: " mm", ``_deg``: "°")."""
    unit = " mm" if name.endswith("_mm") else "\N{DEGREE SIGN}" if name.endswith("_deg") else ""
    return text + unit


def uncertainty(plan: Plan) -> UncertaintySummary | None:
    """The plan's uncertainty as the page shows it, or ``None`` for a plan without one."""
    u = plan.uncertainty
    if u is None:
        return None
    names = sorted(u.sd, key=lambda name: (-u.share_mm.get(name, 0.0), name))
    return UncertaintySummary(
        trials=u.trials,
        failed_trials=u.failed_trials,
        residual_mm_p50=fmt_fixed(u.residual_mm.p50, 1),
        residual_mm_p95=fmt_fixed(u.residual_mm.p95, 1),
        residual_deg_p50=fmt_fixed(u.residual_deg.p50, 1),
        residual_deg_p95=fmt_fixed(u.residual_deg.p95, 1),
        sources=error_sources(u),
        shares=tuple(
            Share(
                name=name,
                words=measurement_words(name),
                sd=_with_unit(name, fmt_number(u.sd[name])),
                share_mm=_percent(u.share_mm.get(name, 0.0)),
                share_deg=_percent(u.share_deg.get(name, 0.0)),
            )
            for name in names
        ),
    )


@dataclass(frozen=True)
class Agreement:
    """One quantity of the deformity: as the plan used it and as the readings imply it."""

    quantity: str
    measured: str
    implied: str


@dataclass(frozen=True)
class MountingSummary:
    """The readings at mounting against the radiographs."""

    distance: str
    angle: str
    sentence: str
    paper: tuple[Agreement, ...]
    """The six paper measurements: the plan's against the readings'."""
    clinical: tuple[Agreement, ...]
    """The clinical deformity, when the request gave one: the request's against the
    readings'."""


#: The clinical components as the core signs them: label, the word of a positive value, of a
#: negative one, the unit.
CLINICAL_COMPONENT_WORDS: Final = {
    c.name: (
        c.label.capitalize(),
        c.positive,
        c.negative,
        "\N{DEGREE SIGN}" if c.unit == "deg" else " mm",
    )
    for c in anatomy.CLINICAL_COMPONENTS
}


def signed_words(key: str, value: float) -> str:
    """A signed component in words (``-2.04`` of ``varus_deg``: "2.0° valgus"; zero: "0")."""
    _, positive, negative, unit = CLINICAL_COMPONENT_WORDS[key]
    text = fmt_fixed(abs(value), 1)
    if float(text) == 0:
        return f"0.0{unit}"
    return f"{text}{unit} {positive if value > 0 else negative}"


def _paper_agreements(plan: Plan) -> tuple[Agreement, ...]:
    m = plan.mounting_consistency
    assert m is not None
    used = plan.paper_measurements
    rows = []
    for name, implied in m.implied_measurements.model_dump().items():
        measured = None if used is None else getattr(used, name)
        symbol = name.removesuffix("_mm").removesuffix("_deg")
        rows.append(
            Agreement(
                quantity=symbol,
                measured="" if measured is None else _with_unit(name, fmt_fixed(measured)),
                implied="" if implied is None else _with_unit(name, fmt_fixed(implied)),
            )
        )
    return tuple(rows)


def _clinical_agreements(plan: Plan) -> tuple[Agreement, ...]:
    m = plan.mounting_consistency
    d = plan.request.deformity
    if m is None or d is None or m.implied_deformity is None:
        return ()
    measured = d.signed()
    return tuple(
        Agreement(
            quantity=label,
            measured=signed_words(key, measured[key]),
            implied=signed_words(key, m.implied_deformity[key]),
        )
        for key, (label, *_) in CLINICAL_COMPONENT_WORDS.items()
        if key in m.implied_deformity
    )


def mounting(plan: Plan) -> MountingSummary | None:
    """The plan's readings at mounting against its radiographs, or ``None`` for a plan
    without readings (no ``frame_state``)."""
    m = plan.mounting_consistency
    if m is None:
        return None
    return MountingSummary(
        distance=fmt_fixed(m.distance_mm, 1),
        angle=fmt_fixed(m.angle_deg, 1),
        sentence=consistency_sentence(m),
        paper=_paper_agreements(plan),
        clinical=_clinical_agreements(plan),
    )
