"""The import graph of ``gsfixator_core`` and ``service``, read from the source (ast), obeys
the architecture: no import circle between modules nor between packages, a core that knows
nothing of the web, validation or storage stack, no route module importing another, and no
module using another module's private names.

Every import counts, wherever it is written (inside a function, under ``TYPE_CHECKING``): a
circle closed by a deferred import is still a circle. The walker itself is tested first, on
small made-up packages, so that a walker that saw nothing could not pass the real checks.
"""

from __future__ import annotations

import ast
import fnmatch
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("gsfixator_core", "service")
#: What the maths core must never import (top-level names): it is usable without them.
NOT_IN_CORE = frozenset(
    {
        "service",
        "fastapi",
        "starlette",
        "pydantic",
        "pydantic_core",
        "pydantic_settings",
        "sqlalchemy",
        "alembic",
        "jinja2",
        "fpdf",
        "uvicorn",
    }
)


@dataclass(frozen=True)
class Import:
    """One imported module or name: ``importer`` line ``line`` imports ``target`` (a module),
    and from it ``name`` (``None`` for a plain ``import``)."""

    importer: str
    line: int
    target: str
    name: str | None


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def module_sources(root: Path, packages: tuple[str, ...]) -> dict[str, str]:
    """Source text of every module of ``packages`` under ``root``, by dotted module name (a
    package by its own name, for its ``__init__.py``)."""
    sources: dict[str, str] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            sources[".".join(parts)] = path.read_text("utf-8")
    return sources


def _is_package(module: str, modules: frozenset[str]) -> bool:
    """Whether ``module`` is a package (it has a submodule: the packages here all do)."""
    return any(m.startswith(f"{module}.") for m in modules)


def _absolute(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute name of a (possibly relative) ``from`` import's module."""
    if level == 0:
        return target or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, *([target] if target else [])])


def imports_of(module: str, source: str, modules: frozenset[str]) -> Iterator[Import]:
    """Every import in ``source`` (module ``module``), the target resolved to a module: ``from
    a import b`` names module ``a.b`` if there is one, else name ``b`` of module ``a``."""
    is_package = _is_package(module, modules)
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(module, node.lineno, alias.name, None)
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(module, is_package, node.level, node.module)
            for alias in node.names:
                submodule = f"{base}.{alias.name}"
                if submodule in modules:
                    yield Import(module, node.lineno, submodule, None)
                else:
                    yield Import(module, node.lineno, base, alias.name)


def import_graph(sources: Mapping[str, str]) -> dict[str, set[str]]:
    """Module -> the modules of ``sources`` it imports."""
    modules = frozenset(sources)
    graph: dict[str, set[str]] = {name: set() for name in sources}
    for name, source in sources.items():
        for found in imports_of(name, source, modules):
            if found.target in modules and found.target != name:
                graph[name].add(found.target)
    return graph


def circles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The import circles of ``graph``: its strongly connected components of two or more
    modules (Tarjan), each sorted, the list sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def package_graphs(graph: Mapping[str, set[str]]) -> dict[str, dict[str, set[str]]]:
    """For each package, the import graph between its parts (its modules and subpackages, by
    their own name): part ``a`` imports part ``b`` when any module inside ``a`` imports any
    module inside ``b``. A package importing its own part, or a part its package's
    ``__init__``, is no edge here (the module graph has those)."""
    parts: dict[str, dict[str, set[str]]] = {}
    for importer, targets in graph.items():
        for target in targets:
            a, b = importer.split("."), target.split(".")
            common = 0
            while common < min(len(a), len(b)) and a[common] == b[common]:
                common += 1
            if common == 0 or common == len(a) or common == len(b):
                continue
            package = parts.setdefault(".".join(a[:common]), {})
            package.setdefault(a[common], set()).add(b[common])
            package.setdefault(b[common], set())
    return parts


def package_cycles(graph: Mapping[str, set[str]]) -> list[str]:
    """Every cycle between the parts of a package, each with the imports that close it:
    ``service: db -> trust -> db (service.db.models imports service.trust.roles; ...)``."""
    found = []
    for package, part_graph in sorted(package_graphs(graph).items()):
        for component in circles(part_graph):
            members = set(component)
            edges = [
                f"{importer} imports {target}"
                for importer, targets in sorted(graph.items())
                for target in sorted(targets)
                if _part_of(importer, package) in members
                and _part_of(target, package) in members
                and _part_of(importer, package) != _part_of(target, package)
            ]
            found.append(f"{package}: {' <-> '.join(component)} ({'; '.join(edges)})")
    return found


def _part_of(module: str, package: str) -> str | None:
    """The part of ``package`` that ``module`` lies in (``None`` if outside or the package)."""
    if not module.startswith(f"{package}."):
        return None
    return module[len(package) + 1 :].split(".")[0]


