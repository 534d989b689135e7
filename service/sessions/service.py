"""Sessions of the pages: a sign-in with an API key, kept server-side by the hash of its token.

Signing in (:func:`begin`) draws a token (256 random bits) for the session cookie and stores
only its SHA-256, with the key and the expiry (``GSFIXATOR_SESSION_HOURS`` from now). Every
request looks the session up with its key (:func:`find`): a session is valid while it has not
ended, not expired, and its key is not revoked, so revoking a key ends its sessions at their
next request. Signing out (:func:`end`) ends it for good; a database trigger (migration 0004)
refuses to revive or prolong one. Their SQL is :mod:`service.sessions.repository`.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Final, cast

from sqlalchemy.orm import Session

from service.auth.principal import KeyRecord, Principal
from service.roles import Role
from service.sessions.repository import SessionRepository

__all__ = ["COOKIE", "MAX_TOKEN_LENGTH", "SignedIn", "begin", "end", "find", "token_sha256"]

#: The session cookie.
COOKIE: Final = "gsfx_session"
#: Longest cookie value looked up (a token is 43 characters).
MAX_TOKEN_LENGTH: Final = 128


@dataclass(frozen=True, slots=True)
class SignedIn:
    """A valid session: who it is, and until when."""

    principal: Principal
    expires_at: datetime


def token_sha256(token: str) -> str:
    """Hex SHA-256 of a session token, as stored."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def begin(session: Session, key: KeyRecord, *, hours: int) -> tuple[str, datetime]:
    """Start a session for ``key`` (valid, not revoked): its token (for the cookie, stored
    nowhere) and its expiry. Sessions that expired are deleted in the same transaction."""
    token = secrets.token_urlsafe(32)
    now = datetime.now(UTC)
    expires_at = now + timedelta(hours=hours)
    SessionRepository(session).add(
        token_sha256(token), api_key_id=key.id, now=now, expires_at=expires_at
    )
    return token, expires_at


def find(session: Session, token: str) -> SignedIn | None:
    """The valid session of a cookie's token, or ``None`` (unknown, ended, expired, or its
    key revoked)."""
    if not token or len(token) > MAX_TOKEN_LENGTH:
        return None
    row = SessionRepository(session).find_valid(token_sha256(token), now=datetime.now(UTC))
    if row is None:
        return None
    owner = row.owner_id if row.owner_id is not None else row.id
    principal = Principal(key_id=row.id, name=row.name, role=cast(Role, row.role), owner_id=owner)
    return SignedIn(principal, row.expires_at)


def end(session: Session, token: str) -> bool:
    """End the session of ``token`` (sign-out); whether there was one to end."""
    if not token or len(token) > MAX_TOKEN_LENGTH:
        return False
    return SessionRepository(session).end(token_sha256(token), now=datetime.now(UTC))
