"""``GET /v1/audit``: the audit chain, oldest first, a page at a time (keys of role auditor)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Query

from service.audit import service as audit
from service.audit.schemas import AuditEntry, AuditPage
from service.auth.dependencies import require_roles
from service.auth.principal import Principal
from service.deps import SessionDep, SettingsDep
from service.paging import Limit, not_a_cursor, page_size
from service.problems import problem_responses
from service.roles import READ_AUDIT

__all__ = ["router"]

router = APIRouter(prefix="/v1/audit", tags=["audit"])


@router.get(
    "",
    operation_id="list_audit",
    summary="The audit log, oldest first, one page at a time",
    response_model=AuditPage,
    responses=problem_responses(422, 500, 503),
)
def list_audit(
    _: Annotated[Principal, Depends(require_roles(*READ_AUDIT, action="audit.read"))],
    session: SessionDep,
    settings: SettingsDep,
    limit: Limit = None,
    cursor: Annotated[
        str | None,
        Query(max_length=20, description="next_cursor of the previous page."),
    ] = None,
) -> AuditPage:
    """Entries in chain order (``seq``); follow ``next_cursor`` until it is null. Each carries
    its ``prev_hash`` and ``hash``, so a reader can check the chain for itself."""
    size = page_size(limit, settings)
    after = 0
    if cursor is not None:
        if not cursor.isascii() or not cursor.isdigit() or len(cursor) > 18:
            raise not_a_cursor()
        after = int(cursor)
    entries, next_after = audit.page(session, after=after, limit=size)
    return AuditPage(
        items=[AuditEntry.model_validate(entry) for entry in entries],
        next_cursor=None if next_after is None else str(next_after),
    )
