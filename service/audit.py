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

Routes record with :func:`record` (its own transaction) or :func:`append` (inside the caller's
write transaction, e.g. in the one that stores a plan)::

    audit.record(session, principal, action="schedule.read", plan_id=plan_id, request=request)
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, Final, cast

import sqlalchemy as sa
from fastapi import Request
from sqlalchemy.orm import Session

from service import __version__
from service.db.engine import SQLITE_BEGIN_OPTION, WRITE
from service.db.models import AuditHeadRow, AuditRow, PlanRow
from service.db.repository import summary_query

if TYPE_CHECKING:
    from service.auth import Principal

logger = logging.getLogger("service.audit")

#: ``prev_hash`` of the first entry, and ``last_hash`` of an empty chain.
GENESIS: Final = "0" * 64
#: Actions whose 201 stores a plan; the entry's ``document_sha256`` is the stored document's.
CREATE_ACTIONS: Final = frozenset({"plan.create", "plan.revise"})
#: Refusals recorded for every action; 409 and 422 are recorded for plan creation only.
_REFUSALS_ALWAYS: Final = frozenset({401, 403})
_REFUSALS_OF_CREATION: Final = frozenset({409, 422})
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


# --- canonical forms --------------------------------------------------------------------------


def canonical_json(value: Any) -> bytes:
    """``value`` as canonical JSON: sorted keys, no spaces, UTF-8, no NaN."""
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def sha256_hex(data: bytes | str) -> str:
    """Hex SHA-256 of ``data`` (text is hashed as UTF-8)."""
    return hashlib.sha256(data.encode("utf-8") if isinstance(data, str) else data).hexdigest()


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def _body_value(body: bytes) -> Any:
    if not body:
        return None
    try:
        return json.loads(body, parse_constant=_refuse_constant)
    except (ValueError, RecursionError):
        return _unparsed(body)


def _unparsed(body: bytes) -> dict[str, str]:
    return {"unparsed_body_sha256": sha256_hex(body)}


def canonical_request(method: str, path: str, query: Iterable[tuple[str, str]], body: bytes) -> str:
    """Hex SHA-256 of the canonical JSON of ``{"method", "path", "query", "body"}``.

    ``query`` becomes sorted ``[name, value]`` pairs; ``body`` its parsed JSON (``null`` when
    empty; ``{"unparsed_body_sha256": ...}`` when it is not JSON, or JSON that cannot be
    written back canonically, e.g. nested too deep). The same request, whatever its key order
    or spacing, has the same hash.
    """
    envelope = {
        "method": method.upper(),
        "path": path,
        "query": sorted([name, value] for name, value in query),
        "body": _body_value(body),
    }
    try:
        return sha256_hex(canonical_json(envelope))
    except (ValueError, RecursionError):
        return sha256_hex(canonical_json({**envelope, "body": _unparsed(body)}))


def entry_hash(fields: Mapping[str, Any]) -> str:
    """The ``hash`` of an entry whose :data:`HASHED_FIELDS` are ``fields``."""
    created_at = fields["created_at"]
    if not isinstance(created_at, datetime):
        raise TypeError("created_at must be a datetime")
    values = {name: fields[name] for name in HASHED_FIELDS}
    values["created_at"] = created_at.astimezone(UTC).isoformat(timespec="microseconds")
    return sha256_hex(canonical_json(values))


# --- appending --------------------------------------------------------------------------------


@dataclass(slots=True)
class AuditContext:
    """What the authentication dependency learnt of a request, kept in ``request.state.audit``
    so that whatever answers it (a route, or a problem handler) can record it."""

    action: str
    request_sha256: str
    key_id: str | None = None
    plan_id: str | None = None


@dataclass(frozen=True, slots=True)
class Origin:
    """Who asked, and what: the parts of an entry that come from the request."""

    api_key_id: str | None
    request_id: str | None
    request_sha256: str

    @classmethod
    def of_request(cls, request: Request, principal: Principal | None = None) -> Origin:
        """The origin of an HTTP request (its canonical hash as the auth dependency took it)."""
        context: AuditContext | None = getattr(request.state, "audit", None)
        if context is not None:
            digest = context.request_sha256
        else:
            digest = canonical_request(
                request.method, request.url.path, request.query_params.multi_items(), b""
            )
        key_id = principal.key_id if principal is not None else None
        if key_id is None and context is not None:
            key_id = context.key_id
        return cls(key_id, getattr(request.state, "request_id", None), digest)

    @classmethod
    def of_command(cls, command: Mapping[str, Any]) -> Origin:
        """The origin of a command line action (``command`` is its canonical form)."""
        return cls(None, None, sha256_hex(canonical_json(dict(command))))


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


