"""The audit log: an append-only chain of who asked what, each entry hashing the one before.

An entry records its time, the API key id, the action (``plan.create``, ``plan.read``,
``schedule.read``, ``key.revoke``, ...), the HTTP status answered, the plan concerned, the
SHA-256 of the canonical request, the SHA-256 of the plan document stored or served, and the
software version; ``hash`` is the SHA-256 of the entry in canonical JSON (sorted keys, no
spaces), ``prev_hash`` included, so changing, removing or inserting an entry anywhere breaks
every hash after it. ``audit_chain_head`` names the newest entry, so cutting entries off the end
shows too.

Appends are serialised, so the chain never forks: each one reads the head with ``SELECT ...
FOR UPDATE`` (PostgreSQL: the row lock makes concurrent appenders, in any process, take turns
until the holder commits) inside a ``BEGIN IMMEDIATE`` transaction (SQLite: the database write
lock does the same). A database trigger also refuses an entry that does not extend the head.

Entries take plain values (an :class:`Origin`: key id, request id, canonical request hash),
never the HTTP request; their SQL is :mod:`service.audit.repository`. Record with
:func:`record` (its own transaction) or :func:`append` (inside the caller's write transaction,
e.g. in the one that stores a plan)::

    audit.record(session, origin, action="schedule.read", plan_id=plan_id)
"""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any, Final

from sqlalchemy.orm import Session

from service import __version__
from service.audit.repository import AuditRepository
from service.auth.canonical import canonical_json, sha256_hex
from service.auth.principal import Origin
from service.db.engine import SQLITE_BEGIN_OPTION, write_transaction

__all__ = [
    "CREATE_ACTIONS",
    "COLUMNS",
    "GENESIS",
    "HASHED_FIELDS",
    "OPTIONAL_HASHED_FIELDS",
    "Origin",
    "append",
    "entry_hash",
    "last_seq",
    "page",
    "record",
]

#: ``prev_hash`` of the first entry, and ``last_hash`` of an empty chain.
GENESIS: Final = "0" * 64
#: Actions whose 201 stores a plan; the entry's ``document_sha256`` is the stored document's.
CREATE_ACTIONS: Final = frozenset({"plan.create", "plan.revise"})
#: The columns an entry's hash covers (all but ``hash`` itself).
HASHED_FIELDS: Final = (
    "seq",
    "created_at",
    "request_id",
    "api_key_id",
    "action",
    "status",
    "plan_id",
    "subject_key_id",
    "request_sha256",
    "document_sha256",
    "software_version",
    "prev_hash",
)
#: Columns an entry's hash covers only when they are set (added by revision 0006: every entry
#: appended before has them unset and hashes as it did).
OPTIONAL_HASHED_FIELDS: Final = ("refusals", "client_request_id")
#: Every column of an entry, ``hash`` last.
COLUMNS: Final = (*HASHED_FIELDS, *OPTIONAL_HASHED_FIELDS, "hash")


def entry_hash(fields: Mapping[str, Any]) -> str:
    """The ``hash`` of an entry whose :data:`HASHED_FIELDS` are ``fields``."""
    created_at = fields["created_at"]
    if not isinstance(created_at, datetime):
        raise TypeError("created_at must be a datetime")
    values = {name: fields[name] for name in HASHED_FIELDS}
    values.update(
        (name, fields[name]) for name in OPTIONAL_HASHED_FIELDS if fields.get(name) is not None
    )
    values["created_at"] = created_at.astimezone(UTC).isoformat(timespec="microseconds")
    return sha256_hex(canonical_json(values))


def _require_write_transaction(session: Session) -> None:
    connection = session.connection()
    if connection.dialect.name != "sqlite":
        return
    begin = connection.get_execution_options().get(SQLITE_BEGIN_OPTION)
    if begin not in ("IMMEDIATE", "EXCLUSIVE"):
        raise RuntimeError(
            "audit.append needs a write transaction (service.db.engine.write_transaction) "
            "first): a deferred one may fail to upgrade its lock"
        )


def append(
    session: Session,
    origin: Origin,
    *,
    action: str,
    status: int | None,
    plan_id: str | None = None,
    subject_key_id: str | None = None,
    document_sha256: str | None = None,
    refusals: int | None = None,
) -> int:
    """Append an entry inside the session's current write transaction; returns its ``seq``.

    The head row stays locked until that transaction ends, so call this last, just before
    the commit.
    """
    _require_write_transaction(session)
    repository = AuditRepository(session)
    head = repository.head()
    fields: dict[str, Any] = {
        "seq": head.last_seq + 1,
        "created_at": datetime.now(UTC),
        "request_id": origin.request_id,
        "api_key_id": origin.api_key_id,
        "action": action,
        "status": status,
        "plan_id": plan_id,
        "subject_key_id": subject_key_id,
        "request_sha256": origin.request_sha256,
        "document_sha256": document_sha256,
        "software_version": __version__,
        "prev_hash": head.last_hash,
        "refusals": refusals,
        "client_request_id": origin.client_request_id,
    }
    digest = entry_hash(fields)
    repository.insert({**fields, "hash": digest})
    repository.move_head(fields["seq"], digest)
    return int(fields["seq"])


def record(
    session: Session,
    origin: Origin,
    *,
    action: str,
    status: int | None = 200,
    plan_id: str | None = None,
    subject_key_id: str | None = None,
    document_sha256: str | None = None,
    refusals: int | None = None,
) -> int:
    """Append an entry in a transaction of its own (committed on return); returns its ``seq``.

    Call it before sending what was read, so nothing is served unrecorded.
    """
    with write_transaction(session):
        return append(
            session,
            origin,
            action=action,
            status=status,
            plan_id=plan_id,
            subject_key_id=subject_key_id,
            document_sha256=document_sha256,
            refusals=refusals,
        )


def page(session: Session, *, after: int, limit: int) -> tuple[list[dict[str, Any]], int | None]:
    """Entries with ``seq > after``, oldest first, at most ``limit``; and the ``after`` of the
    next page (``None`` on the last)."""
    rows = AuditRepository(session).page(COLUMNS, after=after, limit=limit + 1)
    entries = rows[:limit]
    return entries, (entries[-1]["seq"] if len(rows) > limit else None)


def last_seq(session: Session) -> int:
    """The ``seq`` of the newest entry, 0 while the log is empty (the pages' newest page ends
    there)."""
    return AuditRepository(session).last_seq()
