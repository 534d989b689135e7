"""Crash safety: SIGKILL a real ``gsfixator serve`` while clients are creating plans.

Five cycles on one database (an SQLite file in the SQLite pass, a fresh PostgreSQL schema in
the PostgreSQL pass), each: start the server (keys required), let four client threads POST
varied plan requests (half of them with an ``Idempotency-Key``), SIGKILL the server after a
seeded random number of acknowledged plans (so requests are in flight, being computed or being
committed), then check with the server down that ``PRAGMA integrity_check`` says ``ok``
(SQLite) and that ``gsfixator audit verify`` passes. Each restart first reads back every plan
whose 201 reached a client (byte for byte) and retries the idempotent requests that were cut
off: the retry answers the plan the first attempt committed, or a new one, or 409 while the
killed process's claim is younger than ``IN_FLIGHT_TIMEOUT`` -- never a second plan for one key.
"""

from __future__ import annotations

import http.client
import json
import random
import sqlite3
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import make_url

from service.examples import PAPER_CORRECTION
from tests.service import procs
from tests.service.fakes import example_request

SEED = 20261213
CYCLES = 5
CLIENTS = 4
#: Each cycle gets this long to reach its kill (a guard against a hang: the whole test's
#: time is printed, not asserted).
CYCLE_DEADLINE_S = 20.0


def varied_request(rng: random.Random, patient_ref: str) -> dict[str, Any]:
    """The paper's Example 1 moved a little (every body differs, every one plans)."""
    body = example_request(patient_ref=patient_ref)
    measurements = body["measurements"]
    for name, spread in (("e_x_mm", 1.0), ("e_y_mm", 1.0), ("e_z_mm", 0.5), ("beta_L_deg", 0.5)):
        measurements[name] = round(measurements[name] + rng.uniform(-spread, spread), 3)
    body["correction"] = {**PAPER_CORRECTION, "steps": rng.randint(5, 40)}
    return body


@dataclass
class Sent:
    """A POST a client sent: its body, its Idempotency-Key (or none) and what came back."""

    body: bytes
    idempotency_key: str | None
    status: int | None = None
    answer: bytes = b""
    plan_id: str | None = None


@dataclass
class Ledger:
    """What the clients know: acknowledged plans (id -> the 201 body) and cut-off requests."""

    acknowledged: dict[str, bytes] = field(default_factory=dict)
    cut_off: list[Sent] = field(default_factory=list)
    unexpected: list[str] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)
    acked_this_cycle: int = 0

    def acknowledge(self, sent: Sent) -> None:
        assert sent.plan_id is not None
        with self.lock:
            previous = self.acknowledged.setdefault(sent.plan_id, sent.answer)
            if previous != sent.answer:
                self.unexpected.append(f"plan {sent.plan_id} answered twice, differently")
            self.acked_this_cycle += 1


def post(port: int, key: str, sent: Sent, timeout: float = 30) -> None:
    headers = procs.bearer(key, Content_Type="application/json")
    if sent.idempotency_key is not None:
        headers["Idempotency-Key"] = sent.idempotency_key
    answer = procs.request(port, "POST", "/v1/plans", sent.body, headers, timeout=timeout)
    sent.status, sent.answer = answer.status, answer.body
    if answer.status == 201:
        sent.plan_id = answer.json()["id"]
        assert answer.headers["location"] == f"/v1/plans/{sent.plan_id}"


def client(
    port: int, key: str, rng: random.Random, name: str, ledger: Ledger, stop: threading.Event
) -> None:
    for i in range(10_000):  # bounded; the kill (or stop) ends it long before
        if stop.is_set():
            return
        body = json.dumps(varied_request(rng, f"MRN-crash-{name}-{i}")).encode()
        sent = Sent(body, f"crash-{uuid.UUID(int=rng.getrandbits(128))}" if i % 2 else None)
        try:
            post(port, key, sent)
        except (OSError, http.client.HTTPException):
            with ledger.lock:
                ledger.cut_off.append(sent)
            return
        if sent.status == 201:
            ledger.acknowledge(sent)
        else:
            with ledger.lock:
                ledger.unexpected.append(f"{sent.status}: {sent.answer[:300]!r}")
            return


