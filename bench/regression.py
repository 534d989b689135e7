"""Behaviour regression between two versions of the source tree, through the HTTP API only.

Runs one fixed, seeded set of requests (the paper's examples, random frames of all three
mounting cases on 3-3 and 6-6 frames, every calendar and trajectory option, structures at
risk, strut changes, revisions, refusals, forward and inverse kinematics) against the app of
each tree, in a subprocess whose import path is that tree, and compares what comes back: the
stored plan documents, their JSON and CSV schedules, the problems of refused requests and the
OpenAPI schema. Ids and timestamps are replaced by placeholders; everything else must be equal
to the character.

    python bench/regression.py --base REV        # REV (checked out in a temporary worktree)
                                                 # against the working tree
    python bench/regression.py --base REV --out DIR   # also keep both captures
    python bench/regression.py --base REV --tolerance 1e-9   # numbers equal within 1e-9

With ``--tolerance``, records that differ are compared again value by value (JSON documents
parsed, CSV schedules split into cells): every number within the tolerance (absolute, in the
unit of its field), everything else equal; the largest difference of each field is printed.

Exit status 0 when identical (or equal within the tolerance), 1 with a summary of the
differences otherwise. The capture only
uses ``service.app.create_app``, ``service.settings.Settings`` and the ``gsfixator migrate``
command, so it runs on any version of the tree that has them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

CAPTURE = Path(__file__).with_name("regression_capture.py")


def capture(tree: Path, out: Path, workdir: Path) -> list[dict[str, Any]]:
    """Run the request set against the app of ``tree``; the records it answered."""
    db = workdir / f"{tree.name}.sqlite3"
    db_url = f"sqlite+pysqlite:///{db}"
    env = {
        **os.environ,
        "PYTHONPATH": str(tree),
        "DATABASE_URL": db_url,
        "GSFIXATOR_AUTH": "off",
        "GSFIXATOR_LOG_LEVEL": "error",
    }
    env.pop("GSFIXATOR_ENV", None)
    migrate = (
        "import sys; sys.argv = ['gsfixator', 'migrate']; from service.cli import main; main()"
    )
    subprocess.run([sys.executable, "-c", migrate], cwd=tree, env=env, check=True)
    subprocess.run([sys.executable, str(CAPTURE), str(out), db_url], cwd=tree, env=env, check=True)
    records: list[dict[str, Any]] = json.loads(out.read_text())
    return records


def _parsed(value: Any) -> Any:
    """A captured value as data: JSON text parsed, CSV text split into rows of cells."""
    if not isinstance(value, str):
        return value
    try:
        return json.loads(value)
    except ValueError:
        pass
    if "\n" in value and "," in value:
        return [line.split(",") for line in value.splitlines()]
    return value


def _number(value: Any) -> float | None:
    """``value`` as a number (a CSV cell included), or ``None``."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _differences(a: Any, b: Any, path: str, out: dict[str, float | str]) -> None:
    """Record in ``out`` each field path where ``a`` and ``b`` differ: the largest numeric
    difference there, or ``"not equal"``."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            _differences(a.get(key), b.get(key), f"{path}/{key}", out)
        return
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for x, y in zip(a, b, strict=True):
            _differences(x, y, f"{path}[]", out)
        return
    if a == b:
        return
    x, y = _number(a), _number(b)
    if x is not None and y is not None:
        previous = out.get(path, 0.0)
        if isinstance(previous, float):
            out[path] = max(previous, abs(x - y))
        return
    out[path] = "not equal"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the git revision to compare against")
    parser.add_argument("--out", type=Path, help="keep both captures in this directory")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=None,
        help="compare differing records value by value, numbers within this (absolute)",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        base_tree = work / "base"
        subprocess.run(
            [
                "git",
                "-C",
                str(REPO),
                "worktree",
                "add",
                "--detach",
                "-q",
                str(base_tree),
                args.base,
            ],
            check=True,
        )
        try:
            base = capture(base_tree, work / "base.json", work)
            head = capture(REPO, work / "head.json", work)
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(base_tree)],
                check=False,
            )
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / "base.json").write_text(json.dumps(base, indent=1))
            (args.out / "head.json").write_text(json.dumps(head, indent=1))
    plans = [r for r in base if r.get("kind") == "plan" and r["status"] == 201]
    revisions = [r for r in base if r.get("kind") == "revision" and r["status"] == 201]
    refused = [r for r in base if "problem" in r]
    changes = sum(
        1 for r in plans + revisions if '"strut_changes":[{' in r["document"].replace(" ", "")
    )
    print(
        f"requests: {len(base)} records; {len(plans)} plans and {len(revisions)} revisions "
        f"stored ({changes} with strut changes), {len(refused)} refused, "
        f"{sum(1 for r in base if r['name'].startswith(('forward', 'inverse')))} kinematics"
    )
    differ = []
    if len(base) != len(head):
        differ.append(f"record counts differ: {len(base)} against {len(head)}")
    for a, b in zip(base, head, strict=False):
        if a != b:
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            differ.append(f"{a['name']}: {', '.join(keys)} differ")
    if differ and args.tolerance is not None and len(base) == len(head):
        fields: dict[str, float | str] = {}
        for a, b in zip(base, head, strict=True):
            for key in sorted(set(a) | set(b)):
                if a.get(key) != b.get(key):
                    _differences(_parsed(a.get(key)), _parsed(b.get(key)), key, fields)
        beyond = {k: v for k, v in fields.items() if isinstance(v, str) or v > args.tolerance}
        print(f"{len(differ)} records differ; the largest difference of each field:")
        for key, value in sorted(fields.items()):
            print(f"  {key}: {value if isinstance(value, str) else f'{value:.3g}'}")
        if beyond:
            print(f"DIFFERENT beyond {args.tolerance:g}: {', '.join(sorted(beyond))}")
            return 1
        print(f"equal within {args.tolerance:g}: every other value identical")
        return 0
    if differ:
        print(f"DIFFERENT: {len(differ)} records")
        for line in differ[:40]:
            print("  " + line)
        return 1
    print("identical: every plan document, schedule, problem and the OpenAPI schema")
    return 0


if __name__ == "__main__":
    sys.exit(main())
