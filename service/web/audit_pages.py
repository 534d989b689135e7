"""The audit log, a page at a time, newest page first (``audit.read``)."""

from __future__ import annotations

from typing import Annotated, Final

from fastapi import APIRouter, Depends, Request, Response

from service.audit import service as audit
from service.deps import SessionDep
from service.web.access import Caller, page
from service.web.pages import PREFIX, render
from service.web.roles import AUDIT_PAGE

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

AuditReader = Annotated[Caller, Depends(page(*AUDIT_PAGE, action="audit.read"))]
#: Audit entries per page.
AUDIT_PAGE_SIZE: Final = 50


@router.get("/audit", name="web_audit")
def audit_page(
    request: Request, caller: AuditReader, session: SessionDep, after: str | None = None
) -> Response:
    """The audit log, a page at a time (the newest page first)."""
    last = audit.last_seq(session)
    start = max(0, last - AUDIT_PAGE_SIZE)
    if after is not None and after.isascii() and after.isdigit() and len(after) <= 18:
        start = min(int(after), last)
    entries, _ = audit.page(session, after=start, limit=AUDIT_PAGE_SIZE)
    context = {
        "entries": list(reversed(entries)),
        "earlier": max(0, start - AUDIT_PAGE_SIZE) if start > 0 else None,
        "later": start + AUDIT_PAGE_SIZE if start + AUDIT_PAGE_SIZE < last else None,
        "last": last,
    }
    return render(request, "audit.html.j2", caller, context)
