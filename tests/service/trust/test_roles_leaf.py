"""The roles are a leaf: ``service/roles.py`` imports nothing of the service, so the storage
models, the key schemas and the authentication package name them without importing each
other."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def _imported(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def test_roles_import_nothing_of_the_service() -> None:
    imported = _imported(ROOT / "service" / "roles.py")
    assert "typing" in imported  # the walker saw the module's imports
    assert not [name for name in imported if name.split(".")[0] == "service"]


def test_storage_and_key_schemas_reach_no_authentication_module() -> None:
    for module in ("db/models.py", "keys/schemas.py"):
        imported = _imported(ROOT / "service" / module)
        assert "service.roles" in imported, module
        assert not [
            name for name in imported if name.startswith(("service.trust", "service.auth"))
        ], module
