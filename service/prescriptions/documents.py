"""A plan's prescription as a response: JSON, CSV, printable A4 HTML or PDF, rendered from
the stored (already authorised) plan and the check-ups recorded on it; computes nothing
clinical."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final

from fastapi import Response
from sqlalchemy.orm import Session

from service.plans.checkups import service as checkups
from service.plans.repository import PlanRepository
from service.prescriptions.cache import RenderedCache, rendered_key
from service.render import csv as csv_render
from service.render import html as html_render
from service.render import pdf as pdf_render
from service.render.parts import Part
from service.schemas import Plan
from service.schemas.checkup import CheckupOut
from service.schemas.schedule import PlanSchedule

__all__ = [
    "CSV",
    "FORMATS",
    "HTML",
    "JSON",
    "PDF",
    "Printing",
    "plan_checkups",
    "plan_printing",
    "prescription_response",
    "superseded_by",
]

JSON: Final = "application/json"
CSV: Final = "text/csv"
HTML: Final = "text/html"
PDF: Final = "application/pdf"

#: The media type of each format's name.
FORMATS: Final = {"json": JSON, "csv": CSV, "html": HTML, "pdf": PDF}


def _filename(plan_id: str, suffix: str) -> str:
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", plan_id)
    return f"plan-{safe}-{suffix}"


@dataclass(frozen=True)
class Printing:
    """How a printed format is rendered: the revision that supersedes the plan (read when
    the plan is read: plans are never updated), or ``None``, and the part printed."""

    superseded_by: int | None = None
    part: Part = "both"


def _json(plan: Plan, checkups: Sequence[CheckupOut], _: Printing) -> Response:
    return Response(PlanSchedule.from_plan(plan).model_dump_json(), media_type=JSON)


def _csv(plan: Plan, checkups: Sequence[CheckupOut], _: Printing) -> Response:
    name = _filename(plan.id, "schedule.csv")
    return Response(
        csv_render.render_csv(plan),
        media_type=csv_render.MEDIA_TYPE,
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )


def _html(plan: Plan, checkups: Sequence[CheckupOut], printing: Printing) -> Response:
    return Response(
        html_render.render_html(
            plan, checkups, superseded_by=printing.superseded_by, part=printing.part
        ),
        media_type=html_render.MEDIA_TYPE,
        headers={"Content-Security-Policy": html_render.CONTENT_SECURITY_POLICY},
    )


def _pdf(plan: Plan, checkups: Sequence[CheckupOut], printing: Printing) -> Response:
    return _pdf_response(plan.id, printing, _pdf_bytes(plan, checkups, printing))


def _pdf_bytes(plan: Plan, checkups: Sequence[CheckupOut], printing: Printing) -> bytes:
    return pdf_render.render_pdf(
        plan, checkups, superseded_by=printing.superseded_by, part=printing.part
    )


def _pdf_response(plan_id: str, printing: Printing, pdf: bytes) -> Response:
    suffix = "prescription.pdf" if printing.part == "both" else f"{printing.part}.pdf"
    name = _filename(plan_id, suffix)
    return Response(
        pdf,
        media_type=pdf_render.MEDIA_TYPE,
        headers={"Content-Disposition": f'inline; filename="{name}"'},
    )


#: Each format's renderer: the plan, its check-ups, and how it is printed.
_RENDERERS: Final[dict[str, Callable[[Plan, Sequence[CheckupOut], Printing], Response]]] = {
    JSON: _json,
    CSV: _csv,
    HTML: _html,
    PDF: _pdf,
}


def plan_checkups(session: Session, plan_id: str, media_type: str) -> list[CheckupOut]:
    """The check-ups a prescription in ``media_type`` prints (the printed ones, HTML and PDF,
    list them; JSON and CSV are the schedule alone), oldest first."""
    if media_type not in (HTML, PDF):
        return []
    return checkups.checkups_of(session, plan_id)


def superseded_by(session: Session, plan_id: str) -> int | None:
    """The revision of the newest plan that revises ``plan_id``, or ``None`` while none does
    (looked up on every read: plans are never updated)."""
    newer = PlanRepository(session).newest_revision_of(plan_id)
    return None if newer is None else newer.revision


def plan_printing(session: Session, plan_id: str, media_type: str, part: Part) -> Printing:
    """How ``media_type`` prints plan ``plan_id``: the printed formats (HTML and PDF) name the
    newest revision that supersedes it (:func:`superseded_by`); every format prints ``part``."""
    if media_type not in (HTML, PDF):
        return Printing(None, part)
    return Printing(superseded_by(session, plan_id), part)


def prescription_response(
    plan: Plan,
    checkups: Sequence[CheckupOut],
    media_type: str,
    printing: Printing,
    cache: RenderedCache,
) -> Response:
    """``plan``'s prescription as ``media_type`` (one of :data:`FORMATS`' values), with
    ``checkups``, printed as ``printing`` says: patient data, so no shared cache may keep it
    and no browser may sniff it. A PDF is rendered once into ``cache`` (a stored plan never
    changes; its key holds the check-ups shown, the banner and the part).

    ``plan`` is one the caller may read (the route has authorised and audited the read)."""
    if media_type == PDF:
        key = rendered_key(PDF, plan.id, checkups, (str(printing.superseded_by), printing.part))
        pdf = cache.get_or_render(key, lambda: _pdf_bytes(plan, checkups, printing))
        response = _pdf_response(plan.id, printing, pdf)
    else:
        response = _RENDERERS[media_type](plan, checkups, printing)
    response.headers["X-Content-Type-Options"] = "nosniff"
    response.headers["Cache-Control"] = "private, no-store"
    return response
