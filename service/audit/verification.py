"""``gsfixator audit verify``: walk the audit chain and the plans; report the first mismatch."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Final, cast

import sqlalchemy as sa
from sqlalchemy.orm import Session

from service.audit.service import COLUMNS, CREATE_ACTIONS, GENESIS, entry_hash
from service.auth.canonical import sha256_hex
from service.db.engine import read_transaction
from service.db.models import AuditHeadRow, AuditRow, CheckupRow, PlanRow

__all__ = ["Verification", "verify"]

#: Every column of the plans table: the verifier checks the stored row against its document.
_PLANS: Final = cast(sa.Table, PlanRow.__table__)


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
    entry (a check-up's entries hash its report, not the plan); every stored plan has a
    creation entry whose document hash matches its text, its columns (id, patient, parent,
    revision, time, version) say what that document says, it
    is owned by the key its creation entry names, and its stored request is the request the
    document echoes and hashes to its own ``request_sha256``; every created plan is still
    there; every stored check-up's report hashes to a ``checkup.create`` entry of its plan,
    and every check-up those entries recorded is still there.
    """
    columns = [getattr(AuditRow, name) for name in COLUMNS]
    expected_seq, prev_hash = 1, GENESIS
    created: dict[str, _Creation] = {}
    checkups: Counter[tuple[str, str]] = Counter()
    with read_transaction(session):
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
            if fields["action"] == "checkup.create" and fields["status"] == 201:
                checkups[(str(fields["plan_id"]), str(fields["document_sha256"]))] += 1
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
            sa.select(_PLANS)
            .order_by(_PLANS.c.created_at, _PLANS.c.id)
            .execution_options(yield_per=batch_size)
        )
        count = 0
        for plan in plans:
            count += 1
            problem, seq_of_plan = _check_plan(plan, created)
            if problem is not None:
                return Verification(entries, count - 1, problem, seq_of_plan)
        problem = _check_checkups(session, checkups, batch_size)
        if problem is not None:
            return Verification(entries, count, problem)
    if created:
        first = min(created.values(), key=lambda creation: creation.seq)
        missing = next(plan_id for plan_id, c in created.items() if c is first)
        return Verification(entries, count, f"plan {missing} it created is missing", first.seq)
    return Verification(entries, count)


def _check_checkups(
    session: Session, recorded: Counter[tuple[str, str]], batch_size: int
) -> str | None:
    """The first stored check-up whose report no ``checkup.create`` entry hashed (altered or
    added outside the service), else the first recorded one that is gone; ``None`` if all
    agree. ``recorded`` counts the entries by (plan id, report hash) and is used up."""
    rows = session.execute(
        sa.select(CheckupRow.id, CheckupRow.plan_id, CheckupRow.checkup_json)
        .order_by(CheckupRow.created_at, CheckupRow.id)
        .execution_options(yield_per=batch_size)
    )
    for row in rows:
        key = (row.plan_id, sha256_hex(row.checkup_json))
        if recorded[key] == 0:
            return (
                f"check-up {row.id} of plan {row.plan_id} matches no check-up entry: its report "
                "was altered or it was added outside the service"
            )
        recorded[key] -= 1
    gone = next((plan_id for (plan_id, _), n in recorded.items() if n > 0), None)
    if gone is not None:
        return f"a check-up of plan {gone} that the chain records is missing"
    return None


@dataclass(frozen=True, slots=True)
class _Creation:
    """What a plan's creation entry says of it."""

    seq: int
    document_sha256: str
    api_key_id: str | None


#: Entries whose document hash is a check-up report's: they name the plan checked, but the
#: document they hashed is not the plan's.
_CHECKUP_ACTIONS: Final = "checkup."


def _check_document(fields: Mapping[str, Any], created: dict[str, _Creation]) -> str | None:
    plan_id, digest = fields["plan_id"], fields["document_sha256"]
    if plan_id is None or digest is None or str(fields["action"]).startswith(_CHECKUP_ACTIONS):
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
    # searches and authorises by must say the same. It is compared as the JSON it is (not
    # read as a plan), so that a document of any version of the service can be checked.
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
