"""``Idempotency-Key`` on plan creation: a retried request never makes a second plan.

A key belongs to the API key that sent it (``idempotency_keys`` is keyed by both). The first
request with a key *claims* it (a committed ``in_flight`` row holding the SHA-256 of the raw
body and the path); the transaction that stores the plan also marks the claim ``done`` with the
plan's id, so a plan and its key are committed together or not at all. Then:

* same key, same path and body, ``done``: the stored plan is answered again (a *replay*);
* same key, another body or path: 422 ``idempotency_key_reused``;
* same key while the first is still ``in_flight``: 409 ``idempotency_key_in_flight``;
* a request that fails (422, 500, ...) releases its claim, so the key may be retried; a claim
  left by a crashed process is taken over once it is older than :data:`IN_FLIGHT_TIMEOUT`.

Races are settled by the primary key: of two concurrent first requests one inserts the claim
and the other meets the row (SQLite: ``BEGIN IMMEDIATE`` makes them take turns; PostgreSQL:
the loser's INSERT waits for the winner's commit, then fails on the key and reads the row).
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Final, cast

import sqlalchemy as sa
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.db.engine import write_transaction
from service.db.models import IdempotencyRow
from service.problems import HTTPProblem

__all__ = [
    "HEADER",
    "IN_FLIGHT_TIMEOUT",
    "KEY_PATTERN",
    "Claim",
    "ClaimLost",
    "Replay",
    "begin",
    "complete",
    "in_flight_problem",
    "release",
]

logger = logging.getLogger("service.idempotency")

#: Header of the key (draft-ietf-httpapi-idempotency-key-header).
HEADER: Final = "Idempotency-Key"
#: A claim older than this is taken to be left by a crashed process (computing a plan takes
#: well under a second).
IN_FLIGHT_TIMEOUT: Final = timedelta(seconds=60)
#: What a key may be: 1-255 visible ASCII characters.
KEY_PATTERN: Final = r"^[\x21-\x7e]{1,255}$"


@dataclass(frozen=True, slots=True)
class Claim:
    """This request holds the key: it must :func:`complete` or :func:`release` it."""

    api_key_id: str
    key: str
    claimed_at: datetime


@dataclass(frozen=True, slots=True)
class Replay:
    """The key was used for this very request already, which stored ``plan_id``."""

    plan_id: str


class ClaimLost(Exception):
    """The claim was taken over (it outlived :data:`IN_FLIGHT_TIMEOUT`); nothing was stored."""


def _where(api_key_id: str, key: str) -> sa.ColumnElement[bool]:
    return sa.and_(IdempotencyRow.api_key_id == api_key_id, IdempotencyRow.key == key)


# The statements of every idempotent request, built once (SQLAlchemy then finds each compiled
# form in its cache by identity instead of building and keying a new statement per request).
_THIS_CLAIM: Final = sa.and_(
    IdempotencyRow.api_key_id == sa.bindparam("claim_api_key_id"),
    IdempotencyRow.key == sa.bindparam("claim_key"),
)
_CLAIM_OF: Final = sa.select(
    IdempotencyRow.request_sha256,
    IdempotencyRow.request_path,
    IdempotencyRow.state,
    IdempotencyRow.plan_id,
    IdempotencyRow.created_at,
).where(_THIS_CLAIM)
_CLAIMS: Final = cast(sa.Table, IdempotencyRow.__table__)
_INSERT_CLAIM: Final = sa.insert(_CLAIMS)
# on the table, not the ORM class: no session synchronisation to work out per update
_COMPLETE: Final = (
    sa.update(_CLAIMS)
    .where(
        _CLAIMS.c.api_key_id == sa.bindparam("claim_api_key_id"),
        _CLAIMS.c.key == sa.bindparam("claim_key"),
        _CLAIMS.c.state == "in_flight",
        _CLAIMS.c.created_at == sa.bindparam("claimed_at"),
    )
    .values(state="done", plan_id=sa.bindparam("done_plan_id"))
)


def _reused(key: str) -> HTTPProblem:
    return HTTPProblem(
        422,
        "idempotency_key_reused",
        f"The {HEADER} was used for another request (another body or path); use a new key "
        "for a new request.",
        title="Idempotency-Key reused",
        errors=[
            {
                "parameter": HEADER,
                "detail": "already used for another request",
                "code": "idempotency_key_reused",
            }
        ],
    )


def in_flight_problem() -> HTTPProblem:
    """The 409 of a key whose request is still being served."""
    return HTTPProblem(
        409,
        "idempotency_key_in_flight",
        f"A request with this {HEADER} is still being served; retry shortly to get its plan.",
        title="Request in flight",
        headers={"Retry-After": "1"},
    )


def begin(
    session: Session, *, api_key_id: str, key: str, request_path: str, body: bytes
) -> Claim | Replay:
    """Claim ``key`` for this request, or find the plan it made already.

    Raises :class:`~service.problems.HTTPProblem` 422 (key used for another request) or 409
    (that request is still in flight).
    """
    digest = hashlib.sha256(body).hexdigest()
    for _ in range(5):
        now = datetime.now(UTC)
        try:
            with write_transaction(session):
                row = session.execute(
                    _CLAIM_OF, {"claim_api_key_id": api_key_id, "claim_key": key}
                ).first()
                if row is None:
                    session.execute(
                        _INSERT_CLAIM,
                        {
                            "api_key_id": api_key_id,
                            "key": key,
                            "request_path": request_path,
                            "request_sha256": digest,
                            "state": "in_flight",
                            "plan_id": None,
                            "created_at": now,
                        },
                    )
                    return Claim(api_key_id, key, now)
                if (row.request_sha256, row.request_path) != (digest, request_path):
                    raise _reused(key)
                if row.state == "done":
                    return Replay(str(row.plan_id))
                if row.created_at > now - IN_FLIGHT_TIMEOUT:
                    raise in_flight_problem()
                taken = session.execute(
                    sa.update(IdempotencyRow)
                    .where(
                        _where(api_key_id, key),
                        IdempotencyRow.state == "in_flight",
                        IdempotencyRow.created_at == row.created_at,
                    )
                    .values(created_at=now)
                )
                if taken.rowcount == 1:  # type: ignore[attr-defined]
                    logger.warning("took over an abandoned idempotency claim")
                    return Claim(api_key_id, key, now)
        except IntegrityError:
            continue  # a concurrent request inserted it first: read what it left
    raise in_flight_problem()


def complete(session: Session, claim: Claim, plan_id: str) -> None:
    """Mark the claim done with ``plan_id``, inside the transaction that stores the plan.

    Raises :class:`ClaimLost` if another request took the claim over meanwhile (then the
    caller must roll back: the other request makes the plan)."""
    done = session.execute(
        _COMPLETE,
        {
            "claim_api_key_id": claim.api_key_id,
            "claim_key": claim.key,
            "claimed_at": claim.claimed_at,
            "done_plan_id": plan_id,
        },
    )
    if done.rowcount != 1:  # type: ignore[attr-defined]
        raise ClaimLost


def release(session: Session, claim: Claim) -> None:
    """Give the key up after a failed request, so that it may be retried; never raises."""
    try:
        with write_transaction(session):
            session.execute(
                sa.delete(IdempotencyRow).where(
                    _where(claim.api_key_id, claim.key),
                    IdempotencyRow.state == "in_flight",
                    IdempotencyRow.created_at == claim.claimed_at,
                )
            )
    except Exception:  # it will be taken over after IN_FLIGHT_TIMEOUT
        logger.error("could not release an idempotency claim", exc_info=True)
