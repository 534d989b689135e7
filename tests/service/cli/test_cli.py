"""``gsfixator plan`` prints what the API returns; bad input exits 2 with the API's problem."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.cli import commands
from service.db import migrate
from service.db.engine import create_engine
from service.plans import service as planning
from tests.service.fakes import FakePlanner, example_request

JSON = {"content-type": "application/json"}
_PER_OCCURRENCE = ("instance", "request_id")


def run_cli(
    *args: str, stdin: bytes = b"", env: dict[str, str] | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args],
        input=stdin,
        capture_output=True,
        env={**os.environ, **(env or {})},
        cwd=cwd,
        timeout=120,
        check=False,
    )


def without_occurrence(problem: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in problem.items() if k not in _PER_OCCURRENCE}


@pytest.mark.parametrize(
    "body",
    [
        b'{"patient_ref": ',
        json.dumps(example_request(mounting_case=2)).encode(),
        json.dumps(example_request(colour="red")).encode(),
        json.dumps(example_request()).encode().replace(b'"b_mm": 120', b'"b_mm": NaN'),
    ],
    ids=["invalid-json", "missing-for-case", "unknown-field", "nan"],
)
def test_bad_input_exits_2_with_the_problem_the_api_gives(
    client: TestClient, tmp_path: Path, body: bytes
) -> None:
    api = client.post("/v1/plans", content=body, headers=JSON)
    assert api.status_code in (400, 422)
    request_file = tmp_path / "request.json"
    request_file.write_bytes(body)
    result = run_cli("plan", str(request_file))
    assert result.returncode == 2
    assert result.stdout == b""
    assert b"Traceback" not in result.stderr
    assert json.loads(result.stderr) == without_occurrence(api.json())


def test_standard_input_is_read_with_a_dash(client: TestClient) -> None:
    body = json.dumps(example_request(mounting_case=3)).encode()
    result = run_cli("plan", "-", stdin=body)
    assert result.returncode == 2
    api = client.post("/v1/plans", content=body, headers=JSON).json()
    assert json.loads(result.stderr) == without_occurrence(api)


def test_a_missing_file_exits_2_without_a_traceback(tmp_path: Path) -> None:
    result = run_cli("plan", str(tmp_path / "absent.json"))
    assert result.returncode == 2
    assert b"cannot read" in result.stderr and b"Traceback" not in result.stderr


def test_invalid_settings_exit_2_naming_the_variable(tmp_path: Path) -> None:
    result = run_cli("plan", "-", env={"GSFIXATOR_MAX_STEPS": "0"})
    assert result.returncode == 2
    assert b"max_steps" in result.stderr and b"Traceback" not in result.stderr


def test_plan_prints_the_api_body_without_id_and_created_at(
    client: TestClient,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    patient_ref: str,
) -> None:
    body = json.dumps(example_request(patient_ref=patient_ref)).encode()
    api = client.post("/v1/plans", content=body, headers=JSON).json()
    monkeypatch.setattr(planning, "plan_content", FakePlanner())
    request_file = tmp_path / "request.json"
    request_file.write_bytes(body)
    assert commands.main(["plan", str(request_file)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == {k: v for k, v in api.items() if k not in ("id", "created_at")}


def test_an_unexpected_failure_exits_1_with_the_500_problem(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(planning, "plan_content", FakePlanner(RuntimeError("boom")))
    request_file = tmp_path / "request.json"
    request_file.write_text(json.dumps(example_request()))
    assert commands.main(["plan", str(request_file)]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.err)["code"] == "internal_error"
    assert "boom" not in captured.err and "Traceback" not in captured.err


def test_migrate_brings_an_empty_database_to_head(empty_database_url: str, tmp_path: Path) -> None:
    result = run_cli("migrate", env={"DATABASE_URL": empty_database_url}, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    engine = create_engine(empty_database_url, pool_size=1)
    try:
        with engine.connect() as connection:
            assert migrate.database_revision(connection) == migrate.script_head()
    finally:
        engine.dispose()


def test_migrate_of_an_unreachable_database_exits_1(tmp_path: Path) -> None:
    url = "postgresql+psycopg://nobody@127.0.0.1:1/none?connect_timeout=2"
    result = run_cli("migrate", env={"DATABASE_URL": url}, cwd=tmp_path)
    assert result.returncode == 1
    assert b"OperationalError" in result.stderr and b"Traceback" not in result.stderr


def test_help_names_the_three_commands() -> None:
    result = run_cli("--help")
    assert result.returncode == 0
    for command in (b"plan", b"serve", b"migrate"):
        assert command in result.stdout
    assert run_cli("serve", "--port", "70000").returncode == 2
    assert run_cli("serve", "--workers", "0").returncode == 2


def test_plan_of_the_real_planner_equals_the_api(
    make_client: Any, settings: Any, tmp_path: Path
) -> None:
    client = make_client(settings, real=True)
    body = json.dumps(example_request()).encode()
    api = client.post("/v1/plans", content=body, headers=JSON)
    assert api.status_code == 201, api.text
    request_file = tmp_path / "request.json"
    request_file.write_bytes(body)
    result = run_cli("plan", str(request_file))
    assert result.returncode == 0, result.stderr
    expected = {k: v for k, v in api.json().items() if k not in ("id", "created_at")}
    assert json.loads(result.stdout) == expected
