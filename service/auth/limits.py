"""Counting requests per client address or per key, in fixed windows: the limits a hospital
expects of a service on its network (failed sign-ins, bad keys, costly requests).

A :class:`WindowCounter` counts events per name in windows of ``window_s`` seconds and says
when a name has reached its limit in the current window. It is in memory, per process (each
worker counts its own), bounded to ``max_names`` names (the oldest windows are forgotten
first), and safe to use from the event loop and worker threads alike.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Final

__all__ = ["WindowCounter"]

#: Names tracked at most, per counter (a flood of addresses forgets the oldest).
DEFAULT_MAX_NAMES: Final = 10_000


class WindowCounter:
    """At most ``limit`` events per name in each window of ``window_s`` seconds."""

    def __init__(
        self,
        *,
        limit: int,
        window_s: float,
        max_names: int = DEFAULT_MAX_NAMES,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if limit < 1 or window_s <= 0:
            raise ValueError("a limit is at least 1 event in a window longer than 0 s")
        self.limit = limit
        self.window_s = window_s
        self._max_names = max_names
        self._clock = clock
        self._lock = threading.Lock()
        #: name -> (window number, events in it), least recently counted first.
        self._counts: OrderedDict[str, tuple[int, int]] = OrderedDict()

    def _window(self) -> int:
        return math.floor(self._clock() / self.window_s)

    def _current(self, name: str, window: int) -> int:
        found = self._counts.get(name)
        return found[1] if found is not None and found[0] == window else 0

    def reached(self, name: str) -> bool:
        """Whether ``name`` has had ``limit`` events in the current window already."""
        with self._lock:
            return self._current(name, self._window()) >= self.limit

    def add(self, name: str) -> bool:
        """Count an event of ``name``; whether it was within the limit (``False``: refuse it)."""
        with self._lock:
            window = self._window()
            count = self._current(name, window)
            if count >= self.limit:
                return False
            self._counts[name] = (window, count + 1)
            self._counts.move_to_end(name)
            while len(self._counts) > self._max_names:
                self._counts.popitem(last=False)
            return True

    def retry_after_s(self) -> int:
        """Whole seconds until the current window ends (the ``Retry-After`` of a refusal)."""
        now = self._clock()
        return max(1, math.ceil((self._window() + 1) * self.window_s - now))
