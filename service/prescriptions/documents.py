"""A plan's prescription as a response: JSON, CSV, printable A4 HTML or PDF, rendered from
the stored (already authorised) plan and the check-ups recorded on it; computes nothing
clinical."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from typing import Final

from fastapi import Response
from sqlalchemy.orm import Session

from service.plans.checkup_repository import CheckupRepository
from service.render import csv as csv_render
from service.render import html as html_render
from service.render import pdf as pdf_render
from service.schemas import Plan
from service.schemas.checkup import CheckupOut
from service.schemas.schedule import PlanSchedule

__all__ = ["CSV", "FORMATS", "HTML", "JSON", "PDF", "plan_checkups", "prescription_response"]

JSON: Final = "application/json"
CSV: Final = "text/csv"
HTML: Final = "text/html"
PDF: Final = "application/pdf"

#: The media type of each format's name.
FORMATS: Final = {"json": JSON, "csv": CSV, "html": HTML, "pdf": PDF}


def _filename(plan_id: str, suffix: str) -> str:
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", plan_id)
    return f"plan-{safe}-{suffix}"


def _json(plan: Plan, checkups: Sequence[CheckupOut]) -> Response:
    return Response(PlanSchedule.from_plan(plan).model_dump_json(), media_type=JSON)


def _csv(plan: Plan, checkups: Sequence[CheckupOut]) -> Response:
    name = _filename(plan.id, "schedule.csv")
    return Response(
        csv_render.render_csv(plan),
        media_type=csv_render.MEDIA_TYPE,
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )


def _html(plan: Plan, checkups: Sequence[CheckupOut]) -> Response:
    return Response(
        html_render.render_html(plan, checkups),
        media_type=html_render.MEDIA_TYPE,
        headers={"Content-Security-Policy": html_render.CONTENT_SECURITY_POLICY},
    )


def _pdf(plan: Plan, checkups: Sequence[CheckupOut]) -> Response:
    name = _filename(plan.id, "prescription.pdf")
    return Response(
        pdf_render.render_pdf(plan, checkups),
        media_type=pdf_render.MEDIA_TYPE,
        headers={"Content-Disposition": f'inline; filename="{name}"'},
    )


_RENDERERS: Final[dict[str, Callable[[Plan, Sequence[CheckupOut]], Response]]] = {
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
    return CheckupRepository(session).of_plan(plan_id)


def prescription_response(plan: Plan, checkups: Sequence[CheckupOut], media_type: str) -> Response:
    """``plan``'s prescription as ``media_type`` (one of :data:`FORMATS`' values), with
    ``checkups``: patient data, so no shared cache may keep it and no browser may sniff it.

    ``plan`` is one the caller may read (the route has authorised and audited the read)."""
    response = _RENDERERS[media_type](plan, checkups)
    response.headers["X-Content-Type-Options"] = "nosniff"
    response.headers["Cache-Control"] = "private, no-store"
    return response
