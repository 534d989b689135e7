"""The roles of API keys, and the roles each kind of operation admits: written once, here.

``integration`` (a hospital system) creates plans and revisions, and reads, lists by patient,
reads the schedules and check-ups of, and records check-ups of the plans of its owner's keys;
``clinician`` does the same for every plan but create them through the API (it plans in the
pages); both use the stateless kinematics. ``auditor`` reads the audit log; ``admin`` manages
keys.

A leaf: it imports nothing of the service, so the storage models, the schemas and the trust
package may all name the roles without importing each other.
"""

from __future__ import annotations

from typing import Final, Literal, get_args

__all__ = [
    "CREATE_PLANS",
    "LIST_PLANS",
    "MANAGE_KEYS",
    "READ_AUDIT",
    "READ_PLANS",
    "READ_SCHEDULES",
    "RECORD_CHECKUPS",
    "ROLES",
    "USE_KINEMATICS",
    "Role",
]

Role = Literal["integration", "clinician", "auditor", "admin"]
#: Every role, in the order ``gsfixator keys create --role`` offers them.
ROLES: Final[tuple[Role, ...]] = get_args(Role)

#: Create plans and revisions (``POST /v1/plans``, ``POST /v1/plans/{id}/revisions``).
CREATE_PLANS: Final[tuple[Role, ...]] = ("integration",)
#: Read one plan (``GET /v1/plans/{id}``; an integration key, only its owner's).
READ_PLANS: Final[tuple[Role, ...]] = ("integration", "clinician")
#: Record a check-up of a plan (``POST /v1/plans/{id}/checkups``; an integration key, of its
#: owner's plans only). Reading check-ups follows ``READ_PLANS``.
RECORD_CHECKUPS: Final[tuple[Role, ...]] = ("integration", "clinician")
#: List a patient's plans (``GET /v1/plans``; an integration key, only its owner's).
LIST_PLANS: Final[tuple[Role, ...]] = ("integration", "clinician")
#: Read a plan's prescription (``GET /v1/plans/{id}/schedule``; an integration key, only its
#: owner's plans').
READ_SCHEDULES: Final[tuple[Role, ...]] = ("integration", "clinician")
#: Forward and inverse kinematics (``/v1/kinematics/*``; nothing is stored).
USE_KINEMATICS: Final[tuple[Role, ...]] = ("integration", "clinician")
#: Read the audit log (``GET /v1/audit``).
READ_AUDIT: Final[tuple[Role, ...]] = ("auditor",)
#: Create, list, rotate and revoke API keys (``/v1/keys``).
MANAGE_KEYS: Final[tuple[Role, ...]] = ("admin",)
