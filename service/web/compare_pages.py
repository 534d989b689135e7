"""Choosing two plans of a patient to compare: ``/app/compare?first=ID&second=ID``.

The patient page's chooser is a plain GET form; this route sends the browser on to the
comparison page of the two plans chosen (``/app/plans/{first}/compare/{second}``), which
checks that the caller may read both and that they are one patient's.
"""

from __future__ import annotations

from urllib.parse import quote

from fastapi import APIRouter, Request, Response
from fastapi.responses import RedirectResponse

from service.web.access import PageRefusal
from service.web.pages import PREFIX
from service.web.plan_reads import PlanReader

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)


@router.get("/compare", name="web_compare_chosen")
def compare_chosen(
    request: Request, caller: PlanReader, first: str = "", second: str = ""
) -> Response:
    """The comparison of the two plans chosen (a refusal page when one is missing)."""
    if not first or not second or first == second:
        raise PageRefusal(
            422,
            "Choose two plans",
            "Choose two different plans of the patient to compare.",
            record=False,
        )
    return RedirectResponse(
        f"{PREFIX}/plans/{quote(first, safe='')}/compare/{quote(second, safe='')}",
        status_code=303,
    )
