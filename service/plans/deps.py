"""Dependencies of the plan routes: the repository and the planner (tests override it)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends

from service.deps import SessionDep
from service.plans.repository import PlanRepository
from service.plans.service import Planner, plan_content

__all__ = ["PlannerDep", "RepositoryDep", "get_planner", "get_repository"]

# async: neither does any I/O, and a plain def would cost a thread hop per request.


async def get_repository(session: SessionDep) -> PlanRepository:
    """The plan repository over the request's session."""
    return PlanRepository(session)


async def get_planner() -> Planner:
    """What computes a plan's content: :func:`service.plans.service.plan_content` (tests
    override this dependency with a stand-in)."""
    return plan_content


RepositoryDep = Annotated[PlanRepository, Depends(get_repository)]
PlannerDep = Annotated[Planner, Depends(get_planner)]
