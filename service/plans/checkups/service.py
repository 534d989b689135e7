"""A check-up against its plan: which strut is off, why it may be, where the frame stands.

The readings found are compared with the readings the plan prescribes when they were read:
after the check-up day's adjustments (its last row) or before them (the last row of the day
before); the pose they hold (direct kinematics) with the pose the
plan gives that day. Computes through the core (:mod:`gsfixator_core.checks.checkups`).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import uuid
from datetime import UTC, datetime
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from gsfixator_core import mounting_solution, rot_matrix
from gsfixator_core.checks.checkups import StrutFinding, checkup_report, strut_findings
from gsfixator_core.errors import InvalidInputError
from gsfixator_core.geometry.rotation import FloatArray
from gsfixator_core.inputs.anatomy import (
    CLINICAL_NAMES,
    ClinicalDeformity,
    PaperDeformity,
    clinical_deformity,
    paper_deformity,
)
from gsfixator_core.kinematics.mounting import Mounting
from gsfixator_core.planning.frame_state import implied_deformity
from gsfixator_core.planning.options import FrameState, RevisionStart, off_graduation_struts
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.db.engine import write_transaction
from service.kinematics.inputs import planned_frame
from service.plans.checkups.repository import CheckupRepository
from service.plans.core_inputs import (
    bone_end_gap_mm,
    plan_measurements,
    ring_a1_angle_deg,
    shortening_left_mm,
    strut_catalogue,
)
from service.plans.words import deformity_parts
from service.schemas import Plan
from service.schemas.base import is_id
from service.schemas.checkup import (
    CheckupOut,
    CheckupRequest,
    ResidualDeformity,
    StrutFindingOut,
)
from service.settings import Settings

__all__ = [
    "checkup_document",
    "checkup_of",
    "checkups_of",
    "checkup_revision_start",
    "checkup_step",
    "revision_request",
    "store_checkup",
    "stored_request",
    "stored_text",
]

#: The fields of a request's deformity that say where the limb is, not how it is deformed.
_DEFORMITY_FRAME = ("side", "bone", "a1_direction", "a1_angle_deg")


def checkup_step(plan: Plan, checkup: CheckupRequest) -> tuple[int, int, dt.date | None]:
    """``(step, day, date)``: the plan's step the check-up is compared with, its day and its
    date. Read after the day's adjustments, the step is the day's last adjustment (or the last
    one before it); read before them, the last adjustment of an earlier day (step 0 before day
    1 and on day 1 before its first adjustment)."""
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
    before = checkup.read == "before_adjustment"
    step = 0
    for s in steps:
        if s.step > 0 and (s.day < day or (s.day == day and not before)):
            step = s.step
    date = None if first.date is None else first.date + dt.timedelta(days=day - first.day)
    return step, day, date


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _cause_text(f: StrutFinding, plan: Plan, step: int) -> str | None:
    """The slip that explains strut ``f`` (compared with ``plan``'s ``step``), in words, with
    its size."""
    found, planned = f"{f.found_mm:g} mm", f"{f.prescribed_mm:g} mm"
    off = f"{abs(f.difference_mm):g} mm {'long' if f.difference_mm > 0 else 'short'}"
    if f.cause == "not_turned":
        k = f.missed_adjustments or 1
        was = plan.steps[step - k]
        when = "step 0" if was.step == 0 else f"day {was.day}"
        return (
            f"strut {f.strut} looks not turned for {_plural(k, 'adjustment')}: it reads "
            f"{found}, {off} of the {planned} prescribed, the reading of {when}"
        )
    if f.cause == "turned_wrong_way":
        return (
            f"strut {f.strut} looks turned the wrong way at the last adjustment: it reads "
            f"{found}, {off} of the {planned} prescribed"
        )
    if f.cause == "turned_twice":
        return (
            f"strut {f.strut} looks turned twice at the last adjustment: it reads {found}, "
            f"{off} of the {planned} prescribed"
        )
    if f.cause == "exchanged":
        return (
            f"struts {f.strut} and {f.exchanged_with} look exchanged: each shows the other's "
            f"reading ({off} on strut {f.strut})"
        )
    return None


def _read_before_the_day(
    plan: Plan, checkup: CheckupRequest, step: int, findings: tuple[StrutFinding, ...]
) -> str:
    """A hint when readings said to be taken after the day's adjustments are exactly the row
    before them: every strut off plan (two or more) looks not turned for the day's
    adjustments."""
    if checkup.read != "after_adjustment" or step == 0:
        return ""
    day = plan.steps[step].day
    today = [s.step for s in plan.steps if s.step > 0 and s.day == day]
    k = len(today)
    off = [f for f in findings if f.off_plan]
    if len(off) < 2 or any(f.cause != "not_turned" or f.missed_adjustments != k for f in off):
        return ""
    return (
        f"every strut off plan reads as before the {k} adjustment(s) of day {day}: if the "
        "struts were read before that day's adjustment, record the check-up as read "
        "before_adjustment (then they are on plan)"
    )


def checkup_document(plan: Plan, checkup: CheckupRequest, settings: Settings) -> CheckupOut:
    """The check-up report of ``checkup`` on ``plan`` (a new id and time)."""
    step, day, date = checkup_step(plan, checkup)
    planned = plan.steps[step]
    sizes = list(checkup.strut_sizes or planned.strut_sizes)
    catalogue = strut_catalogue(settings)
    index = [catalogue.index_of(name) for name in sizes]
    grad = np.array([catalogue.sizes[i].graduation_mm for i in index])
    rows = plan.steps[: step + 1]
    findings = strut_findings(
        checkup.strut_readings_mm,
        [s.strut_readings_mm for s in rows],
        grad,
        [[catalogue.index_of(name) for name in s.strut_sizes] for s in rows],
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
        text = _cause_text(f, plan, step)
        if text is not None and not (f.cause == "exchanged" and (f.exchanged_with or 0) < f.strut):
            causes.append(text)
    read_early = _read_before_the_day(plan, checkup, step, findings)
    if read_early:
        causes.append(read_early)
    return CheckupOut(
        id=str(uuid.uuid4()),
        plan_id=plan.id,
        created_at=datetime.now(UTC),
        day=day,
        date=date,
        step=step,
        read=checkup.read,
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
                missed_adjustments=f.missed_adjustments,
            )
            for f in findings
        ],
        likely_causes=causes,
        readings_between_graduations=list(
            off_graduation_struts(
                FrameState(
                    strut_sizes=tuple(sizes), strut_readings_mm=tuple(checkup.strut_readings_mm)
                ),
                catalogue,
            )
        ),
        distance_mm=report.distance_mm,
        angle_deg=report.angle_deg,
        distal_ring_center_mm=[float(v) for v in report.position_mm],
        residual_deformity=_residual(plan, checkup),
        deformity_left=_left(plan, mounting, report.position_mm, report.rotation),
    )


def _left(
    plan: Plan, mounting: Mounting, position_mm: FloatArray, rotation: FloatArray
) -> ResidualDeformity:
    """The deformity the check-up's readings hold (:func:`implied_deformity` at the pose they
    hold), in both forms where the plan knows the side and A1: what a revision from the
    check-up corrects."""
    paper = implied_deformity(mounting, position_mm, rotation)
    clinical = None
    known, a1 = plan.request.deformity, ring_a1_angle_deg(plan.request)
    if known is not None and a1 is not None:
        proximal = mounting.proximal_bone_rotation
        c = clinical_deformity(paper, known.side, a1, proximal)
        clinical = {name: float(getattr(c, name)) for name in CLINICAL_NAMES}
        start_gap = bone_end_gap_mm(plan, 0, proximal)
        clinical["short_mm"] = shortening_left_mm(clinical["short_mm"], start_gap, plan.request)
    return ResidualDeformity(paper=dataclasses.asdict(paper), clinical=clinical)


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
        clinical = {name: float(getattr(c, name)) for name in CLINICAL_NAMES}
    return ResidualDeformity(paper=dataclasses.asdict(paper), clinical=clinical)


def revision_request(parent: Plan, checkup: CheckupOut) -> dict[str, Any]:
    """The request of a revision from ``checkup``, as JSON values: the parent's, with the
    deformity the check-up's readings hold (``deformity_left``, in the terms the parent gave
    it: clinical parts or the six measurements) and no start date (the day after the
    check-up) nor readings at mounting (the revision starts from the check-up's)."""
    values: dict[str, Any] = parent.request.model_dump(mode="json", exclude_unset=True)
    values.get("correction", {}).pop("start_date", None)
    values.pop("frame_state", None)
    left = checkup.deformity_left
    if left is None:
        return values
    if "deformity" in values and left.clinical is not None:
        kept = {k: v for k, v in values["deformity"].items() if k in _DEFORMITY_FRAME}
        values["deformity"] = {**kept, **deformity_parts(left.clinical)}
    elif "deformity" not in values:
        values["measurements"] = {
            **values.get("measurements", {}),
            **{k: round(v, 2) for k, v in left.paper.items()},
        }
    return values


def checkup_revision_start(checkup: CheckupOut, settings: Settings) -> RevisionStart:
    """Where a revision from ``checkup`` starts: its readings as found, on its day."""
    catalogue = strut_catalogue(settings)
    index = [catalogue.index_of(name) for name in checkup.strut_sizes]
    lengths = catalogue.length_of_reading_mm(index, np.asarray(checkup.strut_readings_mm))
    read = ", ".join(f"{v:g}" for v in checkup.strut_readings_mm)
    when = f"day {checkup.day}" + ("" if checkup.date is None else f", {checkup.date:%a %d %b %Y}")
    held = None if checkup.deformity_left is None else checkup.deformity_left.paper
    return RevisionStart(
        lengths_mm=tuple(float(v) for v in lengths),
        strut_sizes=tuple(checkup.strut_sizes),
        last_day=checkup.day,
        last_date=checkup.date,
        described_as=f"the readings of the check-up of {when} (struts 1-6: {read} mm)",
        fracture_opening_mm=(
            None if held is None else (held["e_x_mm"], held["e_y_mm"], held["e_z_mm"])
        ),
    )


def store_checkup(
    session: Session, origin: audit.Origin, checkup: CheckupOut, *, request_json: str
) -> str:
    """Store ``checkup`` and its ``checkup.create`` audit entry in one write transaction (the
    entry holds the SHA-256 of the stored report); the report's stored text.

    ``origin`` names the caller, whose key id the check-up is recorded as created by."""
    with write_transaction(session):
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


def checkups_of(session: Session, plan_id: str) -> list[CheckupOut]:
    """The check-ups of a plan already seen through
    :func:`service.plans.access.plan_for`, in the order recorded."""
    return CheckupRepository(session).of_plan(plan_id)


def checkup_of(session: Session, plan_id: str, checkup_id: str) -> CheckupOut | None:
    """The check-up ``checkup_id`` of the plan ``plan_id`` (already seen through
    :func:`service.plans.access.plan_for`), ``None`` if that plan has no such check-up."""
    if not is_id(checkup_id):
        return None
    found = CheckupRepository(session).get(checkup_id)
    return found if found is not None and found.plan_id == plan_id else None


def stored_text(session: Session, checkup_id: str) -> str | None:
    """The stored report of check-up ``checkup_id`` (JSON text, as answered when it was
    recorded), ``None`` if there is none."""
    return CheckupRepository(session).get_json(checkup_id)


def stored_request(session: Session, checkup_id: str) -> str | None:
    """The check-up ``checkup_id`` as it was posted (JSON text), ``None`` if there is none."""
    return CheckupRepository(session).request_json(checkup_id)
