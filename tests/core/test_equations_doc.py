"""docs/equations.md names functions that exist, and every numbered equation of the paper."""

from __future__ import annotations

import re
from pathlib import Path
from types import ModuleType

import pytest

from tests.test_docs_names import resolve

DOC = Path(__file__).parents[2] / "docs" / "equations.md"
TEXT = DOC.read_text(encoding="utf-8")
#: ``gsfixator_core.module.function`` (or ``.Class.method``, ``.CONSTANT``) in backticks.
NAMES = sorted(set(re.findall(r"`(gsfixator_core(?:\.\w+)+)`", TEXT)))
#: The paper numbers its equations 1-74 and its appendices' A-1..A-3, B-1, C-1.
PAPER_EQUATIONS = [str(k) for k in range(1, 75)] + ["A-1", "A-2", "A-3", "B-1", "C-1"]


def table_equations() -> list[str]:
    """Equation numbers in the first column of the tables (``12``, ``16-18``, ``A-2, A-3``)."""
    found = []
    for row in re.findall(r"^\| ([0-9A-C][0-9A-C, -]*) \|", TEXT, flags=re.MULTILINE):
        for item in row.split(","):
            item = item.strip()
            span = re.fullmatch(r"(\d+)-(\d+)", item)
            if span:
                found += [str(k) for k in range(int(span[1]), int(span[2]) + 1)]
            else:
                found.append(item)
    return found


def test_the_document_names_functions() -> None:
    assert len(NAMES) > 30


@pytest.mark.parametrize("name", NAMES)
def test_every_function_named_exists(name: str) -> None:
    target = resolve(name)
    assert not isinstance(target, ModuleType), f"{name} is a module, not a function"


def test_every_numbered_equation_has_a_row() -> None:
    rows = table_equations()
    assert sorted(rows, key=PAPER_EQUATIONS.index) == PAPER_EQUATIONS
