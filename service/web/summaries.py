"""What the pages say of plans: a patient's timeline, a plan's status, two plans compared,
how sure a plan is and how its readings at mounting agree with the radiographs.

Nothing clinical is computed: days, dates, readings, warnings, the uncertainty's figures and
the implied deformity are the stored plans'; the status only sets today's date against the
plan's calendar, and a difference is one stored reading less another. The uncertainty's
sentences are the clinician's report's (:mod:`service.render.view`), written once.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from gsfixator_core.anatomy import CLINICAL_COMPONENTS
from service.render.view import (
    consistency_sentence,
    decimals_of,
    error_sources,
    fmt_change,
    fmt_fixed,
    fmt_mm,
    fmt_number,
    measurement_words,
)
from service.schemas import Plan
from service.web.views import STRUT_COLOURS

__all__ = [
    "Agreement",
    "Comparison",
    "MountingSummary",
    "PlanFacts",
    "Share",
    "Status",
    "StrutComparison",
    "UncertaintySummary",
    "compare",
    "facts",
    "mounting",
    "status",
    "timeline",
    "uncertainty",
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


def facts(plan: Plan, today: dt.date, revisions: dict[str, int] | None = None) -> PlanFacts:
    """The plan's line (``revisions``: revision of each known plan id, for the parent's)."""
    s = plan.schedule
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
        status=status(plan, today),
        warnings=tuple(w.message for w in plan.warnings),
        software_version=plan.software_version,
    )


def timeline(plans: Sequence[Plan], today: dt.date) -> list[PlanFacts]:
    """A patient's plans, oldest first (each revision after the plan it revises)."""
    revisions = {plan.id: plan.revision for plan in plans}
    ordered = sorted(plans, key=lambda plan: (plan.created_at, plan.id))
    return [facts(plan, today, revisions) for plan in ordered]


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
class Comparison:
    """Two plans side by side."""

    first: PlanFacts
    second: PlanFacts
    struts: tuple[StrutComparison, ...]
    days_difference: int
    adjustments_difference: int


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
_SIGNED: Final = {
    c.name: (
        c.label.capitalize(),
        c.positive,
        c.negative,
        "\N{DEGREE SIGN}" if c.unit == "deg" else " mm",
    )
    for c in CLINICAL_COMPONENTS
}


def _signed_words(key: str, value: float) -> str:
    """A signed component in words (``-2.04`` of ``varus_deg``: "2.0° valgus"; zero: "0")."""
    _, positive, negative, unit = _SIGNED[key]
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
            measured=_signed_words(key, measured[key]),
            implied=_signed_words(key, m.implied_deformity[key]),
        )
        for key, (label, *_) in _SIGNED.items()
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
