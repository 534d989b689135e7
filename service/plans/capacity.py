"""How much planning one service process takes on at once.

A plan is CPU-bound work; a process offered more plans than it can compute would queue them
without bound, and every caller would wait longer and longer until its client gave up
without an answer. Instead each process admits at most ``GSFIXATOR_MAX_PLANS_IN_FLIGHT``
planning requests (being computed or waiting for the process's thread); the next is answered
at once with 503 ``overloaded`` and ``Retry-After``, before its key is checked or its body
validated, and nothing of it is computed or stored. Cheap requests (``/livez``, ``/readyz``,
reads of stored plans) are not counted and keep being answered.
"""

from __future__ import annotations

from collections.abc import AsyncIterator

from fastapi import Request

from service.problems import HTTPProblem

__all__ = ["RETRY_AFTER_S", "PlanningSlots", "overloaded_problem", "planning_slot"]

#: The delay a refused caller is asked to wait before retrying, s (the Retry-After header):
#: about the time a process needs to finish the plans it holds.
RETRY_AFTER_S = 1


class PlanningSlots:
    """The planning requests a process has admitted and not yet answered, and its limit.

    Taken and given back on the event loop's thread only (by :func:`planning_slot`), so the
    count needs no lock.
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


async def planning_slot(request: Request) -> AsyncIterator[None]:
    """Hold one of the process's planning slots while the request is served, or refuse it
    with 503 ``overloaded`` at once (a route dependency, resolved before the others).

    ``async``: it runs on the event loop, never waiting for the worker thread that the plans
    in flight occupy.
    """
    slots: PlanningSlots = request.app.state.planning_slots
    if not slots.take():
        raise overloaded_problem(slots.limit)
    try:
        yield
    finally:
        slots.give_back()
