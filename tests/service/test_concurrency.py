"""Concurrent writes from several service processes on one database.

Two topologies, each on the database of this pass (an SQLite file in the SQLite pass, a fresh
PostgreSQL schema of its own, dropped afterwards, in the PostgreSQL pass; an unreachable
PostgreSQL skips, or fails with ``CI=true``, as everywhere in the suite):

* ``workers``: one ``uvicorn --workers 2`` (a supervisor and two worker processes sharing the
  listening socket); both workers are checked to have served (their CPU time grew);
* ``processes``: two separate ``gsfixator serve`` processes, the clients alternating between
  them.

Eight client threads create plans (each with its own ``Idempotency-Key``), revise them, read
each other's plans (clinician), page the audit log (auditor), and, in pairs, send the *same*
``Idempotency-Key`` and body at the same moment to two different processes. Then: no 5xx and no
unexpected status anywhere; every acknowledged plan reads back byte for byte; the stored plans
are exactly the acknowledged ones (none lost, none doubled by a raced key); each raced key made
one plan; there is one ``plan.create``/``plan.revise`` 201 entry per plan; and
``gsfixator audit verify`` passes (the chain did not fork).
"""

from __future__ import annotations

import json
import random
import threading
import time
import uuid
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import sqlalchemy as sa

from service.examples import PAPER_CORRECTION
from tests.service import procs
from tests.service.fakes import example_request

SEED = 424242
CLIENTS = 8
ROUNDS = 6
#: Statuses a request of this test may get at all.
EXPECTED = {"create": {201}, "revise": {201}, "read": {200}, "audit": {200}, "race": {201, 409}}


@dataclass
class Keys:
    integration: str
    clinician: str
    auditor: str


@dataclass
class Results:
    acknowledged: dict[str, bytes] = field(default_factory=dict)
    raced: dict[str, set[str]] = field(default_factory=dict)
    statuses: Counter[tuple[str, int]] = field(default_factory=Counter)
    problems: list[str] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def note(self, kind: str, answer: procs.Answer) -> bool:
        with self.lock:
            self.statuses[(kind, answer.status)] += 1
            if answer.status not in EXPECTED[kind]:
                self.problems.append(f"{kind}: {answer.status} {answer.body[:300]!r}")
                return False
            return True

    def acknowledge(self, answer: procs.Answer) -> str:
        plan_id = str(answer.json()["id"])
        with self.lock:
            known = self.acknowledged.setdefault(plan_id, answer.body)
            if known != answer.body:
                self.problems.append(f"plan {plan_id} was answered twice, differently")
        return plan_id


def plan_body(rng: random.Random, patient_ref: str) -> bytes:
    body = example_request(patient_ref=patient_ref)
    body["measurements"]["e_x_mm"] = round(-25.9 + rng.uniform(-1, 1), 3)
    body["measurements"]["e_y_mm"] = round(-17.0 + rng.uniform(-1, 1), 3)
    body["correction"] = {**PAPER_CORRECTION, "steps": rng.randint(5, 30)}
    return json.dumps(body).encode()


def revision_body(rng: random.Random, patient_ref: str) -> bytes:
    """Measurements of a check-up after the correction: a small residual displacement."""
    body = example_request(patient_ref=patient_ref)
    residual = {"e_x_mm": 0.5, "e_y_mm": 0.5, "e_z_mm": 0.3, "beta_L_deg": 0.3, "beta_AP_deg": 0.3}
    for name, spread in residual.items():
        body["measurements"][name] = round(rng.uniform(-spread, spread), 3)
    body["measurements"]["delta_Ax_deg"] = 0
    # a residual this small changes no strut reading on most days of a longer schedule:
    # one or two adjustments
    body["correction"] = {**PAPER_CORRECTION, "steps": rng.randint(1, 2)}
    return json.dumps(body).encode()


def json_headers(key: str, idempotency_key: str) -> dict[str, str]:
    return procs.bearer(key, Content_Type="application/json", Idempotency_Key=idempotency_key)


def race_until_done(
    port: int, key: str, body: bytes, idempotency_key: str, results: Results
) -> str | None:
    """Send a raced request; after a 409 poll (bounded) until the winner's plan is answered."""
    deadline = time.monotonic() + 30
    while True:
        answer = procs.request(port, "POST", "/v1/plans", body, json_headers(key, idempotency_key))
        if not results.note("race", answer):
            return None
        if answer.status == 201:
            return results.acknowledge(answer)
        assert answer.headers.get("retry-after") == "1"
        if time.monotonic() > deadline:
            with results.lock:
                results.problems.append(f"{idempotency_key} still in flight after 30 s")
            return None
        time.sleep(0.02)


