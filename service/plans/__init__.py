"""Plans: their routes (plans, revisions), planning rules, storage and idempotency, and
their check-ups (:mod:`service.plans.checkups`).

A plan travels one way: the request is planned (:mod:`service.plans.service`, a
:class:`~service.schemas.PlanContent` built from the core's result), stamped and stored
(:mod:`service.plans.store`), then read back as a :class:`~service.schemas.Plan` by every
reader: a revision's start, the limits, and each rendering of the schedule.
"""