def _bound_modules(tree: ast.AST, module: str, modules: frozenset[str]) -> dict[str, str]:
    """Names a module binds to imported modules (``import a.b`` binds ``a``; ``import a.b as
    c`` binds ``c`` to ``a.b``; ``from a import b`` binds ``b`` when ``a.b`` is a module)."""
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname:
                    bound[alias.asname] = alias.name
                else:
                    top = alias.name.split(".")[0]
                    bound[top] = top
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(module, _is_package(module, modules), node.level, node.module)
            for alias in node.names:
                if f"{base}.{alias.name}" in modules:
                    bound[alias.asname or alias.name] = f"{base}.{alias.name}"
    return bound


def _dotted(node: ast.expr) -> list[str] | None:
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def private_uses(module: str, source: str, modules: frozenset[str]) -> Iterator[str]:
    """Each use of another module's private name: ``from x import _y``, or ``x._y`` where
    ``x`` is an imported module (a dotted chain through its submodules included)."""
    tree = ast.parse(source)
    for found in imports_of(module, source, modules):
        private = found.name if found.name is not None else found.target.split(".")[-1]
        if found.target.startswith("__future__"):
            continue
        if _private(private) and found.target != module:
            yield f"{module}:{found.line}: imports {private} of {found.target}"
    bound = _bound_modules(tree, module, modules)
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        chain = _dotted(node)
        if chain is None or chain[0] not in bound:
            continue
        # chain[0] names a module; each further part is a submodule until one is not
        path = bound[chain[0]]
        for part in chain[1:]:
            if _private(part):
                yield f"{module}:{node.lineno}: uses {path}.{part}"
                break
            if f"{path}.{part}" not in modules:
                break
            path = f"{path}.{part}"


# --- the walker, on made-up packages ----------------------------------------------------------


def test_the_walker_finds_a_circle_through_a_deferred_import() -> None:
    sources = {
        "pkg": "",
        "pkg.a": "from pkg import b\n",
        "pkg.b": "def f():\n    from pkg.c import g\n",
        "pkg.c": "from .a import x\n",
        "pkg.d": "import pkg.a\n",
    }
    assert circles(import_graph(sources)) == [["pkg.a", "pkg.b", "pkg.c"]]


def test_the_walker_finds_a_cycle_between_packages_without_a_module_circle() -> None:
    sources = {
        "pkg": "",
        "pkg.db": "",
        "pkg.db.models": "from pkg.trust import roles\n",
        "pkg.trust": "",
        "pkg.trust.roles": "",
        "pkg.trust.audit": "from pkg.db import models\n",
        "pkg.deps": "import pkg.db.models\n",
        "pkg.web": "",
        "pkg.web.a": "from pkg.web import b\n",
        "pkg.web.b": "from pkg import deps\n",
    }
    graph = import_graph(sources)
    assert circles(graph) == []
    assert package_cycles(graph) == [
        "pkg: db <-> trust (pkg.db.models imports pkg.trust.roles; "
        "pkg.trust.audit imports pkg.db.models)"
    ]


def test_the_walker_finds_private_imports_and_private_attributes() -> None:
    modules = frozenset({"pkg", "pkg.a", "pkg.b", "pkg.sub", "pkg.sub.c"})
    source = (
        "from pkg.a import _hidden, public, __version__\n"
        "from pkg import b\n"
        "import pkg.sub.c\n"
        "x = b._helper + b.public\n"
        "y = pkg.sub.c._secret\n"
        "z = record._asdict()\n"
    )
    assert sorted(private_uses("pkg.main", source, modules | {"pkg.main"})) == [
        "pkg.main:1: imports _hidden of pkg.a",
        "pkg.main:4: uses pkg.b._helper",
        "pkg.main:5: uses pkg.sub.c._secret",
    ]


def test_the_walker_sees_the_real_imports() -> None:
    graph = import_graph(module_sources(ROOT, PACKAGES))
    assert "service.audit.service" in graph["service.plans.store"]
    assert "service.cli.admin" in graph["service.cli.commands"]  # imported inside a function
    assert "gsfixator_core.pipeline" in graph["service.plans.service"]


# --- the architecture -------------------------------------------------------------------------


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_circles(package: str) -> None:
    graph = import_graph(module_sources(ROOT, PACKAGES))
    found = [c for c in circles(graph) if c[0].split(".")[0] == package]
    assert found == [], "import circles: " + "; ".join(" <-> ".join(c) for c in found)


def test_no_cycles_between_packages() -> None:
    """At every level the parts of a package import one way: no two subpackages (or a
    subpackage and a module beside it) import each other, even through modules that form no
    circle. Every cycle found is reported, with the imports that close it."""
    found = package_cycles(import_graph(module_sources(ROOT, PACKAGES)))
    assert found == [], "package cycles:\n" + "\n".join(found)


