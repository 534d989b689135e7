"""The plan repository: insert-only storage of plan documents (their JSON text) and columns.

Every method runs its own short transaction, so a session is never left holding a read
snapshot between calls, except :meth:`PlanRepository.insert`, which joins the caller's write
transaction (the store's, which also appends the audit entry, and begins it with ``BEGIN
IMMEDIATE`` on SQLite: :func:`service.db.engine.write_transaction`).
"""

from __future__ import annotations

import hashlib
from datetime import datetime
from typing import Final, NamedTuple, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.engine import read_transaction
from service.db.models import ApiKeyRow, PlanRow

__all__ = [
    "PlanKey",
    "PlanRecord",
    "PlanRepository",
    "PlanSummaryRow",
    "SummaryPage",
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


class PlanRepository:
    """Plans of one session. Insert-only: there is no update and no delete."""

    def __init__(self, session: Session) -> None:
        self._session = session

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
        with read_transaction(self._session):
            return self._session.scalar(sa.select(PlanRow.plan_json).where(PlanRow.id == plan_id))

    def get_record(self, plan_id: str) -> PlanRecord | None:
        """The listing columns, creator and JSON text of a plan, or ``None`` if there is none."""
        with read_transaction(self._session):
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
        with read_transaction(self._session):
            row = self._session.execute(query).first()
        return None if row is None else PlanSummaryRow._make(row)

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
        with read_transaction(self._session):
            rows = [PlanSummaryRow._make(row) for row in self._session.execute(query)]
        if len(rows) <= limit:
            return rows, None
        page = rows[:limit]
        return page, PlanKey(page[-1].created_at, page[-1].id)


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
