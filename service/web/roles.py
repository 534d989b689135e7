"""Who may open which page: the API's role sets (:mod:`service.roles`), page by page.

A page that shows what an API route serves admits the roles of that route: a plan page those
of ``GET /v1/plans/{id}`` (an integration key, only its owner's plans), the patient search
those of the listing, the prescription those of the schedule, the audit-log page the auditor,
the keys page the admin. The one thing the pages add is planning in a form: the clinician
plans there (``PLAN_IN_PAGES``) as a hospital system does through the API.
"""

from __future__ import annotations

from typing import Final

from service.roles import (
    CREATE_PLANS,
    LIST_PLANS,
    MANAGE_KEYS,
    READ_AUDIT,
    READ_PLANS,
    READ_SCHEDULES,
    RECORD_CHECKUPS,
    ROLES,
    Role,
)

__all__ = [
    "AUDIT_PAGE",
    "CHECKUP_IN_PAGES",
    "KEYS_PAGE",
    "PLAN_IN_PAGES",
    "PLAN_PAGES",
    "PRESCRIPTION_PAGES",
    "SEARCH_PAGE",
    "SIGNED_IN",
    "may",
]

#: Any signed-in key (the home page, sign-out).
SIGNED_IN: Final[tuple[Role, ...]] = ROLES
#: A plan's page and the comparison of two plans (as ``GET /v1/plans/{id}``).
PLAN_PAGES: Final = READ_PLANS
#: Find a patient: the timeline of their plans (as ``GET /v1/plans?patient_ref=``).
SEARCH_PAGE: Final = LIST_PLANS
#: The printable prescription, HTML and PDF (as ``GET /v1/plans/{id}/schedule``).
PRESCRIPTION_PAGES: Final = READ_SCHEDULES
#: The planning forms: preview, create a plan, create a revision. The API's creators, and
#: the clinician, who plans in the pages.
PLAN_IN_PAGES: Final[tuple[Role, ...]] = (*CREATE_PLANS, "clinician")
#: Record a check-up (as ``POST /v1/plans/{id}/checkups``); its page is a plan page.
CHECKUP_IN_PAGES: Final = RECORD_CHECKUPS
#: The audit log (as ``GET /v1/audit``).
AUDIT_PAGE: Final = READ_AUDIT
#: API keys: list, create, rotate, revoke (as ``/v1/keys``).
KEYS_PAGE: Final = MANAGE_KEYS


def may(role: Role | None, roles: tuple[Role, ...]) -> bool:
    """Whether a caller of ``role`` may use what ``roles`` admit (``None``, with
    GSFIXATOR_AUTH=off, may use everything)."""
    return role is None or role in roles
