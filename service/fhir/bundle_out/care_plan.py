"""The schedule as a ``CarePlan``: one activity per step (step 0 = the settings at mounting,
then each adjustment with its date and six strut readings), one per strut exchange, its
status, the checks the surgeon overrode and the warnings as notes."""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence

from fhir.resources.R4B.annotation import Annotation
from fhir.resources.R4B.careplan import CarePlan, CarePlanActivity, CarePlanActivityDetail
from fhir.resources.R4B.extension import Extension
from fhir.resources.R4B.period import Period
from fhir.resources.R4B.reference import Reference

from service.fhir import codes as c
from service.fhir.bundle_out.elements import (
    day_period,
    fhir_date,
    fhir_instant,
    fixator_concept,
    plan_identifier,
    quantity,
)
from service.fhir.bundle_out.request import ClinicReferences
from service.schemas import Plan, Step
from service.schemas.plan import (
    StrutChangeOut,
)


def _readings_text(readings_mm: Sequence[float]) -> str:
    return " / ".join(f"{value:g}" for value in readings_mm)


def _when(step: Step, per_day: int) -> tuple[Period | None, str | None]:
    """``(scheduledPeriod, scheduledString)`` of a step: its date, or its day without one."""
    if step.step == 0:
        return None, "at mounting"
    if step.date is not None:
        return day_period(step.date), None
    return None, f"day {step.day}, adjustment {step.slot} of {per_day}"


def _setting_activity(step: Step, per_day: int) -> CarePlanActivity:
    subs = [
        Extension(url="step", valueInteger=step.step),
        Extension(url="day", valueInteger=step.day),
        Extension(url="slot", valueInteger=step.slot),
    ]
    subs += [
        Extension(url="reading", valueQuantity=quantity(v, c.MM)) for v in step.strut_readings_mm
    ]
    subs += [Extension(url="size", valueString=size) for size in step.strut_sizes]
    if step.step == 0:
        code, text = c.FRAME_MOUNTING, "At mounting, struts 1-6 read"
    else:
        code, text = c.STRUT_ADJUSTMENT, f"Adjustment {step.step}: set struts 1-6 to"
    period, when = _when(step, per_day)
    detail = CarePlanActivityDetail(
        extension=[Extension(url=c.EXT_STRUT_SETTING, extension=subs)],
        code=fixator_concept(code),
        status="scheduled",
        scheduledPeriod=period,
        scheduledString=when,
        description=f"{text} {_readings_text(step.strut_readings_mm)} mm",
    )
    return CarePlanActivity(detail=detail)


def _change_activity(change: StrutChangeOut) -> CarePlanActivity:
    subs = [
        Extension(url="strut", valueInteger=change.strut),
        Extension(url="step", valueInteger=change.step),
        Extension(url="day", valueInteger=change.day),
        Extension(url="from_size", valueString=change.from_size),
        Extension(url="to_size", valueString=change.to_size),
        Extension(url="set_reading", valueQuantity=quantity(change.set_reading_mm, c.MM)),
    ]
    detail = CarePlanActivityDetail(
        extension=[Extension(url=c.EXT_STRUT_CHANGE, extension=subs)],
        code=fixator_concept(c.STRUT_CHANGE),
        status="scheduled",
        scheduledPeriod=None if change.date is None else day_period(change.date),
        scheduledString=(
            f"day {change.day}, before adjustment {change.step}" if change.date is None else None
        ),
        description=change.instruction,
    )
    return CarePlanActivity(detail=detail)


def _activities(plan: Plan) -> list[CarePlanActivity]:
    """Step 0, then each step's strut exchanges followed by its adjustment."""
    per_day = plan.schedule.adjustments_per_day
    due: dict[int, list[StrutChangeOut]] = {}
    for change in plan.strut_changes:
        due.setdefault(change.step, []).append(change)
    activities: list[CarePlanActivity] = []
    for step in plan.steps:
        activities += [_change_activity(change) for change in due.get(step.step, [])]
        activities.append(_setting_activity(step, per_day))
    return activities


def _status(plan: Plan, today: dt.date) -> str:
    end = plan.schedule.end_date
    return "completed" if end is not None and end < today else "active"


#: What each override lets through, for the CarePlan's notes.
_OVERRIDE_TEXT = {
    "rate_limit": "a schedule faster than the rate limits (an acute or fast correction)",
    "bone_contact": "bone ends pressed into each other on the way",
    "measurement_mismatch": "measurements that disagree beyond what measuring explains",
}


def _overrides(plan: Plan) -> list[str]:
    """The checks the plan records as overridden (a plan stored before it recorded them: the
    request's)."""
    if plan.overrides is not None:
        return list(plan.overrides)
    return list(plan.request.correction.overrides)


def care_plan_resource(
    plan: Plan,
    patient: Reference,
    supporting: list[Reference],
    today: dt.date,
    clinic: ClinicReferences,
) -> CarePlan:
    """The plan's schedule as a CarePlan for ``patient``: its period, status on ``today``,
    activities, overrides and warnings, the ``supporting`` resources and the clinic."""
    s = plan.schedule
    period = None
    if s.start_date is not None and s.end_date is not None:
        period = Period(start=fhir_date(s.start_date), end=fhir_date(s.end_date))
    replaces = None
    if plan.parent_id is not None:
        replaces = [Reference(type="CarePlan", identifier=plan_identifier(plan.parent_id))]
    overrides = _overrides(plan)
    notes = [
        Annotation(
            text=f"Override {name}: the surgeon overrode the {name} check; the plan allows "
            f"{_OVERRIDE_TEXT.get(name, name)}"
        )
        for name in overrides
    ]
    notes += [Annotation(text=f"Warning {w.code}: {w.message}") for w in plan.warnings]
    return CarePlan(
        extension=[
            Extension(url=c.EXT_REVISION, valueInteger=plan.revision),
            *(Extension(url=c.EXT_OVERRIDE, valueCode=name) for name in overrides),
        ],
        identifier=[plan_identifier(plan.id)],
        replaces=replaces,
        status=_status(plan, today),
        intent="plan",
        title=f"Hexapod fixator correction plan, revision {plan.revision}",
        description=(
            f"{s.adjustments} adjustments over {s.days} days, {s.adjustments_per_day} a day "
            f"({s.trajectory}); strut catalogue {s.strut_catalogue}."
        ),
        subject=patient,
        period=period,
        created=fhir_instant(plan.created_at),
        author=clinic.surgeon,
        contributor=None if clinic.clinic is None else [clinic.clinic],
        supportingInfo=supporting,
        activity=_activities(plan),
        note=notes or None,
    )
