"""Refused requests in the audit log: every 401, 403 and 429, aggregated per client address,
and the 409 and 422 of plan creation, one entry each.

A flood of bad keys must not write a row each under the audit log's write lock: a
:class:`RefusalTally` lets the first refusal of each (client address, action, status, key) in
a minute through as an entry, and only counts the rest; the next entry written for them says
how many refusals it stands for (``refusals``), and :meth:`RefusalTally.flush` writes what is
still counted when the service stops. Nothing is lost, and a minute of refusals costs one row.

:func:`observe_problem` is the problem handlers' observer (:func:`service.problems.install`);
:func:`record_refusal` is what it and :class:`service.trust.credentials.CredentialsMiddleware`
call. Both take plain values (:class:`~service.audit.service.Origin`), never the HTTP request.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from fastapi import Request

from service.audit import service as audit
from service.auth.dependencies import AuditContext, request_origin
from service.db.engine import Database

__all__ = [
    "AGGREGATED_STATUSES",
    "RefusalTally",
    "client_address",
    "observe_problem",
    "record_refusal",
]

logger = logging.getLogger("service.audit")

#: Refusals recorded for every action, aggregated per client address.
AGGREGATED_STATUSES: Final = frozenset({401, 403, 429})
#: Refusals recorded for plan creation only, one entry each (they name a computed request).
_REFUSALS_OF_CREATION: Final = frozenset({409, 422})
#: Seconds of one window of the tally.
WINDOW_S: Final = 60.0
#: Kinds of refusal tracked at most (a flood of addresses forgets the oldest, after writing).
_MAX_KINDS: Final = 10_000


@dataclass(slots=True)
class _Held:
    window: int
    count: int
    origin: audit.Origin
    action: str
    status: int
    plan_id: str | None


class RefusalTally:
    """Which refusals become entries: the first of each kind in each window; the rest are
    counted and written with the next entry of their kind."""

    def __init__(self, *, window_s: float = WINDOW_S, clock: Callable[[], float] = time.monotonic):
        self._window_s = window_s
        self._clock = clock
        self._lock = threading.Lock()
        self._kinds: OrderedDict[tuple[str, str, int, str | None], _Held] = OrderedDict()

    def note(
        self,
        client: str,
        origin: audit.Origin,
        *,
        action: str,
        status: int,
        plan_id: str | None,
    ) -> list[_Held]:
        """Count a refusal; the entries to write now (each with the number of refusals it
        stands for in ``count``): none while its kind was written this window already."""
        kind = (client, action, status, origin.api_key_id)
        window = math.floor(self._clock() / self._window_s)
        due: list[_Held] = []
        with self._lock:
            held = self._kinds.get(kind)
            if held is not None and held.window == window:
                held.count += 1
                return due
            earlier = 0 if held is None else held.count
            self._kinds[kind] = _Held(window, 0, origin, action, status, plan_id)
            self._kinds.move_to_end(kind)
            due.append(_Held(window, 1 + earlier, origin, action, status, plan_id))
            while len(self._kinds) > _MAX_KINDS:
                _, oldest = self._kinds.popitem(last=False)
                if oldest.count:
                    due.append(oldest)
        return due

    def flush(self, database: Database) -> None:
        """Write every refusal still only counted (when the service stops)."""
        with self._lock:
            due = [held for held in self._kinds.values() if held.count]
            self._kinds.clear()
        _write(database, due)


def client_address(scope_client: tuple[str, int] | list[object] | None) -> str:
    """The client address of a request (``scope["client"]``; behind a proxy, the proxy's
    unless uvicorn is told to trust its ``X-Forwarded-For``: docs/security.md)."""
    return str(scope_client[0]) if scope_client else "unknown"


def record_refusal(
    database: Database,
    tally: RefusalTally,
    client: str,
    origin: audit.Origin,
    *,
    action: str,
    status: int,
    plan_id: str | None = None,
) -> None:
    """Record a refusal of ``status`` (aggregated through ``tally``). A failure to record is
    logged, never answered 500: the request is refused either way."""
    _write(database, tally.note(client, origin, action=action, status=status, plan_id=plan_id))


def _write(database: Database, due: list[_Held]) -> None:
    if not due:
        return
    try:
        with database.sessions() as session:
            for held in due:
                audit.record(
                    session,
                    held.origin,
                    action=held.action,
                    status=held.status,
                    plan_id=held.plan_id,
                    refusals=held.count,
                )
    except Exception:
        logger.error("the audit entry of a refused request could not be appended", exc_info=True)


def observe_problem(request: Request, status: int) -> None:
    """Record a refused request: every 401, 403 and 429 (aggregated), and the 409 and 422 of
    plan creation (one entry each)."""
    context: AuditContext | None = getattr(request.state, "audit", None)
    if context is None:
        return
    database: Database = request.app.state.database
    if status in AGGREGATED_STATUSES:
        record_refusal(
            database,
            request.app.state.refusals,
            client_address(request.scope.get("client")),
            request_origin(request),
            action=context.action,
            status=status,
            plan_id=context.plan_id,
        )
        return
    if status not in _REFUSALS_OF_CREATION or context.action not in audit.CREATE_ACTIONS:
        return
    try:
        with database.sessions() as session:
            audit.record(
                session,
                request_origin(request),
                action=context.action,
                status=status,
                plan_id=context.plan_id,
            )
    except Exception:
        logger.error("the audit entry of a refused request could not be appended", exc_info=True)
