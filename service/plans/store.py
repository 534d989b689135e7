"""Storing a computed plan: one transaction for the plan, its Idempotency-Key and its audit entry.

Used by ``POST /v1/plans`` and ``POST /v1/plans/{id}/revisions``:

1. with an ``Idempotency-Key``, claim it (:func:`service.plans.idempotency.begin`), or answer
   the plan it made already (a replay, recorded as ``plan.replay``);
2. compute the plan's content (outside any transaction: it is the slow part) and stamp it into
   a :class:`~service.schemas.Plan` (its id, time, lineage and software version);
3. in one write transaction: insert the plan, mark the key done, append the audit entry
   (``plan.create`` or ``plan.revise``, with the SHA-256 of the stored document).

A failure between 1 and 3 releases the claim, so the key may be retried. The store takes plain
values (the audit origin, the request path and body), never the HTTP request.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime

from sqlalchemy.orm import Session

from service import __version__
from service.audit import service as audit
from service.auth.canonical import sha256_hex
from service.db.engine import write_transaction
from service.plans import idempotency
from service.plans.repository import PlanRepository, PlanSummaryRow
from service.schemas import Plan, PlanContent

__all__ = ["Stored", "plan_columns", "plan_text", "set_parts", "stamped", "store"]


@dataclass(frozen=True, slots=True)
class Stored:
    """The plan answered: its id and stored JSON text, and whether it was stored earlier."""

    plan_id: str
    text: str
    replayed: bool


def store(
    session: Session,
    origin: audit.Origin,
    *,
    action: str,
    request_path: str,
    raw_body: bytes,
    idempotency_key: str | None,
    parent: Plan | None,
    compute: Callable[[], PlanContent],
) -> Stored:
    """Compute (``compute()`` gives the plan's content) and store a plan, idempotently.

    ``origin`` names the caller (its key id creates the plan and owns the Idempotency-Key);
    ``request_path`` and ``raw_body`` are the request an Idempotency-Key is bound to;
    ``parent`` is the plan a revision continues.
    """
    claim: idempotency.Claim | None = None
    if idempotency_key is not None:
        outcome = _begin(session, origin, idempotency_key, request_path, raw_body)
        if isinstance(outcome, Stored):
            return outcome
        claim = outcome
    try:
        plan = stamped(compute(), parent)
        text = plan_text(plan)
        with write_transaction(session):
            PlanRepository(session).insert(
                plan_columns(plan),
                plan_json=text,
                request_json=_request_text(raw_body),
                created_by=origin.api_key_id,
            )
            if claim is not None:
                idempotency.complete(session, claim, plan.id)
            audit.append(
                session,
                origin,
                action=action,
                status=201,
                plan_id=plan.id,
                document_sha256=sha256_hex(text),
            )
    except idempotency.ClaimLost:
        # another request took the key over (ours outlived the timeout): answer what it made
        assert idempotency_key is not None
        outcome = _begin(session, origin, idempotency_key, request_path, raw_body)
        if isinstance(outcome, Stored):
            return outcome
        idempotency.release(session, outcome)  # the other request failed meanwhile
        raise idempotency.in_flight_problem() from None
    except BaseException:
        if claim is not None:
            idempotency.release(session, claim)
        raise
    return Stored(plan.id, text, replayed=False)


def set_parts(content: PlanContent) -> dict[str, object]:
    """The parts of ``content`` a plan document holds: every part the planning set, and none
    it never set (``paper_mounting`` of a plan without frame offsets), so that the document
    holds no null it was never given."""
    return {
        name: value
        for name, value in dict(content).items()
        if value is not None or name in content.model_fields_set
    }


def stamped(content: PlanContent, parent: Plan | None) -> Plan:
    """The plan of ``content``: a new id, this moment, its lineage (``parent``'s id and next
    revision, or none and revision 1) and this software's version.

    The content's parts are taken as they are (not validated again): which fields of the
    echoed request were given is kept, so the stored document echoes exactly those; an
    optional part the planning never set (``paper_mounting`` of a plan without frame
    offsets) stays out of it rather than stored as null."""
    return Plan.model_validate(
        {
            **set_parts(content),
            "id": str(uuid.uuid4()),
            "created_at": datetime.now(UTC),
            "parent_id": None if parent is None else parent.id,
            "revision": 1 if parent is None else parent.revision + 1,
            "software_version": __version__,
        }
    )


def plan_columns(plan: Plan) -> PlanSummaryRow:
    """The fields of a plan that are columns of its row too (listed, searched, authorised by)."""
    return PlanSummaryRow(
        plan.id,
        plan.created_at,
        plan.patient_ref,
        plan.parent_id,
        plan.revision,
        plan.software_version,
    )


def plan_text(plan: Plan) -> str:
    """The JSON text a plan is stored and served as, serialised by pydantic (which refuses
    NaN and infinity, and is several times faster than ``json.dumps``)."""
    # exclude_unset: the echoed request holds the fields the client gave, not nulls for the rest
    return plan.model_dump_json(exclude_unset=True)


def _begin(
    session: Session, origin: audit.Origin, key: str, request_path: str, raw_body: bytes
) -> idempotency.Claim | Stored:
    outcome = idempotency.begin(
        session,
        api_key_id=origin.api_key_id or "",
        key=key,
        request_path=request_path,
        body=raw_body,
    )
    if isinstance(outcome, idempotency.Claim):
        return outcome
    text = PlanRepository(session).get_json(outcome.plan_id)
    if text is None:  # cannot be: the key's row references the plan (a foreign key)
        raise RuntimeError("the plan of a completed Idempotency-Key is missing")
    audit.record(
        session,
        origin,
        action="plan.replay",
        status=201,
        plan_id=outcome.plan_id,
        document_sha256=sha256_hex(text),
    )
    return Stored(outcome.plan_id, text, replayed=True)


def _request_text(raw_body: bytes) -> str:
    """The body as text; JSON sent as UTF-16/32 (which FastAPI accepts) is stored re-encoded."""
    try:
        return raw_body.decode("utf-8")
    except UnicodeDecodeError:
        return json.dumps(json.loads(raw_body), ensure_ascii=False)
