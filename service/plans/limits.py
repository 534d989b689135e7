"""What the schema allows but this service's settings refuse: too many steps, too late a start,
too many plans a minute from one key."""

from __future__ import annotations

import datetime as dt

from gsfixator_core.errors import InvalidInputError
from service.auth.limits import WindowCounter
from service.problems import StepLimitError
from service.schemas import Plan, PlanRequest
from service.settings import Settings
from service.trust.credentials import too_many_problem

__all__ = ["DateRangeError", "StepLimitError", "check_limits", "spend_plan_budget"]


class DateRangeError(InvalidInputError):
    """A schedule that could run past the last representable date (9999-12-31)."""

    code = "date_out_of_range"


def check_limits(request: PlanRequest, settings: Settings, parent: Plan | None = None) -> None:
    """Refuse what the schema allows but this service's settings do not.

    Steps are at most ``GSFIXATOR_MAX_STEPS``; so are days (each day has at least one
    adjustment; the core refuses a rate limit that needs more). The first day (``start_date``,
    or for a revision the day after its ``parent``'s last) must leave room for that many days
    before the end of the calendar, where date arithmetic would overflow.
    """
    steps = request.correction.steps
    if steps is not None and steps > settings.max_steps:
        raise StepLimitError(
            f"{steps} steps asked, this service gives at most {settings.max_steps}",
            field="correction.steps",
            values={"steps": steps, "max_steps": settings.max_steps},
        )
    first = request.correction.start_date
    if first is None and parent is not None:
        end = parent.schedule.end_date
        first = (
            None
            if end is None
            else dt.date.fromordinal(min(end.toordinal() + 1, dt.date.max.toordinal()))
        )
    latest = dt.date.max - dt.timedelta(days=settings.max_steps)
    if first is not None and first > latest:
        raise DateRangeError(
            f"a schedule starting on {first.isoformat()} could run past 9999-12-31; the "
            f"latest first day is {latest.isoformat()} (up to {settings.max_steps} days)",
            field="correction.start_date",
            values={"max_days": settings.max_steps},
        )


def spend_plan_budget(budget: WindowCounter, key_id: str | None) -> None:
    """Count a plan (or revision, or preview) asked with API key ``key_id``: 429 past
    ``GSFIXATOR_PLANS_PER_MINUTE``, before any of the work (planning is the costly request of
    this service). ``None`` (GSFIXATOR_AUTH=off, development) counts nothing."""
    if key_id is not None and not budget.add(key_id):
        raise too_many_problem(
            f"This API key asked for more than {budget.limit} plans this minute.",
            budget.retry_after_s(),
        )
