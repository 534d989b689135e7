"""The threads of a process: the routes' and a side pool of their own.

Sync routes (a plan's computation above all) run on anyio's default limiter of
``GSFIXATOR_THREADS`` tokens (docs/performance.md says why one): a route holds its token for
all of its work, a plan for its whole computation, and the plans admitted wait for it in
arrival order. The short blocking work around a request, the API key check, a refused
request's audit entry, must not wait behind those plans, or every answer, a 503
``overloaded`` or a 422 included, would come only after all of them: it runs on a side
limiter of :data:`SIDE_THREADS` tokens, made by the application's lifespan on its event loop
(a limiter belongs to the loop it was made on).
"""

from __future__ import annotations

from typing import Any, Final

import anyio

__all__ = ["SIDE_THREADS", "side_limiter"]

#: Threads of a process for the short blocking work around requests (key checks, refusals'
#: audit entries), apart from the routes' threads.
SIDE_THREADS: Final = 2


def side_limiter(app: Any) -> anyio.CapacityLimiter:
    """The side limiter of ``app`` (set by its lifespan as ``app.state.side_limiter``)."""
    limiter: anyio.CapacityLimiter = app.state.side_limiter
    return limiter
