"""Which route will serve a request, known before the router runs: for pure ASGI middleware
that must decide before the body is read (credentials first, then the body's edges).

A :class:`RouteIndex` keeps one fact of each route of the application (computed once, at the
first request), and answers the fact of the first route whose path and method match a request,
as the router picks it.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from starlette.types import Scope

from service.problems import flat_routes, route_path

__all__ = ["RouteIndex"]

T = TypeVar("T")


class RouteIndex(Generic[T]):
    """``fact(route)`` of each route of the application; ``default`` for a request that no
    route (or only a route whose fact is falsy) serves."""

    def __init__(self, fact: Callable[[Any], T], default: T) -> None:
        self._fact = fact
        self._default = default
        #: (path regex, methods, fact) of each route, in the router's order.
        self._routes: list[tuple[re.Pattern[str], frozenset[str], T]] | None = None
        #: The methods of the routes whose fact is truthy: any other request is answered at once.
        self._methods: frozenset[str] = frozenset()

    def of(self, scope: Scope) -> T:
        """The fact of the route that will serve ``scope`` (an HTTP request)."""
        return self.find(scope)[0]

    def find(self, scope: Scope) -> tuple[T, dict[str, str]]:
        """The fact of the route that will serve ``scope``, and its path parameters as
        matched (text, not yet converted)."""
        if self._routes is None:
            self._routes = [
                (route.path_regex, frozenset(route.methods or ()), self._fact(route))
                for route in flat_routes(scope["app"])
                if getattr(route, "path_regex", None) is not None
            ]
            self._methods = frozenset(
                method for _, methods, fact in self._routes if fact for method in methods
            )
        method = scope["method"]
        if method not in self._methods:
            return self._default, {}
        path = route_path(scope)
        for regex, methods, fact in self._routes:
            if method in methods:
                match = regex.match(path)
                if match is not None:
                    return fact, match.groupdict()
        return self._default, {}
