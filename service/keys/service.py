"""API keys: their text, their hash, and the rules of their life (create, find, list, rotate,
revoke); their SQL is :mod:`service.keys.repository`.

A key reads ``gsfx_<id>_<secret>``: ``id`` is 12 hex digits, not secret (logs and the audit
log name a key by it), ``secret`` is ``secrets.token_urlsafe(32)`` (256 random bits). Only the
SHA-256 of the whole text is stored: with 256 random bits a fast hash is enough (there is no
password to guess), and the comparison is constant-time. Keys are never deleted; revoking one
sets ``revoked_at`` once (a trigger refuses anything else).

Rotation: :func:`rotate` makes a successor of a key that is not revoked, with its role and
name and its *owner* (a key created on its own owns itself). An integration key reads the
plans created by any key of its owner, so replacing a key (rotate, deploy the new one, revoke
the old one) keeps the hospital system's access to the plans it made; it never reaches the
plans of another owner.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from datetime import UTC, datetime
from typing import Final, NamedTuple

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.audit import service as audit
from service.auth.principal import KeyRecord
from service.db.engine import Database, read_connection, write_transaction
from service.keys.repository import KeyRepository, StoredKey, find_key
from service.roles import ROLES, Role
from service.schemas.base import PRINTABLE_LINE_PATTERN

__all__ = [
    "MAX_NAME_LENGTH",
    "PREFIX",
    "KeyRecord",
    "NewKey",
    "RevokedKeyError",
    "authenticate",
    "authenticate_in",
    "check_name",
    "create",
    "key_hash",
    "key_id_of",
    "list_keys",
    "owner_of",
    "revoke",
    "rotate",
]

PREFIX: Final = "gsfx"
_KEY_TEXT: Final = re.compile(r"^gsfx_([0-9a-f]{12})_([A-Za-z0-9_-]{43})$")
#: Compared against when the key names no stored key, so both cases take the same time.
_DUMMY_HASH: Final = hashlib.sha256(b"no such key").hexdigest()
#: Longest key name.
MAX_NAME_LENGTH: Final = 128


class NewKey(NamedTuple):
    """A key just created: its record and its text (shown once, stored nowhere)."""

    record: KeyRecord
    text: str


def key_hash(text: str) -> str:
    """Hex SHA-256 of a key's text."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def key_id_of(text: str) -> str | None:
    """The id a key text names, or ``None`` if it is not shaped like a key."""
    match = _KEY_TEXT.match(text)
    return match.group(1) if match else None


def check_name(name: str) -> str:
    """``name`` if it is 1-128 printable characters, else ``ValueError``."""
    stripped = name.strip()
    if len(stripped) > MAX_NAME_LENGTH or not re.fullmatch(PRINTABLE_LINE_PATTERN, stripped):
        raise ValueError("a key name is 1-128 printable characters")
    return stripped


def authenticate(session: Session, text: str) -> tuple[KeyRecord | None, bool]:
    """``(record, secret_matches)`` of a presented key: the record it names (``None`` if
    none), and whether its text hashes to the stored hash (constant-time comparison)."""
    key_id = key_id_of(text)
    return _checked(KeyRepository(session).find(key_id) if key_id is not None else None, text)


def authenticate_in(database: Database, text: str) -> tuple[KeyRecord | None, bool]:
    """:func:`authenticate` read from the database on a connection of its own, without a
    session: the check of every request's key (looked up each time, so a revocation holds
    from the next request on), at half the cost of a session's."""
    key_id = key_id_of(text)
    if key_id is None:
        return _checked(None, text)
    with read_connection(database.engine) as connection:
        found = find_key(connection, key_id)
    return _checked(found, text)


def _checked(found: StoredKey | None, text: str) -> tuple[KeyRecord | None, bool]:
    """``(record, secret_matches)`` of the key ``found`` for ``text`` (``None``: it names no
    stored key, and is compared against a dummy hash, so both cases take the same time)."""
    stored = found.hash if found is not None else _DUMMY_HASH
    matches = hmac.compare_digest(stored, key_hash(text))
    return (None if found is None else found.record), (found is not None and matches)


def create(
    session: Session,
    *,
    role: Role,
    name: str,
    origin: audit.Origin,
    status: int | None = None,
    owner_id: str | None = None,
    action: str = "key.create",
) -> NewKey:
    """Create a key (and its audit entry, ``action``, in the same transaction).

    ``status`` is the HTTP status recorded (``None`` from the command line); ``owner_id`` is
    the owner of a key made by :func:`rotate` (``None``: the key owns itself)."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {', '.join(ROLES)}")
    name = check_name(name)
    for _ in range(5):
        key_id = secrets.token_hex(6)
        text = f"{PREFIX}_{key_id}_{secrets.token_urlsafe(32)}"
        owner = owner_id if owner_id is not None else key_id
        record = KeyRecord(key_id, name, role, datetime.now(UTC), None, owner)
        try:
            with write_transaction(session):
                KeyRepository(session).insert(record, key_hash=key_hash(text), owner_id=owner_id)
                audit.append(session, origin, action=action, status=status, subject_key_id=key_id)
        except IntegrityError:  # the id exists already (48 random bits): draw another
            continue
        return NewKey(record, text)
    raise RuntimeError("could not draw an unused key id")


class RevokedKeyError(ValueError):
    """A revoked key was asked for a successor: a revoked key is one that may be in the
    wrong hands, and its successor would read every plan of its owner."""


def rotate(
    session: Session,
    key_id: str,
    *,
    origin: audit.Origin,
    status: int | None = None,
    even_if_revoked: bool = False,
) -> NewKey | None:
    """A successor of key ``key_id``: same role, name and owner (``key.rotate`` in the audit
    log, naming the new key); ``None`` if there is no such key.

    The old key stays valid until it is revoked, so a system can switch without a gap. A
    revoked key raises :class:`RevokedKeyError` (rotate first, then revoke), unless
    ``even_if_revoked`` (``gsfixator keys rotate --even-if-revoked``, on the server itself:
    an owner's access to its plans restored after an emergency revocation)."""
    found = KeyRepository(session).find(key_id)
    if found is None:
        return None
    old = found.record
    if old.revoked_at is not None and not even_if_revoked:
        raise RevokedKeyError(f"key {key_id} is revoked")
    return create(
        session,
        role=old.role,
        name=old.name,
        origin=origin,
        status=status,
        owner_id=old.owner_id,
        action="key.rotate",
    )


def owner_of(session: Session, key_id: str) -> str | None:
    """The owner of key ``key_id`` (itself unless made by rotation); ``None`` if unknown."""
    return KeyRepository(session).owner_of(key_id)


def list_keys(session: Session) -> list[KeyRecord]:
    """Every key, oldest first."""
    return KeyRepository(session).all()


def revoke(
    session: Session, key_id: str, *, origin: audit.Origin, status: int | None = None
) -> KeyRecord | None:
    """Revoke a key (with its ``key.revoke`` audit entry); ``None`` if there is no such key.

    Revoking a revoked key changes nothing and records nothing. ``status`` is the HTTP
    status recorded (``None`` from the command line)."""
    with write_transaction(session):
        repository = KeyRepository(session)
        record = repository.get_in_transaction(key_id)
        if record is None:
            return None
        if record.revoked_at is not None:
            return record
        revoked_at = datetime.now(UTC)
        repository.revoke(key_id, revoked_at=revoked_at)
        audit.append(session, origin, action="key.revoke", status=status, subject_key_id=key_id)
    return record._replace(revoked_at=revoked_at)
