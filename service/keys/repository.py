"""The SQL of API keys (table ``api_keys``): a key looked up by id, listed, added, revoked.

Reads run in a short transaction of their own; :meth:`KeyRepository.insert` and
:meth:`KeyRepository.revoke` join the caller's write transaction, the one that also appends
the audit entry (:func:`service.db.engine.write_transaction`). A key is never deleted.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Final, NamedTuple, cast

import sqlalchemy as sa
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from service.auth.principal import KeyRecord
from service.db.engine import read_transaction
from service.db.models import ApiKeyRow
from service.roles import Role

__all__ = ["KeyRepository", "StoredKey", "find_key"]

_KEYS: Final = cast(sa.Table, ApiKeyRow.__table__)


def _columns() -> tuple[Any, ...]:
    # the table's columns, not the ORM class's: a Core select skips the ORM's per-execution
    # compile state (80 us of the 230 us a key lookup took)
    c = _KEYS.c
    return (c.id, c.name, c.role, c.created_at, c.revoked_at, c.owner_id)


#: The lookup of every authenticated request, built once (SQLAlchemy's compiled cache then
#: finds it by identity).
_KEY_BY_ID: Final = sa.select(*_columns(), _KEYS.c.hash).where(_KEYS.c.id == sa.bindparam("key_id"))
_OWNER_BY_ID: Final = sa.select(_KEYS.c.owner_id).where(_KEYS.c.id == sa.bindparam("key_id"))


class StoredKey(NamedTuple):
    """A stored key and the hex SHA-256 of its text (never shown)."""

    record: KeyRecord
    hash: str


def _record(row: Any) -> KeyRecord:
    owner = row.owner_id if row.owner_id is not None else row.id
    return KeyRecord(row.id, row.name, cast(Role, row.role), row.created_at, row.revoked_at, owner)


def find_key(connection: Connection, key_id: str) -> StoredKey | None:
    """The key ``key_id`` and its hash, or ``None`` if there is none, read on ``connection``
    in the transaction it is in (:func:`service.db.engine.read_connection`'s, for the key
    check of every request)."""
    row = connection.execute(_KEY_BY_ID, {"key_id": key_id}).first()
    return None if row is None else StoredKey(_record(row), row.hash)


class KeyRepository:
    """The API keys, in one session."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def find(self, key_id: str) -> StoredKey | None:
        """The key ``key_id`` and its hash, or ``None`` if there is none."""
        with read_transaction(self._session):
            return find_key(self._session.connection(), key_id)

    def owner_of(self, key_id: str) -> str | None:
        """The owner of key ``key_id`` (itself unless made by rotation); ``None`` if unknown."""
        with read_transaction(self._session):
            row = self._session.execute(_OWNER_BY_ID, {"key_id": key_id}).first()
        if row is None:
            return None
        return str(row.owner_id) if row.owner_id is not None else key_id

    def all(self) -> list[KeyRecord]:
        """Every key, oldest first."""
        with read_transaction(self._session):
            rows = self._session.execute(
                sa.select(*_columns()).order_by(ApiKeyRow.created_at, ApiKeyRow.id)
            ).all()
        return [_record(row) for row in rows]

    def insert(self, record: KeyRecord, *, key_hash: str, owner_id: str | None) -> None:
        """Add a key to the session's current (write) transaction; ``owner_id`` is stored as
        given (``None``: the key owns itself).

        Raises
        ------
        sqlalchemy.exc.IntegrityError
            If a key with ``record.id`` exists already.
        """
        self._session.execute(
            sa.insert(ApiKeyRow).values(
                id=record.id,
                name=record.name,
                role=record.role,
                hash=key_hash,
                created_at=record.created_at,
                revoked_at=None,
                owner_id=owner_id,
            )
        )

    def get_in_transaction(self, key_id: str) -> KeyRecord | None:
        """The key ``key_id`` read inside the session's current (write) transaction, or
        ``None``: what a revocation decides on, under the write lock."""
        row = self._session.execute(sa.select(*_columns()).where(ApiKeyRow.id == key_id)).first()
        return None if row is None else _record(row)

    def revoke(self, key_id: str, *, revoked_at: datetime) -> None:
        """Set the key's ``revoked_at``, in the session's current (write) transaction (a
        trigger refuses to change it once set)."""
        self._session.execute(
            sa.update(ApiKeyRow).where(ApiKeyRow.id == key_id).values(revoked_at=revoked_at)
        )
