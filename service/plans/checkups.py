"""A check-up against its plan: which strut is off, why it may be, where the frame stands.

The readings found are compared with the readings the plan prescribes after the last
adjustment of the check-up's day; the pose they hold (direct kinematics) with the pose the
plan gives that day. Computes through the core (:mod:`gsfixator_core.checkups`).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import uuid
from datetime import UTC, datetime

import numpy as np
from sqlalchemy.orm import Session

from gsfixator_core import mounting_solution, rot_matrix
from gsfixator_core.anatomy import (
    ClinicalDeformity,
    PaperDeformity,
    clinical_deformity,
    paper_deformity,
)
from gsfixator_core.checkups import StrutFinding, checkup_report, strut_findings
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.options import RevisionStart
from service.db.engine import WRITE
from service.kinematics.inputs import planned_frame
from service.plans.checkup_repository import CheckupRepository
from service.plans.planning import plan_measurements, ring_a1_angle_deg, strut_catalogue
from service.schemas import Plan
from service.schemas.checkup import (
    CheckupOut,
    CheckupRequest,
    ResidualDeformity,
    StrutFindingOut,
)
from service.settings import Settings
from service.trust import audit
from service.trust.canonical import sha256_hex

__all__ = ["checkup_document", "checkup_revision_start", "checkup_step", "store_checkup"]

_CLINICAL = (
    "varus_deg",
    "procurvatum_deg",
    "internal_rotation_deg",
    "medial_translation_mm",
    "anterior_translation_mm",
    "short_mm",
)


def checkup_step(plan: Plan, checkup: CheckupRequest) -> tuple[int, int, dt.date | None]:
    """``(step, day, date)``: the plan's step the check-up is compared with (the last
    adjustment on or before its day; step 0 before day 1), its day and its date."""
    steps = plan.steps
    first = steps[1]
    if checkup.date is not None:
        if first.date is None:
            raise InvalidInputError(
                "this plan has no dates: give the check-up's day instead", field="date"
            )
        day = first.day + (checkup.date - first.date).days
        if day < 0:
            raise InvalidInputError("the check-up lies before the plan's day 0", field="date")
    else:
        assert checkup.day is not None
        day = checkup.day
    step = 0
    for s in steps:
        if s.step > 0 and s.day <= day:
            step = s.step
    date = None if first.date is None else first.date + dt.timedelta(days=day - first.day)
    return step, day, date


def _cause_text(f: StrutFinding, previous: float) -> str | None:
    """The slip that explains strut ``f``, in words (``previous``: its reading before the
    last prescribed adjustment)."""
    found, planned = f"{f.found_mm:g}", f"{f.prescribed_mm:g}"
    if f.cause == "not_turned":
        return (
            f"strut {f.strut} looks not turned: it reads {found}, the reading before the "
            f"last adjustment ({previous:g})"
        )
    if f.cause == "turned_wrong_way":
        return f"strut {f.strut} looks turned the wrong way: it reads {found}, not {planned}"
    if f.cause == "turned_twice":
        return f"strut {f.strut} looks turned twice: it reads {found}, not {planned}"
    if f.cause == "exchanged":
        return (
            f"struts {f.strut} and {f.exchanged_with} look exchanged: each shows the other's "
            "reading"
        )
    return None


def checkup_document(plan: Plan, checkup: CheckupRequest, settings: Settings) -> CheckupOut:
    """The check-up report of ``checkup`` on ``plan`` (a new id and time)."""
    step, day, date = checkup_step(plan, checkup)
    planned = plan.steps[step]
    before = plan.steps[max(step - 1, 0)]
    sizes = list(checkup.strut_sizes or planned.strut_sizes)
    catalogue = strut_catalogue(settings)
    index = [catalogue.index_of(name) for name in sizes]
    grad = np.array([catalogue.sizes[i].graduation_mm for i in index])
    findings = strut_findings(
        checkup.strut_readings_mm, planned.strut_readings_mm, before.strut_readings_mm, grad
    )
    frame = planned_frame(plan)
    measurements, _ = plan_measurements(plan.request)
    mounting = mounting_solution(frame, measurements)
    report = checkup_report(
        frame,
        mounting,
        catalogue.length_of_reading_mm(index, np.asarray(checkup.strut_readings_mm)),
        planned.distal_ring_center_mm,
        rot_matrix(*np.radians(planned.rotation_deg)),
        findings,
    )
    causes: list[str] = []
    for f in findings:
        text = _cause_text(f, before.strut_readings_mm[f.strut - 1])
        if text is not None and not (f.cause == "exchanged" and (f.exchanged_with or 0) < f.strut):
            causes.append(text)
    return CheckupOut(
        id=str(uuid.uuid4()),
        plan_id=plan.id,
        created_at=datetime.now(UTC),
        day=day,
        date=date,
        step=step,
        strut_sizes=sizes,
        strut_readings_mm=list(checkup.strut_readings_mm),
        prescribed_readings_mm=list(planned.strut_readings_mm),
        differences_mm=[f.difference_mm for f in findings],
        off_plan_struts=list(report.off_plan_struts),
        struts=[
            StrutFindingOut(
                strut=f.strut,
                prescribed_mm=f.prescribed_mm,
                found_mm=f.found_mm,
                difference_mm=f.difference_mm,
                off_plan=f.off_plan,
                cause=f.cause,
                exchanged_with=f.exchanged_with,
            )
            for f in findings
        ],
        likely_causes=causes,
        distance_mm=report.distance_mm,
        angle_deg=report.angle_deg,
        distal_ring_center_mm=[float(v) for v in report.position_mm],
        residual_deformity=_residual(plan, checkup),
    )


def _residual(plan: Plan, checkup: CheckupRequest) -> ResidualDeformity | None:
    """The deformity the check-up's new radiographs show, in both forms where possible."""
    known = plan.request.deformity
    if checkup.deformity is not None:
        d = checkup.deformity
        paper = paper_deformity(
            ClinicalDeformity(side=d.side, a1_angle_deg=d.a1_angle, **d.signed())
        )
        return ResidualDeformity(
            paper=dataclasses.asdict(paper), clinical={k: float(v) for k, v in d.signed().items()}
        )
    if checkup.measurements is None:
        return None
    paper = PaperDeformity(**checkup.measurements.model_dump())
    clinical = None
    if known is not None:
        a1 = ring_a1_angle_deg(plan.request)  # the rotary frame offset applied
        c = clinical_deformity(paper, known.side, known.a1_angle if a1 is None else a1)
        clinical = {name: float(getattr(c, name)) for name in _CLINICAL}
    return ResidualDeformity(paper=dataclasses.asdict(paper), clinical=clinical)