def check_acknowledged(server: procs.ServiceProcess, key: str, ledger: Ledger) -> None:
    for plan_id, created in ledger.acknowledged.items():
        answer = server.request("GET", f"/v1/plans/{plan_id}", headers=procs.bearer(key))
        assert answer.status == 200, (plan_id, answer.status, answer.body[:300])
        assert answer.body == created, f"plan {plan_id} differs from its acknowledged 201"


def retry_cut_off(server: procs.ServiceProcess, key: str, ledger: Ledger) -> None:
    """Retry the cut-off idempotent requests: 201 (with the plan) or 409 (claim in flight)."""
    for sent in ledger.cut_off:
        if sent.idempotency_key is None:
            continue
        retry = Sent(sent.body, sent.idempotency_key)
        post(server.port, key, retry)
        assert retry.status in (201, 409), (retry.status, retry.answer[:300])
        if retry.status == 201:
            ledger.acknowledge(retry)
    ledger.cut_off.clear()


def integrity_check(database_url: str) -> None:
    url = make_url(database_url)
    if url.get_backend_name() != "sqlite":
        return
    assert url.database
    connection = sqlite3.connect(url.database, timeout=30)
    try:
        assert connection.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    finally:
        connection.close()


def audit_verifies(database_url: str, cwd: Path) -> str:
    done = procs.audit_verify(database_url, cwd=cwd)
    assert done.returncode == 0, done.stderr
    return done.stdout


def stored_plan_ids(database_url: str) -> set[str]:
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            return {row[0] for row in connection.exec_driver_sql("SELECT id FROM plans")}
    finally:
        engine.dispose()


def test_sigkill_during_concurrent_creation_loses_no_acknowledged_plan(
    empty_database_url: str, tmp_path: Path
) -> None:
    started = time.monotonic()
    url = empty_database_url
    procs.migrate(url, cwd=tmp_path)
    key = procs.create_key(url, "integration", cwd=tmp_path, name="crash test")
    rng = random.Random(SEED)
    ledger = Ledger()
    cut_total = 0
    for cycle in range(CYCLES):
        server = procs.ServiceProcess(url, log_path=tmp_path / f"serve-{cycle}.log")
        threads: list[threading.Thread] = []
        stop = threading.Event()
        try:
            server.start()
            check_acknowledged(server, key, ledger)
            retry_cut_off(server, key, ledger)
            ledger.acked_this_cycle = 0
            target = rng.randint(2, 12)
            threads = [
                threading.Thread(
                    target=client,
                    args=(server.port, key, random.Random(rng.getrandbits(64)), f"{cycle}-{n}"),
                    kwargs={"ledger": ledger, "stop": stop},
                    daemon=True,
                )
                for n in range(CLIENTS)
            ]
            for thread in threads:
                thread.start()
            deadline = time.monotonic() + CYCLE_DEADLINE_S
            while ledger.acked_this_cycle < target and not ledger.unexpected:
                assert time.monotonic() < deadline, f"cycle {cycle}: {target} plans not made"
                time.sleep(0.002)
            time.sleep(rng.uniform(0, 0.02))  # anywhere in the requests then in flight
            server.kill()
        finally:
            stop.set()
            server.stop()
            for thread in threads:
                thread.join(timeout=35)
        assert not any(thread.is_alive() for thread in threads)
        assert not ledger.unexpected, ledger.unexpected
        cut_total += len(ledger.cut_off)
        integrity_check(url)
        audit_verifies(url, tmp_path)

    with procs.ServiceProcess(url, log_path=tmp_path / "serve-last.log") as server:
        check_acknowledged(server, key, ledger)
        retry_cut_off(server, key, ledger)
        check_acknowledged(server, key, ledger)
    integrity_check(url)
    verified = audit_verifies(url, tmp_path)
    stored = stored_plan_ids(url)
    assert set(ledger.acknowledged) <= stored
    assert cut_total >= 1, "no request was in flight at any kill: the test proved nothing"
    elapsed = time.monotonic() - started
    print(
        f"crash: {CYCLES} SIGKILLs, {len(ledger.acknowledged)} acknowledged plans all intact, "
        f"{len(stored)} stored, {cut_total} requests cut off, {elapsed:.1f} s; {verified.strip()}"
    )
