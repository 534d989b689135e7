"""What a principal may see of the stored plans and check-ups: the one answer that the API
routes (``/v1/plans...``) and the clinician's pages (``/app/...``) both ask.

An integration key sees the plans created by its owner's keys (its own, and those of the keys
it replaced by rotation); a clinician key, and every caller with ``GSFIXATOR_AUTH=off``, sees
every plan. A plan another owner created is, to an integration key, exactly a plan that does
not exist: :func:`plan_for` answers ``None`` for both (the caller answers its own 404), and
records the hidden one in the audit log; :func:`plans_of_patient` leaves it out of listings.
A check-up is seen through its plan (:func:`service.plans.checkups.service.checkup_of`).

Which roles may open a route at all is the route's own declaration (:mod:`service.roles`);
this module answers *which* plans, once a role is admitted.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.principal import Principal
from service.keys import service as keys
from service.plans.repository import PlanKey, PlanRecord, PlanRepository, SummaryPage
from service.schemas.base import is_id

__all__ = ["plan_for", "plan_texts_of_patient", "plans_of_patient"]


def plan_for(
    principal: Principal, session: Session, plan_id: str, *, origin: audit.Origin, action: str
) -> PlanRecord | None:
    """The stored plan ``plan_id`` if it exists and ``principal`` may see it, else ``None``.

    A plan that exists but is hidden from ``principal`` (another owner's, to an integration
    key) is recorded in the audit log under ``action`` with status 404, the answer it gets."""
    if not is_id(plan_id):
        return None
    record = PlanRepository(session).get_record(plan_id)
    if record is None:
        return None
    if not principal.may_read(record.created_by, lambda key_id: keys.owner_of(session, key_id)):
        audit.record(session, origin, action=action, status=404, plan_id=plan_id)
        return None
    return record


def plans_of_patient(
    principal: Principal,
    session: Session,
    patient_ref: str,
    *,
    limit: int,
    after: PlanKey | None = None,
) -> SummaryPage:
    """One page (newest first) of the plans of ``patient_ref`` that ``principal`` may see:
    an integration key's owner's only, every plan for anyone else."""
    owner = principal.owner_id if principal.reads_only_its_owners else None
    if principal.reads_only_its_owners and owner is None:
        return [], None  # an integration key with no owner owns nothing
    return PlanRepository(session).list(patient_ref, limit=limit, after=after, owner=owner)


def plan_texts_of_patient(
    principal: Principal, session: Session, patient_ref: str, *, limit: int
) -> list[str]:
    """The stored documents (JSON text) of the newest ``limit`` plans of ``patient_ref`` that
    ``principal`` may see (:func:`plans_of_patient`), newest first."""
    rows, _ = plans_of_patient(principal, session, patient_ref, limit=limit)
    repository = PlanRepository(session)
    return [text for row in rows if (text := repository.get_json(row.id)) is not None]
