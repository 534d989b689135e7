"""Insert-only storage of check-ups (their request and report as JSON text)."""

from __future__ import annotations

from typing import Final, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.engine import read_transaction
from service.db.models import CheckupRow
from service.schemas.checkup import CheckupOut

__all__ = ["CheckupRepository"]

_INSERT: Final = sa.insert(cast(sa.Table, CheckupRow.__table__))


class CheckupRepository:
    """The check-ups of plans, in one session."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def insert(self, checkup: CheckupOut, *, request_json: str, created_by: str | None) -> str:
        """Add a check-up to the session's current (write) transaction; its stored text."""
        text = checkup.model_dump_json()
        self._session.execute(
            _INSERT,
            {
                "id": checkup.id,
                "plan_id": checkup.plan_id,
                "created_at": checkup.created_at,
                "day": checkup.day,
                "request_json": request_json,
                "checkup_json": text,
                "created_by": created_by,
            },
        )
        return text

    def of_plan(self, plan_id: str) -> list[CheckupOut]:
        """The plan's check-ups in the order recorded."""
        with read_transaction(self._session):
            texts = self._session.scalars(
                sa.select(CheckupRow.checkup_json)
                .where(CheckupRow.plan_id == plan_id)
                .order_by(CheckupRow.created_at, CheckupRow.id)
            ).all()
        return [CheckupOut.model_validate_json(t) for t in texts]

    def get(self, checkup_id: str) -> CheckupOut | None:
        """A check-up by id, or ``None``."""
        with read_transaction(self._session):
            text = self._session.scalar(
                sa.select(CheckupRow.checkup_json).where(CheckupRow.id == checkup_id)
            )
        return None if text is None else CheckupOut.model_validate_json(text)

    def request_json(self, checkup_id: str) -> str | None:
        """The check-up as it was posted (JSON text), or ``None``."""
        with read_transaction(self._session):
            return self._session.scalar(
                sa.select(CheckupRow.request_json).where(CheckupRow.id == checkup_id)
            )

    def get_json(self, checkup_id: str) -> str | None:
        """A check-up's stored report (JSON text, as answered when it was recorded), or
        ``None``."""
        with read_transaction(self._session):
            return self._session.scalar(
                sa.select(CheckupRow.checkup_json).where(CheckupRow.id == checkup_id)
            )
