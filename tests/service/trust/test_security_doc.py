"""``docs/security.md`` says what the code does: its table of operations and roles is read
here and compared, row by row, with the roles every route of the application declares."""

from __future__ import annotations

import re
from pathlib import Path

from fastapi.routing import iter_route_contexts

from service.app import create_app
from service.auth.dependencies import PUBLIC_PATHS, declared_roles
from service.settings import Settings

DOC = Path(__file__).resolve().parents[3] / "docs" / "security.md"
_ROW = re.compile(r"^\| `(GET|POST) (/[^`]*)` \| (.+?) \|$")


def documented() -> dict[tuple[str, str], frozenset[str]]:
    """The operations table of docs/security.md: (method, path) -> roles ("anyone": none)."""
    rows: dict[tuple[str, str], frozenset[str]] = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        match = _ROW.match(line.strip())
        if match is None:
            continue
        method, path, roles = match.groups()
        assert (method, path) not in rows, f"{method} {path} is in the table twice"
        named = frozenset() if roles.startswith("anyone") else frozenset(roles.split(", "))
        rows[(method, path)] = named
    return rows


def declared() -> dict[tuple[str, str], frozenset[str]]:
    """Every route of the application (but the public ones) and the roles it declares."""
    app = create_app(Settings(database_url="sqlite:////nonexistent/x.sqlite3"))
    routes: dict[tuple[str, str], frozenset[str]] = {}
    for route in iter_route_contexts(app.routes):
        path = str(route.path)
        if not path.startswith(("/v1/", "/app/")) or path in PUBLIC_PATHS:
            continue
        if getattr(route, "methods", None) is None:
            continue  # a mount (the pages' static files), not an operation
        roles = declared_roles(route)
        assert roles is not None, f"{path} declares no roles"
        for method in route.methods or ():
            if method != "HEAD":
                routes[(method, path)] = frozenset(roles)
    return routes


def test_the_role_table_of_the_security_doc_is_the_routes() -> None:
    table, routes = documented(), declared()
    assert len(table) >= 30, "the operations table of docs/security.md was not found"
    assert set(routes) - set(table) == set(), "routes missing from docs/security.md"
    assert set(table) - set(routes) == set(), "docs/security.md names routes that do not exist"
    wrong = {op: (table[op], routes[op]) for op in table if table[op] != routes[op]}
    assert wrong == {}, "docs/security.md says other roles than the routes declare"


def test_the_role_summary_names_every_role() -> None:
    text = DOC.read_text(encoding="utf-8")
    for role in ("integration", "clinician", "auditor", "admin"):
        assert re.search(rf"^\| `{role}` \| .+ \|$", text, re.MULTILINE), role
