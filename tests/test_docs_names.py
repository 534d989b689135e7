"""The documentation names only what exists: every module, function, class and file that
README.md or a page of docs/ names is in the tree.

A name is checked where it can be told apart from prose: a dotted name rooted at
``gsfixator_core`` or ``service`` anywhere in a page; in ``docs/architecture.md`` also a dotted
name rooted at a ``service`` subpackage (``plans.planning.plan_content``), every ``.py`` file of
its package tree and every class named in its code blocks; in every page a repository path and a
class name in backticks. The finders are tested first on made-up text, so that finders that saw
nothing could not pass the real checks.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

from service.app import create_app
from service.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
ARCHITECTURE = ROOT / "docs" / "architecture.md"
#: Names the pages use that are not Python objects of the source tree, each with its reason.
NOT_IN_THE_TREE = {
    # pyproject.toml installs the top-level migrations/ as this package inside the wheel.
    "service.db.migrations": "migrations/env.py",
}
#: Class-like names in backticks that are other standards' words, not classes of this code.
OTHER_VOCABULARIES = frozenset(
    {
        "CarePlan",  # FHIR resource types (docs/fhir.md)
        "ServiceRequest",
        "FastAPI",  # libraries
        "SQLite",
        "PostgreSQL",
    }
)
_ROOTED = re.compile(r"\b((?:gsfixator_core|service)(?:\.[A-Za-z_]\w*)+)")
_BACKTICKED = re.compile(r"`([^`\n]+)`")
_PATH = re.compile(r"^[\w.-]+(?:/[\w.-]+)+/?$")
_CLASS = re.compile(r"^[A-Z][a-z0-9]+(?:[A-Z][a-z0-9]*)+$")
_CODE_BLOCK = re.compile(r"^```[^\n]*\n(.*?)^```", flags=re.MULTILINE | re.DOTALL)


def rooted_names(text: str) -> set[str]:
    """Dotted names rooted at one of the two packages, a trailing full stop dropped (a file
    name such as ``service.py`` is a module's file, not a dotted name)."""
    names = {name.rstrip(".") for name in _ROOTED.findall(text)}
    return {name for name in names if not name.endswith(".py")}


def service_relative_names(text: str, subpackages: frozenset[str]) -> set[str]:
    """Backticked dotted names rooted at a ``service`` subpackage, made absolute."""
    found = set()
    for inner in _BACKTICKED.findall(text):
        head = inner.split(".", 1)[0]
        if "." in inner and head in subpackages and re.fullmatch(r"[\w.]+", inner):
            found.add(f"service.{inner}")
    return found


def backticked_paths(text: str) -> set[str]:
    """Backticked repository paths (``tests/service/fakes.py``, ``gsfixator_core/data/``)."""
    return {
        inner for inner in _BACKTICKED.findall(text) if _PATH.match(inner) and "://" not in inner
    }


def class_names(text: str) -> set[str]:
    """CamelCase words in backticks (``PlanContent``, not ``Plan`` or ``JSON``)."""
    return {inner for inner in _BACKTICKED.findall(text) if _CLASS.match(inner)}


def code_block_classes(text: str) -> set[str]:
    """Capitalised identifiers in fenced code blocks that look like class names: CamelCase,
    or a single capitalised word directly followed by ``(`` or ``-->``, or preceded by
    ``-->``."""
    found = set()
    for block in _CODE_BLOCK.findall(text):
        found |= {w for w in re.findall(r"\b[A-Za-z]\w*\b", block) if _CLASS.match(w)}
        found |= set(re.findall(r"-->\s*([A-Z][a-z]\w*)", block))
    return found


def tree_modules(text: str) -> set[str]:
    """Files named in the package tree of architecture.md (its first code block), as paths;
    what is said in brackets is prose, not names.

    A line ``  plans/  planning.py (...)`` opens the folder ``service/plans``; a folder opened
    further in (``    checkups/``) is inside the one opened above it; ``.py`` names on that
    line and its continuation lines are in it, and the shell line of ``service/`` itself
    (``  app.py settings.py``) lists top-level modules."""
    tree = _CODE_BLOCK.findall(text)[0]
    while re.search(r"\([^()]*\)", tree):  # what a module holds, in brackets, is prose
        tree = re.sub(r"\([^()]*\)", lambda m: "\n" * m[0].count("\n"), tree)
    found: set[str] = set()
    top = folder = ""
    opened_at: list[tuple[int, str]] = []  # the folders open here: (indentation, path)
    for line in tree.splitlines():
        opened = re.match(r"^(\s*)([\w.]+)/(?=\s|$)", line)
        if opened:
            indent = len(opened[1])
            while opened_at and opened_at[-1][0] >= indent:
                opened_at.pop()
            folder = "/".join([*(path for _, path in opened_at[-1:]), opened[2]])
            opened_at.append((indent, folder))
            if not indent:
                top = folder
        elif re.match(r"^\s{2}\w+\.py\b", line):
            folder = top
        for name in re.findall(r"\b(\w+\.py)\b", line):
            found.add(f"{folder}/{name}")
    return found


def resolve(dotted: str) -> object:
    """The object a dotted name denotes: the longest importable module prefix, then
    attributes (``AttributeError`` if one is missing)."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            target: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[cut:]:
            target = getattr(target, attribute)
        return target
    raise ModuleNotFoundError(dotted)


def defined_classes(root: Path) -> set[str]:
    """Every class defined in ``gsfixator_core`` and ``service``, and every name assigned
    there (a type alias such as ``Planner``)."""
    names: set[str] = set()
    for package in ("gsfixator_core", "service"):
        for path in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text("utf-8"))):
                if isinstance(node, ast.ClassDef):
                    names.add(node.name)
                elif isinstance(node, ast.Assign | ast.AnnAssign):
                    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                    names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return names


def _subpackages() -> frozenset[str]:
    return frozenset(p.parent.name for p in (ROOT / "service").glob("*/__init__.py"))


# The finders, on made-up text


def test_the_finders_find_names_paths_and_classes() -> None:
    text = (
        "Use `gsfixator_core.pipeline.plan_correction`, then service.plans.store.stamped.\n"
        "See `tests/service/fakes.py` and `plans.deps.get_planner`; `PlanContent` not `JSON`.\n"
        "```\nPlanRequest --x--> Schedule (the y)\n```\n"
    )
    assert rooted_names(text) == {
        "gsfixator_core.pipeline.plan_correction",
        "service.plans.store.stamped",
    }
    assert service_relative_names(text, frozenset({"plans"})) == {"service.plans.deps.get_planner"}
    assert backticked_paths(text) == {"tests/service/fakes.py"}
    assert class_names(text) == {"PlanContent"}
    assert code_block_classes(text) == {"PlanRequest", "Schedule"}


def test_the_tree_reader_puts_files_in_their_folders() -> None:
    text = (
        "```\n"
        "gsfixator_core/          the maths\n"
        "service/\n"
        "  app.py settings.py\n"
        "                         the shell (a.py is prose here)\n"
        "  plans/                 planning.py (request -> core), limits.py, store.py\n"
        "                         (stamp), repository.py,\n"
        "    checkups/            routes.py (the check-ups), service.py\n"
        "  web/                   pages.py\n"
        "migrations/              Alembic\n"
        "```\n"
    )
    assert tree_modules(text) == {
        "service/app.py",
        "service/settings.py",
        "service/plans/planning.py",
        "service/plans/limits.py",
        "service/plans/store.py",
        "service/plans/repository.py",
        "service/plans/checkups/routes.py",
        "service/plans/checkups/service.py",
        "service/web/pages.py",
    }


def test_a_missing_function_does_not_resolve() -> None:
    with pytest.raises(AttributeError):
        resolve("gsfixator_core.pipeline.schedule_correction")
    assert callable(resolve("gsfixator_core.pipeline.plan_correction"))


# The real pages


def _page_names() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        text = page.read_text("utf-8")
        names = rooted_names(text)
        if page == ARCHITECTURE:
            names |= service_relative_names(text, _subpackages())
        found += [(page.name, name) for name in sorted(names)]
    return found


def test_the_pages_name_code() -> None:
    pages = {page for page, _ in _page_names()}
    assert {"architecture.md", "equations.md", "conventions.md"} <= pages


@pytest.mark.parametrize(("page", "name"), _page_names())
def test_every_dotted_name_exists(page: str, name: str) -> None:
    if name in NOT_IN_THE_TREE:
        assert (ROOT / NOT_IN_THE_TREE[name]).exists(), name
        return
    try:
        target = resolve(name)
    except (AttributeError, ModuleNotFoundError) as exc:
        pytest.fail(f"{page} names {name}, which does not exist: {exc}")
    assert target is not None


def test_every_backticked_path_exists() -> None:
    """Paths into the repository's own folders (not ``./data``, made at run time, nor media
    types such as ``application/pdf``)."""
    folders = {p.name for p in ROOT.iterdir() if p.is_dir() and p.name != ".venv"}
    missing = [
        (page.name, path)
        for page in PAGES
        for path in sorted(backticked_paths(page.read_text("utf-8")))
        if path.split("/", 1)[0] in folders and not (ROOT / path).exists()
    ]
    assert missing == []


def test_every_module_of_the_architecture_tree_exists() -> None:
    named = tree_modules(ARCHITECTURE.read_text("utf-8"))
    assert len(named) > 40
    assert sorted(m for m in named if not (ROOT / m).is_file()) == []


def test_every_class_the_pages_name_exists() -> None:
    """A class of the source, or a schema of the OpenAPI document (the plan request's
    variants are made there, one per mounting case)."""
    openapi = create_app(Settings(auth="off")).openapi()
    classes = defined_classes(ROOT) | set(openapi["components"]["schemas"])
    missing = []
    for page in PAGES:
        text = page.read_text("utf-8")
        named = class_names(text)
        if page == ARCHITECTURE:
            named |= code_block_classes(text)
        missing += [(page.name, n) for n in sorted(named - classes - OTHER_VOCABULARIES)]
    assert missing == []


def test_no_file_points_outside_the_repository() -> None:
    """Code, tests and docs cite docs/paper-readings.md, never reading notes that users do not
    have (the names are split here so that this file does not match itself)."""
    outside = re.compile("NOTES" + r"\.md|NOTES (?:item|typo)|shared" + "/paper")
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in ("gsfixator_core", "service", "tests", "docs", "bench", "migrations")
        for path in sorted((ROOT / folder).rglob("*"))
        if path.suffix in {".py", ".md", ".json", ".html", ".txt", ".toml"}
        for n, line in enumerate(path.read_text("utf-8", errors="replace").splitlines(), 1)
        if outside.search(line)
    ]
    found += [
        f"README.md:{n}"
        for n, line in enumerate((ROOT / "README.md").read_text("utf-8").splitlines(), 1)
        if outside.search(line)
    ]
    assert found == []
