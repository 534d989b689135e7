"""The prescription of a plan (:func:`prescription`), put together from its sheet, its rows and
its report."""

from __future__ import annotations

from collections.abc import Sequence

from service.render import plot
from service.render.view.document import (
    DEFAULT_CALL_IF,
    ILLUSTRATIVE_BAND,
    OVERRIDE_TEXT,
    Prescription,
)
from service.render.view.report import (
    deformity,
    facts,
    frame_lines,
    limb,
    measurements,
    paper_measurements,
    path,
    points,
    schedule_facts,
)
from service.render.view.rows import rows, size_entries
from service.render.view.sheet import (
    INSTANT,
    calendar,
    changes,
    checkup_lines,
    latency,
    provisional_line,
    step_0_label,
    struts,
)
from service.schemas import Plan
from service.schemas.checkup import CheckupOut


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
        created_at=str(INSTANT.dump_python(plan.created_at, mode="json")),
        software_version=plan.software_version,
        mounting_case=str(request.mounting_case),
        frame=frame_lines(request.frame),
        measurements=measurements(request.measurements),
        sizes=tuple(size_entries(plan).values()),
        mounted=mounted,
        facts=facts(plan),
        schedule_facts=schedule_facts(plan),
        points=points(plan),
        warnings=tuple(w.message for w in plan.warnings),
        changes=changes(plan),
        rows=table,
        figures=plot.figures(plan),
        limb=limb(plan),
        struts=struts(plan, mounted),
        overrides=tuple(
            OVERRIDE_TEXT.get(o, f"{o.replace('_', ' ').capitalize()} overridden by the surgeon")
            for o in plan.overrides or ()
        ),
        latency=latency(plan),
        clinic_name="" if clinic is None else clinic.name,
        clinic_phone="" if clinic is None else clinic.phone,
        clinic_surgeon="" if clinic is None or clinic.surgeon is None else clinic.surgeon,
        call_if=DEFAULT_CALL_IF if clinic is None or not clinic.call_if else tuple(clinic.call_if),
        calendar=calendar(plan),
        paper_measurements=paper_measurements(plan),
        deformity=deformity(plan),
        path=path(plan),
        any_near_end=any(c.near_end for r in table for c in r.cells),
        any_checkup=any(r.checkup for r in table),
        step_0_label=step_0_label(plan),
        provisional=provisional_line(plan),
        catalogue_band=(ILLUSTRATIVE_BAND if plan.schedule.strut_catalogue_illustrative else ""),
    )