def _require_write_transaction(session: Session) -> None:
    connection = session.connection()
    if connection.dialect.name != "sqlite":
        return
    begin = connection.get_execution_options().get(SQLITE_BEGIN_OPTION)
    if begin not in ("IMMEDIATE", "EXCLUSIVE"):
        raise RuntimeError(
            "audit.append needs a write transaction (session.connection(execution_options=WRITE) "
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
) -> int:
    """Append an entry inside the session's current write transaction; returns its ``seq``.

    The head row stays locked until that transaction ends, so call this last, just before
    the commit.
    """
    _require_write_transaction(session)
    head = session.execute(_HEAD).one()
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
    }
    digest = entry_hash(fields)
    session.execute(_INSERT_ENTRY, {**fields, "hash": digest})
    session.execute(_MOVE_HEAD, {"new_seq": fields["seq"], "new_hash": digest})
    return int(fields["seq"])


def record(
    session: Session,
    principal: Principal | None,
    *,
    action: str,
    request: Request | None = None,
    status: int | None = 200,
    plan_id: str | None = None,
    subject_key_id: str | None = None,
    document_sha256: str | None = None,
) -> int:
    """Append an entry for ``request`` in a transaction of its own (committed on return).

    Call it before sending what was read, so nothing is served unrecorded.
    """
    if request is not None:
        origin = Origin.of_request(request, principal)
    else:
        origin = Origin(principal.key_id if principal else None, None, sha256_hex(b""))
    with session.begin():
        session.connection(execution_options=WRITE)
        return append(
            session,
            origin,
            action=action,
            status=status,
            plan_id=plan_id,
            subject_key_id=subject_key_id,
            document_sha256=document_sha256,
        )


def observe_problem(request: Request, status: int) -> None:
    """Record a refused request (for :func:`service.problems.install`): every 401 and 403, and
    the 409 and 422 of plan creation. A failure to record is logged, never answered 500: the
    request is refused either way."""
    context: AuditContext | None = getattr(request.state, "audit", None)
    if context is None:
        return
    if status not in _REFUSALS_ALWAYS and not (
        status in _REFUSALS_OF_CREATION and context.action in CREATE_ACTIONS
    ):
        return
    try:
        with request.app.state.database.sessions() as session:
            record(
                session,
                None,
                action=context.action,
                request=request,
                status=status,
                plan_id=context.plan_id,
            )
    except Exception:
        logger.error("the audit entry of a refused request could not be appended", exc_info=True)


# --- reading ----------------------------------------------------------------------------------


def page(session: Session, *, after: int, limit: int) -> tuple[list[dict[str, Any]], int | None]:
    """Entries with ``seq > after``, oldest first, at most ``limit``; and the ``after`` of the
    next page (``None`` on the last)."""
    columns = [getattr(AuditRow, name) for name in (*HASHED_FIELDS, "hash")]
    with session.begin():
        rows = session.execute(
            sa.select(*columns).where(AuditRow.seq > after).order_by(AuditRow.seq).limit(limit + 1)
        ).all()
    entries = [dict(row._mapping) for row in rows[:limit]]
    return entries, (entries[-1]["seq"] if len(rows) > limit else None)


@dataclass(frozen=True, slots=True)
class Verification:
    """The outcome of :func:`verify`: ``problem`` is ``None`` when everything matches."""

    entries: int
    plans: int
    problem: str | None = None
    seq: int | None = None


