"""How much planning one service process takes on at once.

A plan is CPU-bound work; a process offered more plans than it can compute would queue them
without bound, and every caller would wait longer and longer until its client gave up
without an answer. Instead each process admits at most ``GSFIXATOR_MAX_PLANS_IN_FLIGHT``
planning requests (being computed or waiting for the process's thread); the next is answered
at once with 503 ``overloaded`` and ``Retry-After`` by :class:`PlanningSlotMiddleware`, before
anything else of it is done: its key is not checked, its body not read, nothing of it is
computed or stored, so a refusal costs the process next to nothing. The routes that plan
declare :func:`planning_slot`. Cheap requests (``/livez``, ``/readyz``, reads of stored plans)
are not counted and keep being answered.
"""

from __future__ import annotations

from typing import Any

from fastapi.routing import APIRoute
from starlette.types import ASGIApp, Receive, Scope, Send

from service.problems import HTTPProblem, send_problem
from service.route_index import RouteIndex

__all__ = [
    "RETRY_AFTER_S",
    "PlanningSlotMiddleware",
    "PlanningSlots",
    "overloaded_problem",
    "planning_slot",
]

#: The delay a refused caller is asked to wait before retrying, s (the Retry-After header):
#: about the time a process needs to finish the plans it holds.
RETRY_AFTER_S = 1


class PlanningSlots:
    """The planning requests a process has admitted and not yet answered, and its limit.

    Taken and given back on the event loop's thread only (by :class:`PlanningSlotMiddleware`),
    so the count needs no lock.
    """

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.in_flight = 0

    def take(self) -> bool:
        """Admit one more planning request; false when ``limit`` are in flight already."""
        if self.in_flight >= self.limit:
            return False
        self.in_flight += 1
        return True

    def give_back(self) -> None:
        """One admitted request has been answered."""
        self.in_flight -= 1


def overloaded_problem(limit: int) -> HTTPProblem:
    """The 503 answered when ``limit`` plans are in flight in this process."""
    return HTTPProblem(
        503,
        "overloaded",
        f"The service is computing as many plans as it takes on at once ({limit} in this "
        "process); this request was not computed and nothing was stored. Send it again "
        f"after {RETRY_AFTER_S} s (the Retry-After header).",
        title="Service overloaded",
        values={"plans_in_flight_limit": float(limit), "retry_after_s": float(RETRY_AFTER_S)},
        headers={"Retry-After": str(RETRY_AFTER_S)},
    )


async def planning_slot() -> None:
    """Marks a route as one that plans (a route dependency): :class:`PlanningSlotMiddleware`
    holds one of the process's planning slots while each of its requests is served, or
    refuses the request first."""


def _plans(route: Any) -> bool:
    """Whether an API route declares :func:`planning_slot`."""
    declared = getattr(route, "original_route", route)
    if not isinstance(declared, APIRoute):
        return False
    return any(d.call is planning_slot for d in declared.dependant.dependencies)


class PlanningSlotMiddleware:
    """Admit a request to a planning route into one of the process's :class:`PlanningSlots`
    for as long as it is served, or answer 503 ``overloaded`` at once (pure ASGI, outside the
    key check: see the module docstring). The count is taken and given back on the event
    loop only."""

    def __init__(self, app: ASGIApp, *, slots: PlanningSlots) -> None:
        self.app = app
        self.slots = slots
        self._index: RouteIndex[bool] = RouteIndex(_plans, False)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not self._index.of(scope):
            await self.app(scope, receive, send)
            return
        if not self.slots.take():
            refusal = overloaded_problem(self.slots.limit)
            await send_problem(scope, send, refusal.body, refusal.headers)
            return
        try:
            await self.app(scope, receive, send)
        finally:
            self.slots.give_back()