def checkup_revision_start(checkup: CheckupOut, settings: Settings) -> RevisionStart:
    """Where a revision from ``checkup`` starts: its readings as found, on its day."""
    catalogue = strut_catalogue(settings)
    index = [catalogue.index_of(name) for name in checkup.strut_sizes]
    lengths = catalogue.length_of_reading_mm(index, np.asarray(checkup.strut_readings_mm))
    return RevisionStart(
        lengths_mm=tuple(float(v) for v in lengths),
        strut_sizes=tuple(checkup.strut_sizes),
        last_day=checkup.day,
        last_date=checkup.date,
    )


def store_checkup(
    session: Session, origin: audit.Origin, checkup: CheckupOut, *, request_json: str
) -> str:
    """Store ``checkup`` and its ``checkup.create`` audit entry in one write transaction (the
    entry holds the SHA-256 of the stored report); the report's stored text.

    ``origin`` names the caller, whose key id the check-up is recorded as created by."""
    with session.begin():
        session.connection(execution_options=WRITE)
        text = CheckupRepository(session).insert(
            checkup, request_json=request_json, created_by=origin.api_key_id
        )
        audit.append(
            session,
            origin,
            action="checkup.create",
            status=201,
            plan_id=checkup.plan_id,
            document_sha256=sha256_hex(text),
        )
    return text
