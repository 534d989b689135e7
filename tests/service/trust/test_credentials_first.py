"""Credentials first, and what a refusal costs: a request without a valid key is refused before
its body is read, parsed or hashed; bad keys are limited per client address and their
refusals aggregated in the audit log; the log's request hashes are keyed with the server's
secret; the server draws every request id.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from service import body_checks
from service.audit import service as audit
from service.auth.canonical import canonical_json, sha256_hex
from service.db.models import AuditRow
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer
from tests.service.fakes import example_request

JSON = {"content-type": "application/json"}
#: A key of the right shape that no database holds.
UNKNOWN_KEY = "gsfx_000000000000_" + "A" * 43
SECRET = "s" * 40


def _big_body() -> bytes:
    """A body just under 1 MiB: an object of 55,000 keys (what the review sent)."""
    body = json.dumps({f"k{i}": i for i in range(55_000)}).encode()
    assert 700_000 < len(body) < 1024 * 1024
    return body


@pytest.fixture
def parses(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the bodies the JSON body check parses (their lengths)."""
    seen: list[int] = []
    real = body_checks.parse_json

    def counted(raw: bytes) -> Any:
        seen.append(len(raw))
        return real(raw)

    monkeypatch.setattr(body_checks, "parse_json", counted)
    return seen


def _settings(database_url: str, tmp_path: Path, failures_per_minute: int) -> Settings:
    return Settings(
        database_url=database_url,
        data_dir=tmp_path,
        auth="on",
        audit_secret=SECRET,
        auth_failures_per_minute=failures_per_minute,
    )


@pytest.fixture
def keyed(make_client: Callable[..., TestClient], database_url: str, tmp_path: Path) -> TestClient:
    """A client of the app with keys on and the test's secret."""
    return make_client(_settings(database_url, tmp_path, 100))


def _entries_after(database_url: str, seq: int) -> list[Any]:
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            return list(
                connection.execute(
                    sa.select(AuditRow.__table__).where(AuditRow.seq > seq).order_by(AuditRow.seq)
                )
            )
    finally:
        engine.dispose()


def _head(database_url: str) -> int:
    entries = _entries_after(database_url, 0)
    return int(entries[-1].seq) if entries else 0


@pytest.mark.parametrize("key", [None, UNKNOWN_KEY], ids=["no key", "unknown key"])
def test_a_body_without_a_valid_key_is_never_parsed(
    keyed: TestClient, parses: list[int], key: str | None
) -> None:
    headers = {**JSON, **(bearer(key) if key else {})}
    for body, extra in (
        (_big_body(), {}),
        (b"not json", {}),
        (b"[" * 100 + b"]" * 100, {}),
        (b'{"a": 1}', {"content-type": "text/plain"}),
    ):
        answer = keyed.post("/v1/plans", content=body, headers={**headers, **extra})
        assert answer.status_code == 401, answer.text
        assert answer.headers["www-authenticate"].startswith("Bearer")
    assert parses == []


def test_with_a_valid_key_the_body_is_parsed_once_and_its_shape_refused(
    keyed: TestClient, parses: list[int], make_key: KeyMaker
) -> None:
    headers = {**JSON, **bearer(make_key("integration"))}
    assert keyed.post("/v1/plans", content=b"not json", headers=headers).status_code == 400
    text_plain = {**headers, "content-type": "text/plain"}
    assert keyed.post("/v1/plans", content=b"{}", headers=text_plain).status_code == 415
    created = keyed.post("/v1/plans", content=json.dumps(example_request()), headers=headers)
    assert created.status_code == 201, created.text
    assert parses == [len(b"not json"), len(json.dumps(example_request()))]


def test_bad_keys_are_limited_per_address_and_their_refusals_aggregated(
    make_client: Callable[..., TestClient], database_url: str, tmp_path: Path, make_key: KeyMaker
) -> None:
    keyed = make_client(_settings(database_url, tmp_path, 3))
    before = _head(database_url)
    statuses = [
        keyed.get("/v1/plans", params={"patient_ref": "X"}, headers=bearer(UNKNOWN_KEY))
        for _ in range(6)
    ]
    assert [s.status_code for s in statuses] == [401, 401, 401, 429, 429, 429]
    assert int(statuses[-1].headers["retry-after"]) >= 1
    # a valid key is refused too while the address is over the limit: nothing is looked up
    good = keyed.get(
        "/v1/plans", params={"patient_ref": "X"}, headers=bearer(make_key("clinician"))
    )
    assert good.status_code == 429
    # one entry per kind of refusal so far, not one per request
    entries = [e for e in _entries_after(database_url, before) if e.action == "plan.list"]
    assert [(e.status, e.refusals) for e in entries] == [(401, 1), (429, 1)]
    # the rest are written when the service stops: every refusal is counted once
    keyed.__exit__(None, None, None)
    entries = [e for e in _entries_after(database_url, before) if e.action == "plan.list"]
    assert sum(e.refusals for e in entries if e.status == 401) == 3
    assert sum(e.refusals for e in entries if e.status == 429) == 4
    # each entry's hash covers its count (the database is shared: only these are checked)
    for entry in _entries_after(database_url, before):
        fields = dict(entry._mapping)
        assert audit.entry_hash(fields) == entry.hash, entry.seq
        if entry.refusals is not None:
            assert audit.entry_hash({**fields, "refusals": entry.refusals + 1}) != entry.hash


def test_the_log_cannot_confirm_a_patient_but_the_secret_can(
    keyed: TestClient, database_url: str, make_key: KeyMaker
) -> None:
    patient = f"MRN-{uuid.uuid4().hex[:6]}"
    before = _head(database_url)
    listed = keyed.get(
        "/v1/plans", params={"patient_ref": patient}, headers=bearer(make_key("clinician"))
    )
    assert listed.status_code == 200
    (entry,) = [e for e in _entries_after(database_url, before) if e.action == "plan.list"]
    canonical = canonical_json(
        {"method": "GET", "path": "/v1/plans", "query": [["patient_ref", patient]], "body": None}
    )
    # the guess an auditor would hash: it does not match, whatever the guess
    assert entry.request_sha256 != sha256_hex(canonical)
    # whoever holds the server's secret confirms the request from the entry alone
    assert entry.request_sha256 == hmac.new(SECRET.encode(), canonical, hashlib.sha256).hexdigest()


def test_the_server_draws_every_request_id_and_keeps_the_clients_beside_it(
    keyed: TestClient, database_url: str, make_key: KeyMaker
) -> None:
    key = bearer(make_key("clinician"))
    before = _head(database_url)
    answers = [
        keyed.get("/v1/plans", params={"patient_ref": "X"}, headers={**key, "X-Request-ID": "same"})
        for _ in range(2)
    ]
    entries = [e for e in _entries_after(database_url, before) if e.action == "plan.list"]
    assert [e.request_id for e in entries] == [a.headers["x-request-id"] for a in answers]
    assert len({e.request_id for e in entries}) == 2
    assert [e.client_request_id for e in entries] == ["same", "same"]
