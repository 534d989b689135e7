"""The prescription as a PDF document (:func:`render_pdf`): the patient's sheet first, the
clinician's report from a new page, the parts a reader asked for."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from datetime import datetime

from service.render.parts import Part
from service.render.pdf.page import latin
from service.render.pdf.report import ClinicianReport
from service.render.pdf.schedule_table import ScheduleTable
from service.render.pdf.sheet import PatientSheet
from service.render.view import prescription
from service.schemas import Plan
from service.schemas.checkup import CheckupOut


class _Document(PatientSheet, ScheduleTable, ClinicianReport):
    """A prescription's PDF: the patient's sheet, the schedule table and the clinician's report
    on one set of pages."""


def render_pdf(
    plan: Plan,
    checkups: Sequence[CheckupOut] = (),
    *,
    superseded_by: int | None = None,
    part: Part = "both",
) -> bytes:
    """The PDF of a stored plan (with the check-ups recorded on it); ``superseded_by``: the
    revision that replaces it, as the reader found it (every page then says so); ``part``:
    the patient's sheet, the clinician's report or both (:mod:`service.render.parts`)."""
    p = dataclasses.replace(prescription(plan, checkups), superseded_by=superseded_by)
    document = _Document(p)
    document.set_title(latin(f"Prescription {p.patient_ref} - plan {p.plan_id} rev {p.revision}"))
    document.set_subject("Strut adjustment prescription")
    document.set_creator(latin(f"gsfixator {p.software_version}"))
    document.set_lang("en")
    try:
        document.set_creation_date(datetime.fromisoformat(p.created_at.replace("Z", "+00:00")))
    except ValueError:
        pass
    if part != "clinician":
        document.add_page()
        document.sheet_title()
        document.when_and_clinic()
        document.sheet_struts()
        document.schedule()
        document.footnote()
    if part == "patient":
        return bytes(document.output())
    document.add_page()
    document.title_block()
    document.frame_and_schedule()
    document.struts()
    document.warnings_and_changes()
    document.figures()
    document.signoff()
    return bytes(document.output())
