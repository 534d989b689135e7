"""Made-up plan documents stored through the repository's own insert, for tests of the storage
layer that need rows without the planner (the service stores a computed
:class:`~service.schemas.Plan` through :func:`service.plans.store.store`)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from datetime import datetime
from typing import Any

from sqlalchemy.orm import Session

from service.db.engine import WRITE
from service.plans.repository import PlanRepository, PlanSummaryRow


def document_text(document: Mapping[str, Any]) -> str:
    """Compact JSON text of a made-up document, key order kept (NaN refused, as no stored plan
    may carry one)."""
    return json.dumps(document, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


def insert_document(
    session: Session, document: Mapping[str, Any], *, created_by: str | None = None
) -> str:
    """Insert ``document`` in a write transaction of its own, as the store inserts a plan, and
    return its JSON text. It must hold ``id``, ``created_at`` (ISO 8601 with offset),
    ``patient_ref``, ``parent_id``, ``revision``, ``software_version`` and ``request``."""
    text = document_text(document)
    columns = PlanSummaryRow(
        id=str(document["id"]),
        created_at=datetime.fromisoformat(str(document["created_at"])),
        patient_ref=str(document["patient_ref"]),
        parent_id=document["parent_id"],
        revision=int(document["revision"]),
        software_version=str(document["software_version"]),
    )
    with session.begin():
        session.connection(execution_options=WRITE)
        PlanRepository(session).insert(
            columns,
            plan_json=text,
            request_json=document_text(document["request"]),
            created_by=created_by,
        )
    return text


def stored_document(session: Session, plan_id: str) -> dict[str, Any] | None:
    """The stored JSON text of a plan parsed as plain JSON, or ``None`` if there is none."""
    text = PlanRepository(session).get_json(plan_id)
    return None if text is None else dict(json.loads(text))


def plan_count(session: Session, patient_ref: str) -> int:
    """How many plans the patient has, counted from the repository's listing."""
    rows, _ = PlanRepository(session).list(patient_ref, limit=10_000)
    return len(rows)
