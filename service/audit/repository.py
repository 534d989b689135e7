"""The SQL of the audit log: the chain's head (``audit_chain_head``, locked while an entry is
appended), its entries (``audit_log``), and one page of them.

:meth:`AuditRepository.head`, :meth:`~AuditRepository.insert` and
:meth:`~AuditRepository.move_head` join the caller's write transaction
(:func:`service.db.engine.write_transaction`); :meth:`~AuditRepository.page` runs its own.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, Final, NamedTuple, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.engine import read_transaction
from service.db.models import AuditHeadRow, AuditRow

__all__ = ["AuditRepository", "Head"]

# The statements of an append, built once: SQLAlchemy then finds each compiled form in its
# cache by identity instead of building and keying a new statement per entry.
_HEAD_TABLE: Final = cast(sa.Table, AuditHeadRow.__table__)
_HEAD: Final = (  # on the table's columns: a Core select skips the ORM's compile state
    sa.select(_HEAD_TABLE.c.last_seq, _HEAD_TABLE.c.last_hash)
    .where(_HEAD_TABLE.c.id == 1)
    .with_for_update()
)
_INSERT_ENTRY: Final = sa.insert(cast(sa.Table, AuditRow.__table__))
_MOVE_HEAD: Final = (
    sa.update(_HEAD_TABLE)
    .where(_HEAD_TABLE.c.id == 1)
    .values(last_seq=sa.bindparam("new_seq"), last_hash=sa.bindparam("new_hash"))
)


class Head(NamedTuple):
    """The newest entry of the chain: its ``seq`` and ``hash`` (0 and the genesis hash for an
    empty chain)."""

    last_seq: int
    last_hash: str


class AuditRepository:
    """The audit log, in one session. Entries are only ever appended."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def head(self) -> Head:
        """The chain's head, read ``FOR UPDATE`` (PostgreSQL: locked until the transaction
        ends, so concurrent appenders take turns)."""
        row = self._session.execute(_HEAD).one()
        return Head(int(row.last_seq), str(row.last_hash))

    def insert(self, entry: Mapping[str, Any]) -> None:
        """Add an entry (every column, ``hash`` included) to the current transaction."""
        self._session.execute(_INSERT_ENTRY, dict(entry))

    def move_head(self, seq: int, digest: str) -> None:
        """Make entry ``seq`` (hash ``digest``) the chain's head."""
        self._session.execute(_MOVE_HEAD, {"new_seq": seq, "new_hash": digest})

    def last_seq(self) -> int:
        """The ``seq`` of the newest entry (0 for an empty chain), read without a lock."""
        with read_transaction(self._session):
            head = self._session.execute(
                sa.select(_HEAD_TABLE.c.last_seq).where(_HEAD_TABLE.c.id == 1)
            ).scalar_one_or_none()
        return int(head or 0)

    def page(self, columns: Iterable[str], *, after: int, limit: int) -> list[dict[str, Any]]:
        """At most ``limit`` entries with ``seq > after``, oldest first, each its ``columns``."""
        selected = [getattr(AuditRow, name) for name in columns]
        with read_transaction(self._session):
            rows = self._session.execute(
                sa.select(*selected).where(AuditRow.seq > after).order_by(AuditRow.seq).limit(limit)
            ).all()
        return [dict(row._mapping) for row in rows]
