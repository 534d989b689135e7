"""Logs carry a request id, the route template, status, duration and key id, and never the
patient reference: not from paths, queries, bodies nor exception messages."""

from __future__ import annotations

import http.client
import io
import json
import logging
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service import logging as service_logging
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer, key_maker
from tests.service.fakes import FakePlanner, example_request
from tests.service.test_uvicorn import free_port

#: A catalogue file as a hospital names one in production (the shipped figures, as a file).
HOSPITAL_CATALOGUE = Path(
    str(Path(__file__).resolve().parents[2] / "gsfixator_core" / "data" / "generic_struts.json")
)


@pytest.fixture
def captured() -> Iterator[Callable[[Settings], io.StringIO]]:
    """``capture(settings)``: the process's logs, formatted as the service formats them.

    The test client's own loggers (it logs the URLs it requests) are quieted: they are the
    client's, not the service's."""
    root = logging.getLogger()
    level = root.level
    handlers: list[logging.Handler] = []
    clients = [logging.getLogger(name) for name in ("httpx", "httpx2", "httpcore")]
    client_levels = [client.level for client in clients]
    for client in clients:
        client.setLevel(logging.WARNING)

    def capture(settings: Settings) -> io.StringIO:
        stream = io.StringIO()
        handlers.append(service_logging.configure(settings, stream=stream))
        return stream

    yield capture
    for handler in handlers:
        root.removeHandler(handler)
    root.setLevel(level)
    for client, client_level in zip(clients, client_levels, strict=True):
        client.setLevel(client_level)


#: What :func:`exercise` sends, as the access log must name it.
EXERCISED = [
    ("POST", "/v1/plans", 201),
    ("GET", "/v1/plans", 200),
    ("GET", "/v1/plans/{plan_id}", 200),
    ("GET", "/v1/plans/{plan_id}", 404),
    ("POST", "/v1/plans", 422),
    ("GET", "(unmatched)", 404),
]


def exercise(
    client: TestClient, patient_ref: str, writer: dict[str, str], reader: dict[str, str]
) -> list[str]:
    """Create, list, get; and the ways a patient reference could sneak into a log. Returns
    the request ids answered, in the order of :data:`EXERCISED`."""
    created = client.post(
        "/v1/plans", json=example_request(patient_ref=patient_ref), headers=writer
    )
    assert created.status_code == 201, created.text
    responses = [
        created,
        client.get("/v1/plans", params={"patient_ref": patient_ref}, headers=reader),
        client.get(created.headers["location"], headers=reader),
        client.get(f"/v1/plans/{patient_ref}", headers=reader),  # 404, the ref in the path
        client.post(  # 422, the ref in the body of a refused request
            "/v1/plans",
            json={**example_request(patient_ref=patient_ref), "colour": patient_ref},
            headers=writer,
        ),
        client.get(f"/v2/{patient_ref}?patient_ref={patient_ref}"),  # no such route
    ]
    assert [r.status_code for r in responses] == [status for _, _, status in EXERCISED]
    return [response.headers["x-request-id"] for response in responses]


def test_production_logs_are_json_lines_without_the_patient(
    make_client: Callable[..., TestClient],
    database_url: str,
    tmp_path: Path,
    make_key: KeyMaker,
    captured: Callable[[Settings], io.StringIO],
    patient_ref: str,
) -> None:
    settings = Settings(
        database_url=database_url,
        data_dir=tmp_path,
        env="production",
        auth="on",
        strut_catalogue=HOSPITAL_CATALOGUE,
    )
    stream = captured(settings)
    client = make_client(settings)
    integration, clinician = make_key("integration"), make_key("clinician")
    request_ids = exercise(client, patient_ref, bearer(integration), bearer(clinician))
    text = stream.getvalue()
    assert patient_ref not in text
    lines = [json.loads(line) for line in text.splitlines()]  # every line is JSON
    access = [line for line in lines if line["logger"] == "service.access"][-len(EXERCISED) :]
    assert [line["request_id"] for line in access] == request_ids
    assert [(line["method"], line["path"], line["status"]) for line in access] == EXERCISED
    writer, reader = integration.split("_")[1], clinician.split("_")[1]
    assert [line["key_id"] for line in access] == [writer, reader, reader, reader, writer, None]
    assert all(isinstance(line["duration_ms"], float) for line in access)
    assert all(set(line) >= {"time", "level", "message", "request_id"} for line in lines)


