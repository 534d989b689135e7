"""Check-ups of a plan: validated (:mod:`service.schemas.checkup`), read against the
plan (:mod:`service.plans.checkups.service`), stored (:mod:`service.plans.checkups.repository`)
and served at ``/v1/plans/{plan_id}/checkups`` (:mod:`service.plans.checkups.routes`).

A sub-resource of plans: a plan's own routes read its check-ups and revise from one, and a
check-up is read with the plan's rules, so check-ups live inside the plans package (as a
sibling package the two would import each other)."""
