"""The plan a caller may see: the ``{plan_id}`` path parameter, and the stored record or the
404 that every plan route answers alike for a plan that does not exist and one the caller may
not read (an integration key reads only its owner's plans)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Path
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.principal import Principal
from service.plans import access
from service.plans.repository import PlanRecord
from service.problems import HTTPProblem
from service.schemas.base import ID_PATTERN, MAX_ID_LENGTH

__all__ = ["PlanId", "not_found", "visible_record"]

#: The ``{plan_id}`` of a plan route.
PlanId = Annotated[
    str, Path(max_length=MAX_ID_LENGTH, pattern=ID_PATTERN, description="The plan's id (UUID4).")
]


def visible_record(
    principal: Principal, origin: audit.Origin, session: Session, plan_id: str, *, action: str
) -> PlanRecord:
    """The plan, if it exists and ``principal`` may see it (:func:`service.plans.access.plan_for`:
    the one answer the API and the pages give); else 404, the same 404 either way (a plan
    hidden from an integration key is recorded in the audit log)."""
    record = access.plan_for(principal, session, plan_id, origin=origin, action=action)
    if record is None:
        raise not_found(plan_id)
    return record


def not_found(plan_id: str) -> HTTPProblem:
    """The 404 problem of a plan that does not exist (or that the caller may not see)."""
    return HTTPProblem(
        404, "plan_not_found", f"There is no plan with id {plan_id!r}.", title="No such plan"
    )
