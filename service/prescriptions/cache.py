"""Rendered prescriptions kept in memory: a plan never changes once stored, so its PDF (with
the check-ups it shows) is rendered once and served again from here.

A :class:`RenderedCache` is a bounded LRU (``GSFIXATOR_PDF_CACHE_SIZE`` entries, per process)
keyed by the plan id, the check-ups shown (their ids: recording one makes a new entry), what
else the printed document shows (the newer revision that supersedes it, the part printed) and
the form rendered. It lives in ``app.state``; it is safe to use from the worker threads.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence

from service.schemas.checkup import CheckupOut

__all__ = ["RenderedCache", "rendered_key"]

RenderedKey = tuple[str, str, tuple[str, ...], tuple[str, ...]]


def rendered_key(
    form: str, plan_id: str, checkups: Sequence[CheckupOut], printing: tuple[str, ...] = ()
) -> RenderedKey:
    """The key of ``plan_id`` rendered as ``form`` (a media type) with ``checkups`` and the
    ``printing`` choices that change the document (the revision superseding it, the part)."""
    return (form, plan_id, tuple(checkup.id for checkup in checkups), printing)


class RenderedCache:
    """At most ``size`` rendered documents (bytes), the least recently served dropped first;
    ``size`` 0 keeps none."""

    def __init__(self, size: int) -> None:
        self._size = size
        self._lock = threading.Lock()
        self._items: OrderedDict[RenderedKey, bytes] = OrderedDict()

    def get_or_render(self, key: RenderedKey, render: Callable[[], bytes]) -> bytes:
        """The document of ``key``, rendered by ``render()`` if it is not kept (two threads
        may both render one on a miss: the result is the same, and one is kept)."""
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
                return found
        document = render()
        if self._size > 0:
            with self._lock:
                self._items[key] = document
                self._items.move_to_end(key)
                while len(self._items) > self._size:
                    self._items.popitem(last=False)
        return document