def test_development_logs_are_readable_without_the_patient(
    client: TestClient,
    settings: Settings,
    captured: Callable[[Settings], io.StringIO],
    patient_ref: str,
) -> None:
    stream = captured(settings)
    request_ids = exercise(client, patient_ref, {}, {})
    text = stream.getvalue()
    assert patient_ref not in text
    access = [line for line in text.splitlines() if " service.access " in line]
    assert len(access) >= len(request_ids)
    for request_id, line in zip(request_ids, access[-len(request_ids) :], strict=True):
        assert f"[{request_id}]" in line
    assert "GET /v1/plans 200" in text and "GET /v1/plans/{plan_id} 404" in text


def test_an_exception_is_logged_without_its_message(
    make_client: Callable[..., TestClient],
    settings: Settings,
    captured: Callable[[Settings], io.StringIO],
    patient_ref: str,
) -> None:
    stream = captured(settings)
    client = make_client(settings, planner=FakePlanner(RuntimeError(f"bad input {patient_ref}")))
    response = client.post(
        "/v1/plans", json=example_request(patient_ref=patient_ref), headers={"X-Request-ID": "r-9"}
    )
    assert response.status_code == 500
    text = stream.getvalue()
    server_id = response.headers["x-request-id"]
    assert "builtins.RuntimeError at" in text and f"[{server_id} client=r-9]" in text
    assert patient_ref not in text


@pytest.mark.parametrize("workers", [1, 2])
def test_a_real_server_in_production_logs_no_patient(
    database_url: str, tmp_path: Path, patient_ref: str, workers: int
) -> None:
    """Every line is JSON, whichever process wrote it (with --workers, uvicorn's workers are
    fresh processes that configure their own logs)."""
    make, close = key_maker(database_url)
    integration, clinician = bearer(make("integration")), bearer(make("clinician"))
    close()
    port = free_port()
    log_path = tmp_path / "server.log"
    env = {
        **os.environ,
        "DATABASE_URL": database_url,
        "GSFIXATOR_ENV": "production",
        "GSFIXATOR_AUTH": "on",
        "GSFIXATOR_STRUT_CATALOGUE": str(HOSPITAL_CATALOGUE),
    }
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "service.cli",
                "serve",
                "--port",
                str(port),
                "--workers",
                str(workers),
            ],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=tmp_path,
        )
        try:
            wait_for(port, process, log_path)
            body = json.dumps(example_request(patient_ref=patient_ref)).encode()
            status, headers, created = request(
                port, "POST", "/v1/plans", body, {**integration, "Content-Type": "application/json"}
            )
            assert status == 201, created
            assert (
                request(port, "GET", f"/v1/plans?patient_ref={patient_ref}", None, clinician)[0]
                == 200
            )
            assert request(port, "GET", headers["location"], None, clinician)[0] == 200
        finally:
            process.terminate()
            process.wait(timeout=15)
    text = log_path.read_text()
    assert patient_ref not in text
    lines = [json.loads(line) for line in text.splitlines() if line.strip()]
    paths = [line.get("path") for line in lines if line["logger"] == "service.access"]
    assert paths[-3:] == ["/v1/plans", "/v1/plans", "/v1/plans/{plan_id}"]
    assert not [line for line in lines if line["logger"] == "uvicorn.access"]
    started = [line for line in lines if "serving: env=production" in line["message"]]
    assert len(started) == workers, lines


def request(
    port: int, method: str, path: str, body: bytes | None, headers: dict[str, str]
) -> tuple[int, dict[str, str], bytes]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        connection.request(method, path, body=body, headers=headers)
        response = connection.getresponse()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, response.read()
    finally:
        connection.close()


def wait_for(port: int, process: subprocess.Popen[bytes], log_path: Path) -> None:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if process.poll() is not None:
            pytest.fail(f"the server exited: {log_path.read_text()}")
        try:
            if request(port, "GET", "/livez", None, {})[0] == 200:
                return
        except OSError:
            time.sleep(0.1)
    pytest.fail("the server did not answer /livez within 30 s")
