"""The plan repository: insert-only storage of plan documents (their JSON text) and columns.

Every method runs its own short transaction, so a session is never left holding a read
snapshot between calls, except :meth:`PlanRepository.insert`, which joins the caller's write
transaction (the store's, which also appends the audit entry); :meth:`PlanRepository.add`
begins with ``BEGIN IMMEDIATE`` on SQLite (:func:`service.db.engine.write_transaction`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from datetime import datetime
from typing import Any, Final, NamedTuple, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.engine import write_transaction
from service.db.models import ApiKeyRow, PlanRow

__all__ = [
    "PlanKey",
    "PlanRecord",
    "PlanRepository",
    "PlanSummaryRow",
    "SummaryPage",
    "dump_document",
    "summary_query",
]


class PlanKey(NamedTuple):
    """Position of a plan in a newest-first listing: ``(created_at, id)``, both descending."""

    created_at: datetime
    id: str


class PlanSummaryRow(NamedTuple):
    """The columns of a plan that a listing shows (each repeats a field of its document)."""

    id: str
    created_at: datetime
    patient_ref: str
    parent_id: str | None
    revision: int
    software_version: str


class PlanRecord(NamedTuple):
    """A plan with who created it and its stored JSON text."""

    summary: PlanSummaryRow
    created_by: str | None
    plan_json: str


SummaryPage = tuple[list[PlanSummaryRow], PlanKey | None]

#: A Core insert built once (plans are never loaded as ORM objects, so the unit of work would
#: only add its bookkeeping to every insert).
_INSERT_PLAN: Final = sa.insert(cast(sa.Table, PlanRow.__table__))


def dump_document(document: Mapping[str, Any]) -> str:
    """JSON text of a document (compact, key order kept), as :meth:`PlanRepository.add`
    stores a mapping.

    Raises ``ValueError`` on NaN or infinity: no stored plan may carry one.
    """
    return json.dumps(document, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


def _summary_of(document: Mapping[str, Any]) -> PlanSummaryRow:
    return PlanSummaryRow(
        id=str(document["id"]),
        created_at=datetime.fromisoformat(str(document["created_at"])),
        patient_ref=str(document["patient_ref"]),
        parent_id=document["parent_id"],
        revision=int(document["revision"]),
        software_version=str(document["software_version"]),
    )


class PlanRepository:
    """Plans of one session. Insert-only: there is no update and no delete."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def add(
        self,
        plan_document: Mapping[str, Any],
        *,
        request_json: str | None = None,
        created_by: str | None = None,
    ) -> str:
        """Store a plan document given as a mapping (a transaction of its own) and return the
        JSON text it is stored (and served) as, :func:`dump_document` of it.

        ``plan_document`` must hold ``id``, ``created_at`` (ISO 8601 with offset),
        ``patient_ref``, ``parent_id``, ``revision``, ``software_version`` and ``request``;
        ``request_json`` is by default the document's ``request`` re-encoded.
        """
        plan_text = dump_document(plan_document)
        request_text = (
            request_json if request_json is not None else dump_document(plan_document["request"])
        )
        with write_transaction(self._session):
            self.insert(
                _summary_of(plan_document),
                plan_json=plan_text,
                request_json=request_text,
                created_by=created_by,
            )
        return plan_text

    def insert(
        self,
        columns: PlanSummaryRow,
        *,
        plan_json: str,
        request_json: str,
        created_by: str | None,
    ) -> None:
        """Add a plan to the session's current (write) transaction.

        Parameters
        ----------
        columns : PlanSummaryRow
            The document's fields that are columns too (id, created_at, patient, lineage).
        plan_json : str
            The plan document's JSON text, stored and served byte for byte.
        request_json : str
            The request body as received.
        created_by : str or None
            Id of the API key creating it (``None`` with GSFIXATOR_AUTH=off).

        Raises
        ------
        sqlalchemy.exc.IntegrityError
            If ``id`` exists already or ``parent_id`` names no stored plan.
        """
        self._session.execute(
            _INSERT_PLAN,
            {
                **columns._asdict(),
                "request_json": request_json,
                "plan_json": plan_json,
                "request_sha256": hashlib.sha256(request_json.encode("utf-8")).hexdigest(),
                "created_by": created_by,
            },
        )

    def get_json(self, plan_id: str) -> str | None:
        """The stored JSON text of a plan, or ``None`` if there is none with that id."""
        with self._session.begin():
            return self._session.scalar(sa.select(PlanRow.plan_json).where(PlanRow.id == plan_id))

    def get_record(self, plan_id: str) -> PlanRecord | None:
        """The listing columns, creator and JSON text of a plan, or ``None`` if there is none."""
        with self._session.begin():
            row = self._session.execute(
                summary_query()
                .add_columns(PlanRow.created_by, PlanRow.plan_json)
                .where(PlanRow.id == plan_id)
            ).first()
        if row is None:
            return None
        *summary, created_by, plan_json = row
        return PlanRecord(PlanSummaryRow._make(summary), created_by, plan_json)

    def newest_revision_of(self, plan_id: str) -> PlanSummaryRow | None:
        """The newest plan that revises ``plan_id`` (its highest revision; of two, the later
        created), or ``None`` while no plan revises it. Plans are never updated, so whether a
        plan is superseded is read here, when it is read, never stored in it."""
        query = (
            summary_query()
            .where(PlanRow.parent_id == plan_id)
            .order_by(PlanRow.revision.desc(), PlanRow.created_at.desc(), PlanRow.id.desc())
            .limit(1)
        )
        with self._session.begin():
            row = self._session.execute(query).first()
        return None if row is None else PlanSummaryRow._make(row)

    def get(self, plan_id: str) -> dict[str, Any] | None:
        """The stored plan document parsed as plain JSON, or ``None`` if there is none with
        that id (the service reads a plan as a :class:`service.schemas.Plan` instead)."""
        text = self.get_json(plan_id)
        if text is None:
            return None
        document: dict[str, Any] = json.loads(text)
        return document

    def list(
        self,
        patient_ref: str,
        *,
        limit: int,
        after: PlanKey | None = None,
        owner: str | None = None,
    ) -> SummaryPage:
        """One page of a patient's plans, newest first.

        Parameters
        ----------
        patient_ref : str
            Whose plans.
        limit : int
            Largest number of plans on the page (>= 1).
        after : PlanKey, optional
            The key of the last plan of the previous page (keyset pagination: a page is
            stable however many plans are added meanwhile).
        owner : str, optional
            Only the plans created by the keys of this owner (an API key id: the key itself
            and the keys made from it by rotation); ``None``: every plan of the patient.

        Returns
        -------
        (plans, next_key)
            ``next_key`` is the key to pass as ``after`` for the next page, ``None`` on the
            last page.
        """
        if limit < 1:
            raise ValueError(f"limit must be >= 1, got {limit}")
        query = summary_query().where(PlanRow.patient_ref == patient_ref)
        if owner is not None:
            owned = sa.select(ApiKeyRow.id).where(
                sa.func.coalesce(ApiKeyRow.owner_id, ApiKeyRow.id) == owner
            )
            query = query.where(PlanRow.created_by.in_(owned))
        if after is not None:
            query = query.where(
                sa.or_(
                    PlanRow.created_at < after.created_at,
                    sa.and_(PlanRow.created_at == after.created_at, PlanRow.id < after.id),
                )
            )
        query = query.order_by(PlanRow.created_at.desc(), PlanRow.id.desc()).limit(limit + 1)
        with self._session.begin():
            rows = [PlanSummaryRow._make(row) for row in self._session.execute(query)]
        if len(rows) <= limit:
            return rows, None
        page = rows[:limit]
        return page, PlanKey(page[-1].created_at, page[-1].id)

    def count(self, patient_ref: str | None = None) -> int:
        """Number of stored plans (of one patient, if given)."""
        query = sa.select(sa.func.count()).select_from(PlanRow)
        if patient_ref is not None:
            query = query.where(PlanRow.patient_ref == patient_ref)
        with self._session.begin():
            return int(self._session.scalar(query) or 0)


def summary_query() -> sa.Select[str, datetime, str, str | None, int, str]:
    """The listing columns of plans (:class:`PlanSummaryRow`), a select to refine."""
    return sa.select(
        PlanRow.id,
        PlanRow.created_at,
        PlanRow.patient_ref,
        PlanRow.parent_id,
        PlanRow.revision,
        PlanRow.software_version,
    )