def verify(session: Session, *, batch_size: int = 1000) -> Verification:
    """Walk the chain and the plans; the first mismatch found is reported.

    Checks, in order: every entry's ``seq`` follows the one before (no gap), its
    ``prev_hash`` is that entry's hash, its hash matches its content; the head names the
    newest entry; every entry that hashed a plan document agrees with the plan's creation
    entry; every stored plan has a creation entry whose document hash matches its text, its
    columns (id, patient, parent, revision, time, version) say what that document says, it
    is owned by the key its creation entry names, and its stored request is the request the
    document echoes and hashes to its own ``request_sha256``; every created plan is still
    there.
    """
    columns = [getattr(AuditRow, name) for name in (*HASHED_FIELDS, "hash")]
    expected_seq, prev_hash = 1, GENESIS
    created: dict[str, _Creation] = {}
    with session.begin():
        result = session.execute(
            sa.select(*columns).order_by(AuditRow.seq).execution_options(yield_per=batch_size)
        )
        for row in result:
            fields = dict(row._mapping)
            seq = int(fields["seq"])
            if seq != expected_seq:
                return Verification(
                    expected_seq - 1, 0, f"entry {expected_seq} is missing (next is {seq})", seq
                )
            if fields["prev_hash"] != prev_hash:
                return Verification(
                    seq - 1, 0, "its prev_hash is not the hash of the entry before", seq
                )
            if entry_hash(fields) != fields["hash"]:
                return Verification(seq - 1, 0, "its hash does not match its content", seq)
            problem = _check_document(fields, created)
            if problem is not None:
                return Verification(seq - 1, 0, problem, seq)
            expected_seq, prev_hash = seq + 1, str(fields["hash"])
        entries = expected_seq - 1
        head = session.execute(
            sa.select(AuditHeadRow.last_seq, AuditHeadRow.last_hash).where(AuditHeadRow.id == 1)
        ).one_or_none()
        if head is None or (head.last_seq, head.last_hash) != (entries, prev_hash):
            named = "no head" if head is None else f"the head names entry {head.last_seq}"
            return Verification(
                entries, 0, f"{named} but the newest entry is {entries}: entries were removed"
            )
        plans = session.execute(
            summary_query()
            .add_columns(
                PlanRow.created_by, PlanRow.plan_json, PlanRow.request_json, PlanRow.request_sha256
            )
            .order_by(PlanRow.created_at, PlanRow.id)
            .execution_options(yield_per=batch_size)
        )
        count = 0
        for plan in plans:
            count += 1
            problem, seq_of_plan = _check_plan(plan, created)
            if problem is not None:
                return Verification(entries, count - 1, problem, seq_of_plan)
    if created:
        first = min(created.values(), key=lambda creation: creation.seq)
        missing = next(plan_id for plan_id, c in created.items() if c is first)
        return Verification(entries, count, f"plan {missing} it created is missing", first.seq)
    return Verification(entries, count)


@dataclass(frozen=True, slots=True)
class _Creation:
    """What a plan's creation entry says of it."""

    seq: int
    document_sha256: str
    api_key_id: str | None


def _check_document(fields: Mapping[str, Any], created: dict[str, _Creation]) -> str | None:
    plan_id, digest = fields["plan_id"], fields["document_sha256"]
    if plan_id is None or digest is None:
        return None
    if fields["action"] in CREATE_ACTIONS and fields["status"] == 201:
        if plan_id in created:
            return f"plan {plan_id} was created by entry {created[plan_id].seq} already"
        created[plan_id] = _Creation(int(fields["seq"]), str(digest), fields["api_key_id"])
    elif plan_id in created and created[plan_id].document_sha256 != digest:
        return f"the document it served differs from the one plan {plan_id} was created with"
    return None


#: Plan columns that repeat a field of the plan document, compared by :func:`_check_plan`.
_DOCUMENT_COLUMNS: Final = ("id", "patient_ref", "parent_id", "revision", "software_version")


def _check_plan(plan: Any, created: dict[str, _Creation]) -> tuple[str | None, int | None]:
    entry = created.pop(plan.id, None)
    if entry is None:
        return f"plan {plan.id} has no creation entry in the audit log", None
    seq = entry.seq
    if sha256_hex(plan.plan_json) != entry.document_sha256:
        return f"plan {plan.id} differs from the document its creation entry hashed", seq
    # The document is now known to be the one created; the columns the service lists,
    # searches and authorises by must say the same.
    document = json.loads(plan.plan_json, parse_int=float)
    for name in _DOCUMENT_COLUMNS:
        stored = getattr(plan, name)
        if _as_json(stored) != document.get(name):
            return f"plan {plan.id}'s column {name} is not what its document says", seq
    if datetime.fromisoformat(str(document.get("created_at"))) != plan.created_at:
        return f"plan {plan.id}'s column created_at is not what its document says", seq
    if plan.created_by != entry.api_key_id:
        return f"plan {plan.id} is owned by another key than the one that created it", seq
    if sha256_hex(plan.request_json) != plan.request_sha256:
        return f"plan {plan.id}'s stored request does not match its request_sha256", seq
    if json.loads(plan.request_json, parse_int=float) != document.get("request"):
        return f"plan {plan.id}'s stored request is not the request its document echoes", seq
    return None, None


def _as_json(value: Any) -> Any:
    """A column value as the document's JSON has it (integers read as floats, as above)."""
    return float(value) if isinstance(value, int) and not isinstance(value, bool) else value
