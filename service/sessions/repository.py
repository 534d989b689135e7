"""The SQL of web sign-in sessions (table ``web_sessions``, joined to ``api_keys``).

A session is stored by the SHA-256 of its token, never the token. Each method runs its own
transaction: the writes through :func:`service.db.engine.write_transaction`.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Final, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.db.engine import read_transaction, write_transaction
from service.db.models import ApiKeyRow, WebSessionRow

__all__ = ["SessionRepository"]

_SESSIONS: Final = cast(sa.Table, WebSessionRow.__table__)
_KEYS: Final = cast(sa.Table, ApiKeyRow.__table__)
#: The lookup of every page request, built once.
_FIND: Final = (
    sa.select(
        _SESSIONS.c.expires_at,
        _KEYS.c.id,
        _KEYS.c.name,
        _KEYS.c.role,
        _KEYS.c.owner_id,
    )
    .join(_KEYS, _KEYS.c.id == _SESSIONS.c.api_key_id)
    .where(
        _SESSIONS.c.token_sha256 == sa.bindparam("token_sha256"),
        _SESSIONS.c.ended_at.is_(None),
        _SESSIONS.c.expires_at > sa.bindparam("now"),
        _KEYS.c.revoked_at.is_(None),
    )
)


class SessionRepository:
    """The web sessions, in one (database) session."""

    def __init__(self, session: Session) -> None:
        self._session = session

    def add(
        self, token_sha256: str, *, api_key_id: str, now: datetime, expires_at: datetime
    ) -> None:
        """Store a new session of key ``api_key_id``, valid until ``expires_at``; the sessions
        expired by ``now`` are deleted in the same transaction."""
        with write_transaction(self._session):
            self._session.execute(sa.delete(_SESSIONS).where(_SESSIONS.c.expires_at <= now))
            self._session.execute(
                sa.insert(_SESSIONS).values(
                    token_sha256=token_sha256,
                    api_key_id=api_key_id,
                    created_at=now,
                    expires_at=expires_at,
                    ended_at=None,
                )
            )

    def find_valid(self, token_sha256: str, *, now: datetime) -> Any | None:
        """The row (``expires_at`` and the key's ``id``, ``name``, ``role``, ``owner_id``) of
        the session of that token hash that has not ended, not expired by ``now``, and whose
        key is not revoked; ``None`` if there is none."""
        with read_transaction(self._session):
            return self._session.execute(_FIND, {"token_sha256": token_sha256, "now": now}).first()

    def end(self, token_sha256: str, *, now: datetime) -> bool:
        """End the open session of that token hash at ``now``; whether there was one."""
        with write_transaction(self._session):
            done = self._session.execute(
                sa.update(_SESSIONS)
                .where(_SESSIONS.c.token_sha256 == token_sha256, _SESSIONS.c.ended_at.is_(None))
                .values(ended_at=now)
            )
        return bool(done.rowcount)  # type: ignore[attr-defined]
