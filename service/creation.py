"""Storing a computed plan: one transaction for the plan, its Idempotency-Key and its audit entry.

Used by ``POST /v1/plans`` and ``POST /v1/plans/{id}/revisions``:

1. with an ``Idempotency-Key``, claim it (:func:`service.idempotency.begin`), or answer the
   plan it made already (a replay, recorded as ``plan.replay``);
2. compute the plan (outside any transaction: it is the slow part);
3. in one write transaction: insert the plan, mark the key done, append the audit entry
   (``plan.create`` or ``plan.revise``, with the SHA-256 of the stored document).

A failure between 1 and 3 releases the claim, so the key may be retried.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from fastapi import Request
from sqlalchemy.orm import Session

from service import __version__, audit, idempotency
from service.auth import Principal
from service.db.engine import WRITE
from service.db.repository import PlanRecord, PlanRepository
from service.schemas import Plan


@dataclass(frozen=True, slots=True)
class Stored:
    """The plan answered: its id and stored JSON text, and whether it was stored earlier."""

    plan_id: str
    text: str
    replayed: bool


def store(
    request: Request,
    principal: Principal,
    session: Session,
    *,
    action: str,
    raw_body: bytes,
    idempotency_key: str | None,
    parent: PlanRecord | None,
    compute: Callable[[], dict[str, Any]],
) -> Stored:
    """Compute (``compute()`` gives the plan's content) and store a plan, idempotently."""
    claim: idempotency.Claim | None = None
    if idempotency_key is not None:
        outcome = _begin(request, principal, session, idempotency_key, raw_body)
        if isinstance(outcome, Stored):
            return outcome
        claim = outcome
    try:
        document, document_text = _document(compute(), parent)
        repository = PlanRepository(session)
        with session.begin():
            session.connection(execution_options=WRITE)
            text = repository.insert(
                document,
                request_json=_request_text(raw_body),
                created_by=principal.key_id,
                plan_json=document_text,
            )
            if claim is not None:
                idempotency.complete(session, claim, str(document["id"]))
            audit.append(
                session,
                audit.Origin.of_request(request, principal),
                action=action,
                status=201,
                plan_id=str(document["id"]),
                document_sha256=audit.sha256_hex(text),
            )
    except idempotency.ClaimLost:
        # another request took the key over (ours outlived the timeout): answer what it made
        assert idempotency_key is not None
        outcome = _begin(request, principal, session, idempotency_key, raw_body)
        if isinstance(outcome, Stored):
            return outcome
        idempotency.release(session, outcome)  # the other request failed meanwhile
        raise idempotency.in_flight_problem() from None
    except BaseException:
        if claim is not None:
            idempotency.release(session, claim)
        raise
    return Stored(str(document["id"]), text, replayed=False)


def _begin(
    request: Request, principal: Principal, session: Session, key: str, raw_body: bytes
) -> idempotency.Claim | Stored:
    outcome = idempotency.begin(
        session,
        api_key_id=principal.key_id or "",
        key=key,
        request_path=request.url.path,
        body=raw_body,
    )
    if isinstance(outcome, idempotency.Claim):
        return outcome
    text = PlanRepository(session).get_json(outcome.plan_id)
    if text is None:  # cannot be: the key's row references the plan (a foreign key)
        raise RuntimeError("the plan of a completed Idempotency-Key is missing")
    audit.record(
        session,
        principal,
        action="plan.replay",
        request=request,
        status=201,
        plan_id=outcome.plan_id,
        document_sha256=audit.sha256_hex(text),
    )
    return Stored(outcome.plan_id, text, replayed=True)


def _document(content: dict[str, Any], parent: PlanRecord | None) -> tuple[dict[str, Any], str]:
    """The plan's stored columns (as :meth:`PlanRepository.insert` reads them from a
    document) and the document's JSON text, validated against ``Plan`` (which refuses NaN and
    infinity) and serialised by pydantic (several times faster than ``json.dumps``)."""
    plan = Plan.model_validate(
        {
            **content,
            "id": str(uuid.uuid4()),
            "created_at": datetime.now(UTC),
            "parent_id": None if parent is None else parent.summary.id,
            "revision": 1 if parent is None else parent.summary.revision + 1,
            "software_version": __version__,
        }
    )
    columns = {
        "id": plan.id,
        "created_at": plan.created_at.isoformat(),
        "patient_ref": plan.patient_ref,
        "parent_id": plan.parent_id,
        "revision": plan.revision,
        "software_version": plan.software_version,
    }
    # exclude_unset: the echoed request holds the fields the client gave, not nulls for the rest
    return columns, plan.model_dump_json(exclude_unset=True)


def _request_text(raw_body: bytes) -> str:
    """The body as text; JSON sent as UTF-16/32 (which FastAPI accepts) is stored re-encoded."""
    try:
        return raw_body.decode("utf-8")
    except UnicodeDecodeError:
        return json.dumps(json.loads(raw_body), ensure_ascii=False)