def client(
    number: int,
    ports: list[int],
    keys: Keys,
    results: Results,
    barriers: list[threading.Barrier],
    raced_keys: list[str],
) -> None:
    rng = random.Random(SEED * 100 + number)
    mine: list[str] = []
    for round_ in range(ROUNDS):
        port = ports[(number + round_) % len(ports)]
        other = ports[(number + round_ + 1) % len(ports)]
        patient = f"MRN-conc-{number}-{round_}"
        body = plan_body(rng, patient)
        answer = procs.request(
            port, "POST", "/v1/plans", body, json_headers(keys.integration, f"own-{uuid.uuid4()}")
        )
        if not results.note("create", answer):
            return
        mine.append(results.acknowledge(answer))

        # a pair of clients sends one key and body at once (to two different processes: the
        # pair's numbers differ by one, so their ``port`` does)
        pair = number // 2
        raced_key = raced_keys[pair * ROUNDS + round_]
        raced_body = plan_body(random.Random(SEED + 1000 * pair + round_), f"MRN-race-{pair}")
        barriers[pair].wait(timeout=30)
        plan_id = race_until_done(port, keys.integration, raced_body, raced_key, results)
        if plan_id is None:
            return
        with results.lock:
            results.raced.setdefault(raced_key, set()).add(plan_id)

        # a revision of one of this client's plans: a check-up finds the fracture (nearly) reduced
        parent = rng.choice(mine)
        answer = procs.request(
            other,
            "POST",
            f"/v1/plans/{parent}/revisions",
            revision_body(rng, patient_of(results, parent)),
            json_headers(keys.integration, f"rev-{uuid.uuid4()}"),
        )
        if not results.note("revise", answer):
            return
        revision = results.acknowledge(answer)
        assert json.loads(results.acknowledged[revision])["parent_id"] == parent

        # a clinician reads any acknowledged plan, an auditor pages the audit log
        with results.lock:
            some = rng.choice(sorted(results.acknowledged))
            expected = results.acknowledged[some]
        answer = procs.request(port, "GET", f"/v1/plans/{some}", None, procs.bearer(keys.clinician))
        if not results.note("read", answer):
            return
        if answer.body != expected:
            with results.lock:
                results.problems.append(f"plan {some} read back differently")
        answer = procs.request(other, "GET", "/v1/audit?limit=20", None, procs.bearer(keys.auditor))
        if not results.note("audit", answer):
            return


def patient_of(results: Results, plan_id: str) -> str:
    with results.lock:
        return str(json.loads(results.acknowledged[plan_id])["patient_ref"])


@pytest.fixture
def prepared(empty_database_url: str, tmp_path: Path) -> tuple[str, Keys]:
    procs.migrate(empty_database_url, cwd=tmp_path)
    keys = Keys(
        *(
            procs.create_key(empty_database_url, role, cwd=tmp_path, name=f"concurrency {role}")
            for role in ("integration", "clinician", "auditor")
        )
    )
    return empty_database_url, keys


@pytest.fixture
def servers(
    request: pytest.FixtureRequest, prepared: tuple[str, Keys], tmp_path: Path
) -> Iterator[list[procs.ServiceProcess]]:
    url, _ = prepared
    if request.param == "workers":
        started = [procs.ServiceProcess(url, log_path=tmp_path / "workers.log", workers=2)]
    else:
        started = [
            procs.ServiceProcess(url, log_path=tmp_path / f"serve-{n}.log") for n in range(2)
        ]
    try:
        for server in started:
            server.start()
        yield started
    finally:
        for server in started:
            server.stop()


@pytest.mark.parametrize("servers", ["workers", "processes"], indirect=True)
def test_concurrent_writes_from_several_processes(
    servers: list[procs.ServiceProcess], prepared: tuple[str, Keys], tmp_path: Path
) -> None:
    started = time.monotonic()
    url, keys = prepared
    ports = [server.port for server in servers]
    workers: list[int] = []
    if len(servers) == 1:
        assert servers[0].process is not None
        deadline = time.monotonic() + 30
        while len(workers := servers[0].worker_pids()) < 2:
            assert time.monotonic() < deadline, "uvicorn did not start two workers"
            time.sleep(0.05)
    cpu_before = {pid: procs.cpu_seconds(pid) for pid in workers}

    results = Results()
    barriers = [threading.Barrier(2) for _ in range(CLIENTS // 2)]
    raced_keys = [f"race-{uuid.uuid4()}" for _ in range(CLIENTS // 2 * ROUNDS)]
    threads = [
        threading.Thread(
            target=client,
            args=(n, ports, keys, results, barriers, raced_keys),
            daemon=True,
        )
        for n in range(CLIENTS)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert not any(thread.is_alive() for thread in threads), "a client did not finish in 120 s"
    assert not results.problems, results.problems
    assert not any(status >= 500 for _, status in results.statuses)
    assert results.statuses[("create", 201)] == CLIENTS * ROUNDS
    assert results.statuses[("revise", 201)] == CLIENTS * ROUNDS

    for pid in workers:  # the kernel gave both workers connections
        assert procs.cpu_seconds(pid) - cpu_before[pid] > 0.1, f"worker {pid} served nothing"

    for plan_id, created in results.acknowledged.items():
        answer = servers[-1].request(
            "GET", f"/v1/plans/{plan_id}", None, procs.bearer(keys.clinician)
        )
        assert (answer.status, answer.body) == (200, created), plan_id
    assert len(results.raced) == CLIENTS // 2 * ROUNDS
    assert all(len(ids) == 1 for ids in results.raced.values()), "a raced key made two plans"

    for server in servers:
        server.stop()
    stored, creations = stored_counts(url)
    assert stored == set(results.acknowledged), "stored plans differ from the acknowledged ones"
    assert creations == len(stored)
    verified = procs.audit_verify(url, cwd=tmp_path)
    assert verified.returncode == 0, verified.stderr
    print(
        f"concurrency ({len(servers)} server(s), ports {ports}, workers {workers}): "
        f"{len(stored)} plans, statuses {dict(results.statuses)}, "
        f"{time.monotonic() - started:.1f} s; {verified.stdout.strip()}"
    )


def stored_counts(url: str) -> tuple[set[str], int]:
    engine = sa.create_engine(url)
    try:
        with engine.connect() as connection:
            ids = {row[0] for row in connection.exec_driver_sql("SELECT id FROM plans")}
            creations = connection.execute(
                sa.text(
                    "SELECT count(*) FROM audit_log WHERE status = 201 "
                    "AND action IN ('plan.create', 'plan.revise')"
                )
            ).scalar_one()
    finally:
        engine.dispose()
    return ids, int(creations)
