"""The service as it is run: ``gsfixator serve`` (uvicorn) on a free local port."""

from __future__ import annotations

import http.client
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.service.fakes import example_request


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class Server:
    def __init__(self, port: int) -> None:
        self.port = port

    def request(
        self,
        method: str,
        path: str,
        body: bytes | None = None,
        headers: dict[str, str] | None = None,
    ) -> tuple[int, dict[str, str], bytes]:
        connection = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        try:
            connection.request(method, path, body=body, headers=headers or {})
            response = connection.getresponse()
            return (
                response.status,
                {k.lower(): v for k, v in response.getheaders()},
                response.read(),
            )
        finally:
            connection.close()


@pytest.fixture
def server(database_url: str, tmp_path: Path) -> Iterator[Server]:
    port = free_port()
    log = (tmp_path / "uvicorn.log").open("wb")
    process = subprocess.Popen(
        [sys.executable, "-m", "service.cli", "serve", "--host", "127.0.0.1", "--port", str(port)],
        env={**os.environ, "DATABASE_URL": database_url, "GSFIXATOR_MAX_BODY_BYTES": "4096"},
        stdout=log,
        stderr=subprocess.STDOUT,
        cwd=tmp_path,
    )
    try:
        deadline = time.monotonic() + 30
        while True:
            if process.poll() is not None:
                pytest.fail(f"uvicorn exited: {(tmp_path / 'uvicorn.log').read_text()}")
            try:
                status, _, _ = Server(port).request("GET", "/livez")
                if status == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("uvicorn did not answer /livez within 30 s")
            time.sleep(0.1)
        yield Server(port)
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)
        log.close()


def test_live_ready_and_a_404_problem(server: Server) -> None:
    status, headers, body = server.request("GET", "/livez")
    assert status == 200 and json.loads(body)["status"] == "ok"
    assert len(headers["x-request-id"]) == 32
    status, _, body = server.request("GET", "/readyz")
    assert status == 200, body
    status, headers, body = server.request(
        "GET", "/v1/plans/3f1d1c9e-0000-4000-8000-000000000000", headers={"X-Request-ID": "t-404"}
    )
    assert status == 404
    assert headers["content-type"] == "application/problem+json"
    problem: dict[str, Any] = json.loads(body)
    assert problem["code"] == "plan_not_found"
    assert problem["request_id"] == headers["x-request-id"] != "t-404"  # the server's own


def test_a_chunked_body_over_the_limit_is_413(server: Server) -> None:
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=30)
    try:
        connection.putrequest("POST", "/v1/plans")
        connection.putheader("Content-Type", "application/json")
        connection.putheader("Transfer-Encoding", "chunked")
        connection.endheaders()
        for _ in range(10):
            chunk = b" " * 1000
            connection.send(b"%x\r\n%s\r\n" % (len(chunk), chunk))
        connection.send(b"0\r\n\r\n")
        response = connection.getresponse()
        assert response.status == 413
        assert json.loads(response.read())["code"] == "body_too_large"
    finally:
        connection.close()


def test_a_validation_problem_over_the_wire(server: Server) -> None:
    body = json.dumps(example_request(mounting_case=2)).encode()
    status, headers, answer = server.request(
        "POST", "/v1/plans", body, {"Content-Type": "application/json"}
    )
    assert status == 422
    assert json.loads(answer)["errors"][0]["pointer"] == "/measurements/h_0_mm"


def test_a_plan_is_created_and_read_back_over_the_wire(server: Server) -> None:
    body = json.dumps(example_request()).encode()
    status, headers, created = server.request(
        "POST", "/v1/plans", body, {"Content-Type": "application/json"}
    )
    assert status == 201, created
    status, _, fetched = server.request("GET", headers["location"])
    assert status == 200 and fetched == created