def test_no_route_module_imports_another() -> None:
    """Route modules (``routes.py``, ``*_routes.py``) are leaves that the application
    assembles: what two of them share lives in a module of its own."""
    graph = import_graph(module_sources(ROOT, PACKAGES))

    def is_routes(module: str) -> bool:
        leaf = module.rsplit(".", 1)[-1]
        return leaf == "routes" or leaf.endswith("_routes")

    assert sum(map(is_routes, graph)) >= 6
    found = [
        f"{m} imports {t}"
        for m in sorted(graph)
        if is_routes(m)
        for t in sorted(graph[m])
        if is_routes(t)
    ]
    assert found == []


def _leaf(module: str) -> str:
    return module.rsplit(".", 1)[-1]


def test_repositories_import_no_routes_services_nor_pages() -> None:
    """A resource's SQL (``repository.py``) is the bottom of its package: it imports neither
    the HTTP (``routes``, ``*_routes``, ``*_pages``) nor the rules (``service``) above it."""
    graph = import_graph(module_sources(ROOT, PACKAGES))
    repositories = [m for m in graph if _leaf(m) == "repository"]
    assert len(repositories) >= 5
    found = [
        f"{m} imports {t}"
        for m in sorted(repositories)
        for t in sorted(graph[m])
        if _leaf(t) in ("routes", "service") or _leaf(t).endswith(("_routes", "_pages"))
    ]
    assert found == []


def test_pages_reach_storage_only_through_the_services() -> None:
    """The web pages (``service.web``) import no repository and no table model: they ask the
    resources' services, which apply the same rules as the API's routes."""
    graph = import_graph(module_sources(ROOT, PACKAGES))
    pages = [m for m in graph if m.startswith("service.web.")]
    assert any(_leaf(m).endswith("_pages") for m in pages)
    found = [
        f"{m} imports {t}"
        for m in sorted(pages)
        for t in sorted(graph[m])
        if _leaf(t) == "repository" or t == "service.db.models"
    ]
    assert found == []


def test_no_page_module_imports_another() -> None:
    """Page modules (``*_pages.py``), like route modules, are leaves the application
    assembles: what two share lives in a module of its own (``web.plan_reads``)."""
    graph = import_graph(module_sources(ROOT, PACKAGES))
    pages = [m for m in graph if _leaf(m).endswith("_pages")]
    assert len(pages) >= 6
    found = [f"{m} imports {t}" for m in sorted(pages) for t in sorted(graph[m]) if t in pages]
    assert found == []


def test_the_core_imports_nothing_of_the_web_validation_or_storage_stack() -> None:
    sources = module_sources(ROOT, ("gsfixator_core",))
    modules = frozenset(sources)
    found = [
        f"{i.importer}:{i.line}: imports {i.target}"
        for name, source in sources.items()
        for i in imports_of(name, source, modules)
        if i.target.split(".")[0] in NOT_IN_CORE
    ]
    assert found == []


@pytest.mark.parametrize("package", PACKAGES)
def test_no_module_uses_another_modules_private_names(package: str) -> None:
    sources = module_sources(ROOT, PACKAGES)
    modules = frozenset(sources)
    found = [
        use
        for name, source in sources.items()
        if name.split(".")[0] == package
        for use in private_uses(name, source, modules)
    ]
    assert found == [], "\n".join(found)


# --- the wheel ------------------------------------------------------------------------------


def test_every_package_and_its_data_files_ship_in_the_wheel() -> None:
    """``[tool.setuptools] packages`` is an explicit list: a package left out of it, or a data
    file (a template) no ``package-data`` glob names, would be missing from the wheel."""
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    # a package installed from another directory of the source tree (package-dir)
    elsewhere = {name: ROOT / path for name, path in setuptools.get("package-dir", {}).items()}
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for package in PACKAGES
        for init in (ROOT / package).rglob("__init__.py")
    } | {name for name, directory in elsewhere.items() if (directory / "__init__.py").is_file()}
    assert listed == found
    data = setuptools["package-data"]
    missing = []
    for package in sorted(found):
        directory = elsewhere.get(package, ROOT.joinpath(*package.split(".")))
        for path in directory.rglob("*"):
            owner = path.parent
            while not (owner / "__init__.py").is_file():
                owner = owner.parent
            if (
                path.is_dir()
                or path.suffix in (".py", ".pyc")
                or "__pycache__" in path.parts
                or owner != directory
            ):
                continue
            relative = path.relative_to(directory).as_posix()
            if not any(fnmatch.fnmatch(relative, glob) for glob in data.get(package, ())):
                missing.append(f"{package}: {relative}")
    assert missing == []
