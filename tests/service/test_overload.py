"""Overload is answered, not queued: a real uvicorn flooded with more plans than it holds.

One ``gsfixator serve`` process that holds at most ``LIMIT`` planning requests
(``GSFIXATOR_MAX_PLANS_IN_FLIGHT``) gets ``CLIENTS`` plan requests at the same moment, several
rounds, each client sending its next when the last is answered (bounded concurrency), while
another thread keeps asking ``/livez``, ``/readyz`` and a stored plan. Then: every plan answer
is 201 or 503; the 503s are the ``overloaded`` problem with ``Retry-After``; with more clients
than slots some were refused and some planned; the cheap requests were all answered 200; every
201 reads back byte for byte, the stored plans are exactly the acknowledged ones (a refused
request left nothing) and each has its one ``plan.create`` 201 audit entry; ``gsfixator audit
verify`` passes.
"""

from __future__ import annotations

import json
import threading
from collections import Counter
from pathlib import Path

import sqlalchemy as sa

from tests.service import procs
from tests.service.fakes import example_request

#: Plans the process holds at once, and the clients sending at the same moment (more).
LIMIT = 2
CLIENTS = 8
ROUNDS = 3


def test_a_flood_of_plans_is_answered_201_or_503_and_nothing_is_half_written(
    empty_database_url: str, tmp_path: Path
) -> None:
    url = empty_database_url
    procs.migrate(url, cwd=tmp_path)
    integration = procs.create_key(url, "integration", cwd=tmp_path, name="overload")
    clinician = procs.create_key(url, "clinician", cwd=tmp_path, name="overload reader")
    server = procs.ServiceProcess(
        url, log_path=tmp_path / "serve.log", GSFIXATOR_MAX_PLANS_IN_FLIGHT=str(LIMIT)
    )
    post_headers = procs.bearer(integration, content_type="application/json")
    answers: list[procs.Answer] = []
    cheap: Counter[tuple[str, int]] = Counter()
    lock = threading.Lock()
    barrier = threading.Barrier(CLIENTS)
    flooding = threading.Event()

    def body(n: int, r: int) -> bytes:
        b = example_request(patient_ref=f"MRN-overload-{n}-{r}")
        b["measurements"]["e_x_mm"] = round(-25.9 + n / 100 + r / 1000, 3)
        return json.dumps(b).encode()

    def client(n: int) -> None:
        for r in range(ROUNDS):
            barrier.wait(timeout=60)  # all at the same moment: more than LIMIT in flight
            answer = server.request("POST", "/v1/plans", body(n, r), post_headers)
            with lock:
                answers.append(answer)

    with server:
        seeded = server.request("POST", "/v1/plans", body(-1, 0), post_headers)
        assert seeded.status == 201, seeded.body[:300]
        seeded_id = seeded.json()["id"]

        def cheap_requests() -> None:
            while not flooding.is_set():
                for path, key in (
                    ("/livez", None),
                    ("/readyz", None),
                    (f"/v1/plans/{seeded_id}", clinician),
                ):
                    headers = procs.bearer(key) if key else {}
                    answer = server.request("GET", path, None, headers)
                    with lock:
                        cheap[(path, answer.status)] += 1

        threads = [threading.Thread(target=client, args=(n,), daemon=True) for n in range(CLIENTS)]
        watcher = threading.Thread(target=cheap_requests, daemon=True)
        watcher.start()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(timeout=120)
        flooding.set()
        watcher.join(timeout=60)
        assert not any(t.is_alive() for t in [*threads, watcher]), "a client did not finish"

        statuses = Counter(a.status for a in answers)
        assert set(statuses) <= {201, 503}, statuses
        assert statuses[201] >= 1 and statuses[503] >= 1, statuses
        for answer in answers:
            if answer.status == 503:
                problem = answer.json()
                assert answer.headers["content-type"].startswith("application/problem+json")
                assert problem["code"] == "overloaded", problem
                assert problem["values"]["plans_in_flight_limit"] == LIMIT
                assert int(answer.headers["retry-after"]) >= 1
        assert cheap and all(status == 200 for _, status in cheap), cheap

        acknowledged = {a.json()["id"]: a.body for a in answers if a.status == 201}
        acknowledged[seeded_id] = seeded.body
        for plan_id, created in acknowledged.items():
            read = server.request("GET", f"/v1/plans/{plan_id}", None, procs.bearer(clinician))
            assert (read.status, read.body) == (200, created), plan_id

    engine = sa.create_engine(url)
    try:
        with engine.connect() as connection:
            stored = {row[0] for row in connection.exec_driver_sql("SELECT id FROM plans")}
            created = connection.execute(
                sa.text(
                    "SELECT plan_id FROM audit_log WHERE status = 201 AND action = 'plan.create'"
                )
            ).scalars()
            audited = Counter(created)
    finally:
        engine.dispose()
    assert stored == set(acknowledged), "stored plans differ from the acknowledged ones"
    assert audited == Counter(set(acknowledged)), "a plan without its one plan.create entry"
    verified = procs.audit_verify(url, cwd=tmp_path)
    assert verified.returncode == 0, verified.stderr
    print(f"overload: plans {dict(statuses)}, cheap requests {dict(cheap)}")
