"""Security of the pages: the session cookie, CSRF, revocation, ownership, a role x page matrix
over every page of the app (as ``tests/service/trust/test_auth.py`` does for the API), the
audit entries of page reads, and no patient reference in the logs.

The planning here is the fake planner's (``tests/service/fakes.py``): these tests are about
who may do what, not about the plans.
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
import uuid
from collections.abc import Callable, Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi.routing import iter_route_contexts
from fastapi.testclient import TestClient

from service.app import create_app
from service.audit import verification
from service.db.engine import Database
from service.db.models import AuditRow, WebSessionRow
from service.sessions import service as sessions
from service.settings import Settings
from service.web import csrf
from tests.service.conftest import KeyMaker, bearer, key_maker
from tests.service.fakes import example_request
from tests.web.conftest import csrf_of, revoke, signed_in

ROLES = ("integration", "clinician", "auditor", "admin")

#: Who may open what. A new page must be added here (test_every_page_is_in_the_matrix).
EXPECTED: dict[tuple[str, str], frozenset[str]] = {
    ("GET", "/app/plans/new"): frozenset({"integration", "clinician"}),
    ("POST", "/app/plans/new"): frozenset({"integration", "clinician"}),
    ("GET", "/app/radiographs/new"): frozenset({"integration", "clinician"}),
    ("POST", "/app/radiographs/upload"): frozenset({"integration", "clinician"}),
    ("GET", "/app/radiographs/{radiograph_id}/image.png"): frozenset({"integration", "clinician"}),
    ("POST", "/app/radiographs/measure"): frozenset({"integration", "clinician"}),
    ("POST", "/app/radiographs/plan"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}/revise"): frozenset({"integration", "clinician"}),
    ("POST", "/app/plans/{plan_id}/revise"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}/compare/{other_id}"): frozenset({"integration", "clinician"}),
    ("GET", "/app/compare"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}/prescription.pdf"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}/prescription.html"): frozenset({"integration", "clinician"}),
    # check-ups: recorded as POST /v1/plans/{id}/checkups, read as a plan
    ("GET", "/app/plans/{plan_id}/checkups/new"): frozenset({"integration", "clinician"}),
    ("POST", "/app/plans/{plan_id}/checkups/new"): frozenset({"integration", "clinician"}),
    ("GET", "/app/plans/{plan_id}/checkups/{checkup_id}"): frozenset({"integration", "clinician"}),
    ("GET", "/app/audit"): frozenset({"auditor"}),
    ("GET", "/app/keys"): frozenset({"admin"}),
    ("POST", "/app/keys"): frozenset({"admin"}),
    ("POST", "/app/keys/{key_id}/revoke"): frozenset({"admin"}),
    ("POST", "/app/keys/{key_id}/rotate"): frozenset({"admin"}),
    ("POST", "/app/sign-out"): frozenset(ROLES),
}
#: Open without a session: the start page (it signs in) and the sign-in form's post.
OPEN = frozenset({("GET", "/app/"), ("POST", "/app/sign-in")})


def page_operations() -> list[tuple[str, str]]:
    settings = Settings(database_url="sqlite:////nonexistent/x.sqlite3", env="development")
    found = set()
    for route in iter_route_contexts(create_app(settings).routes):
        for method in route.methods or ():
            if method != "HEAD" and str(route.path).startswith("/app/"):
                found.add((method, str(route.path)))
    return sorted(found)


PAGES = page_operations()
PROTECTED = [operation for operation in PAGES if operation not in OPEN]


def fill(path: str) -> str:
    return path.format(
        plan_id=uuid.uuid4(),
        other_id=uuid.uuid4(),
        checkup_id=uuid.uuid4(),
        key_id="0" * 12,
        radiograph_id=uuid.uuid4(),
    )


@pytest.fixture(scope="module")
def role_keys(database_url: str) -> Iterator[dict[str, str]]:
    make, close = key_maker(database_url)
    yield {role: make(role, f"web {role}") for role in ROLES}
    close()


@pytest.fixture
def sessions_by_role(
    page_client: Callable[..., TestClient], role_keys: dict[str, str]
) -> dict[str, TestClient]:
    return {role: signed_in(page_client(), key) for role, key in role_keys.items()}


def send(client: TestClient, method: str, path: str, token: str | None = None) -> Any:
    if method == "GET":
        return client.get(fill(path), follow_redirects=False)
    data = {} if token is None else {"csrf_token": token}
    return client.post(fill(path), data=data, follow_redirects=False)


def session_token(client: TestClient) -> str:
    token = client.cookies.get(sessions.COOKIE)
    assert token
    return token


def test_every_page_is_in_the_matrix() -> None:
    pages = set(PAGES)
    unknown = pages - set(EXPECTED) - OPEN
    assert not unknown, f"pages missing from the matrix of test_security.py: {sorted(unknown)}"
    assert set(EXPECTED) <= pages and OPEN <= pages
    assert len(PROTECTED) == len(EXPECTED) >= 17


@pytest.mark.parametrize(("method", "path"), PROTECTED, ids=[f"{m} {p}" for m, p in PROTECTED])
def test_role_matrix(
    page_client: Callable[..., TestClient],
    sessions_by_role: dict[str, TestClient],
    method: str,
    path: str,
) -> None:
    allowed = EXPECTED[(method, path)]
    nobody = send(page_client(), method, path)
    assert nobody.status_code in (401, 403), nobody.text  # a post without a session has no token
    if method == "GET":
        assert nobody.status_code == 401 and 'name="api_key"' in nobody.text
    for role in ROLES:
        client = sessions_by_role[role]
        answer = send(client, method, path, csrf.token_for(session_token(client)))
        if role in allowed:
            assert answer.status_code not in (401, 403), (role, answer.status_code)
        else:
            assert answer.status_code == 403, (role, answer.status_code)
            assert f"A key of role {role} may not open this page" in answer.text


def test_the_pages_are_not_in_the_openapi(page_client: Callable[..., TestClient]) -> None:
    paths = page_client().get("/openapi.json").json()["paths"]
    assert not [path for path in paths if path.startswith("/app")]


def test_the_session_cookie_is_httponly_strict_and_expires(
    page_client: Callable[..., TestClient], database_url: str, tmp_path: Any, make_key: KeyMaker
) -> None:
    client = page_client(
        settings=Settings(database_url=database_url, data_dir=tmp_path, auth="on", session_hours=3)
    )
    page = client.get("/app/")
    answer = client.post(
        "/app/sign-in",
        data={"csrf_token": csrf_of(page.text), "api_key": make_key("clinician")},
        follow_redirects=False,
    )
    assert answer.status_code == 303 and answer.headers["location"] == "/app/"
    cookie = next(c for c in answer.headers.get_list("set-cookie") if c.startswith("gsfx_session="))
    flags = [part.strip().lower() for part in cookie.split(";")]
    assert "httponly" in flags and "samesite=strict" in flags and "path=/app" in flags
    assert "max-age=10800" in flags
    assert "secure" in flags  # keys are on, so HTTPS only, even in development
    # only the token's hash is stored
    token = cookie.split(";")[0].split("=", 1)[1]
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            rows = connection.execute(sa.select(WebSessionRow.__table__)).all()
    finally:
        engine.dispose()
    assert hashlib.sha256(token.encode()).hexdigest() in {row.token_sha256 for row in rows}
    assert not [row for row in rows if token in json.dumps([str(v) for v in row])]


def test_a_plain_http_development_server_may_opt_out_of_secure_cookies(
    page_client: Callable[..., TestClient], database_url: str, tmp_path: Any, make_key: KeyMaker
) -> None:
    settings = Settings(
        database_url=database_url, data_dir=tmp_path, auth="on", cookie_secure=False
    )
    client = page_client(settings=settings)
    client.base_url = "http://testserver"
    page = client.get("/app/")
    assert "secure" not in page.headers["set-cookie"].lower()
    answer = client.post(
        "/app/sign-in",
        data={"csrf_token": csrf_of(page.text), "api_key": make_key("clinician")},
        follow_redirects=False,
    )
    cookie = next(c for c in answer.headers.get_list("set-cookie") if c.startswith("gsfx_session="))
    assert "secure" not in [part.strip().lower() for part in cookie.split(";")]
    with pytest.raises(ValueError, match="GSFIXATOR_COOKIE_SECURE=false is refused"):
        Settings(database_url=database_url, env="production", auth="on", cookie_secure=False)


def test_the_session_cookie_is_secure_in_production(
    page_client: Callable[..., TestClient], database_url: str, tmp_path: Any, make_key: KeyMaker
) -> None:
    catalogue = (
        Path(__file__).resolve().parents[2] / "gsfixator_core" / "data" / "generic_struts.json"
    )
    settings = Settings(
        database_url=database_url,
        data_dir=tmp_path,
        auth="on",
        env="production",
        strut_catalogue=catalogue,
    )
    client = page_client(settings=settings)
    client.base_url = "https://testserver"  # a Secure cookie is sent back over HTTPS only
    page = client.get("/app/")
    assert "secure" in page.headers["set-cookie"].lower()  # the pre-session cookie too
    answer = client.post(
        "/app/sign-in",
        data={"csrf_token": csrf_of(page.text), "api_key": make_key("clinician")},
        follow_redirects=False,
    )
    cookie = next(c for c in answer.headers.get_list("set-cookie") if c.startswith("gsfx_session="))
    assert "secure" in [part.strip().lower() for part in cookie.split(";")]


def test_every_page_forbids_caching_framing_and_outside_loads(
    sessions_by_role: dict[str, TestClient],
) -> None:
    answer = sessions_by_role["clinician"].get("/app/plans/new")
    assert answer.headers["cache-control"] == "private, no-store"
    assert answer.headers["x-frame-options"] == "DENY"
    assert answer.headers["referrer-policy"] == "no-referrer"
    policy = answer.headers["content-security-policy"]
    assert "default-src 'none'" in policy and "script-src 'self'" in policy


@pytest.mark.parametrize("token", [None, "", "0" * 64, "wrong"])
def test_a_form_without_the_right_csrf_token_is_refused(
    sessions_by_role: dict[str, TestClient], token: str | None
) -> None:
    client = sessions_by_role["clinician"]
    data = {"action": "preview", "/patient_ref": "MRN-CSRF"}
    if token is not None:
        data["csrf_token"] = token
    answer = client.post("/app/plans/new", data=data)
    assert answer.status_code == 403
    assert "security token" in answer.text
    # sign-out too: the session survives a forged sign-out
    forged = client.post("/app/sign-out", data={"csrf_token": token or ""}, follow_redirects=False)
    assert forged.status_code == 403
    assert client.get("/app/plans/new").status_code == 200


def test_another_sessions_csrf_token_is_refused(
    sessions_by_role: dict[str, TestClient],
    page_client: Callable[..., TestClient],
    role_keys: dict[str, str],
) -> None:
    mine = sessions_by_role["clinician"]
    other = signed_in(page_client(), role_keys["clinician"])
    token = csrf.token_for(session_token(other))
    answer = mine.post("/app/sign-out", data={"csrf_token": token}, follow_redirects=False)
    assert answer.status_code == 403


def test_sign_in_needs_the_pre_session_token(
    page_client: Callable[..., TestClient], role_keys: dict[str, str]
) -> None:
    client = page_client()
    client.get("/app/")
    answer = client.post(
        "/app/sign-in", data={"api_key": role_keys["clinician"]}, follow_redirects=False
    )
    assert answer.status_code == 403 and sessions.COOKIE not in answer.headers.get("set-cookie", "")


def test_a_wrong_or_revoked_key_does_not_sign_in(
    page_client: Callable[..., TestClient], make_key: KeyMaker, database_url: str
) -> None:
    key = make_key("clinician")
    revoke(database_url, key)
    for text in (key, key[:-1] + ("A" if key[-1] != "A" else "B"), "not a key"):
        client = page_client()
        page = client.get("/app/")
        answer = client.post(
            "/app/sign-in",
            data={"csrf_token": csrf_of(page.text), "api_key": text},
            follow_redirects=False,
        )
        assert answer.status_code == 401 and 'name="api_key"' in answer.text
        assert sessions.COOKIE not in answer.headers.get("set-cookie", "")


def test_a_revoked_keys_session_is_refused_at_the_next_request(
    page_client: Callable[..., TestClient], make_key: KeyMaker, database_url: str
) -> None:
    key = make_key("clinician")
    client = signed_in(page_client(), key)
    assert client.get("/app/plans/new").status_code == 200
    revoke(database_url, key)
    answer = client.get("/app/plans/new")
    assert answer.status_code == 401
    assert "sign in again" in answer.text


def test_a_signed_out_or_expired_session_is_refused(
    page_client: Callable[..., TestClient], make_key: KeyMaker, database_url: str
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    token = session_token(client)
    out = client.post(
        "/app/sign-out", data={"csrf_token": csrf.token_for(token)}, follow_redirects=False
    )
    assert out.status_code == 303
    replay = page_client()
    replay.cookies.set(sessions.COOKIE, token, path="/app")
    assert replay.get("/app/plans/new").status_code == 401
    # an expired session (its row written as if signed in 13 hours ago)
    key = make_key("clinician")
    expired = "expired-" + uuid.uuid4().hex
    engine = sa.create_engine(database_url)
    try:
        with engine.begin() as connection:
            then = datetime.now(UTC) - timedelta(hours=13)
            connection.execute(
                sa.insert(WebSessionRow).values(
                    token_sha256=sessions.token_sha256(expired),
                    api_key_id=key.split("_")[1],
                    created_at=then,
                    expires_at=then + timedelta(hours=12),
                )
            )
    finally:
        engine.dispose()
    stale = page_client()
    stale.cookies.set(sessions.COOKIE, expired, path="/app")
    assert stale.get("/app/plans/new").status_code == 401


def test_a_session_cannot_be_revived_or_prolonged(
    page_client: Callable[..., TestClient], make_key: KeyMaker, database_url: str
) -> None:
    client = signed_in(page_client(), make_key("clinician"))
    digest = sessions.token_sha256(session_token(client))
    table = WebSessionRow.__table__
    engine = sa.create_engine(database_url)
    try:
        with pytest.raises(sa.exc.DBAPIError), engine.begin() as connection:
            connection.execute(
                sa.update(table)
                .where(table.c.token_sha256 == digest)
                .values(expires_at=datetime.now(UTC) + timedelta(days=30))
            )
    finally:
        engine.dispose()


def _create_via_api(keyed: TestClient, key: str, patient: str) -> str:
    answer = keyed.post("/v1/plans", json=example_request(patient_ref=patient), headers=bearer(key))
    assert answer.status_code == 201, answer.text
    return str(answer.json()["id"])


def test_an_integration_key_cannot_open_another_owners_plan(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str, database_url: str
) -> None:
    mine, theirs = make_key("integration"), make_key("integration")
    keyed = page_client()
    plan_id = _create_via_api(keyed, theirs, patient_ref)
    other_id = _create_via_api(keyed, mine, patient_ref)
    # the API: 404 to another owner
    assert keyed.get(f"/v1/plans/{plan_id}", headers=bearer(mine)).status_code == 404
    client = signed_in(page_client(), mine)
    unknown = client.get(f"/app/plans/{uuid.uuid4()}")
    for path in (
        f"/app/plans/{plan_id}",
        f"/app/plans/{plan_id}/revise",
        f"/app/plans/{other_id}/compare/{plan_id}",
    ):
        hidden = client.get(path)
        assert hidden.status_code == 404, path
        assert hidden.text.replace(plan_id, "X") == unknown.text.replace(
            str(unknown.url).rsplit("/", 1)[1], "X"
        )
    assert client.get(f"/app/plans/{other_id}").status_code == 200
    token = csrf.token_for(session_token(client))
    revise = client.post(f"/app/plans/{plan_id}/revise", data={"csrf_token": token})
    assert revise.status_code == 404
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            refused = connection.execute(
                sa.select(AuditRow.action, AuditRow.status).where(
                    AuditRow.plan_id == plan_id, AuditRow.api_key_id == mine.split("_")[1]
                )
            ).all()
    finally:
        engine.dispose()
    assert ("plan.read", 404) in {tuple(row) for row in refused}
    assert ("plan.revise", 404) in {tuple(row) for row in refused}


def _last_entries(database_url: str, count: int) -> list[Any]:
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            return list(
                connection.execute(
                    sa.select(AuditRow).order_by(AuditRow.seq.desc()).limit(count)
                ).all()
            )[::-1]
    finally:
        engine.dispose()


def test_page_reads_and_creations_are_audited_as_the_apis(
    page_client: Callable[..., TestClient], make_key: KeyMaker, patient_ref: str, database_url: str
) -> None:
    key = make_key("clinician")
    key_id = key.split("_")[1]
    client = signed_in(page_client(), key)
    assert _last_entries(database_url, 1)[0].action == "web.sign_in"
    form = client.get("/app/plans/new")
    from service.web import forms

    values = forms.form_values(example_request(patient_ref=patient_ref))
    values.update(csrf_token=csrf_of(form.text), action="create", idempotency_key="twice")
    first = client.post("/app/plans/new", data=values, follow_redirects=False)
    second = client.post("/app/plans/new", data=values, follow_redirects=False)
    assert first.status_code == second.status_code == 303
    assert first.headers["location"] == second.headers["location"]  # one plan for a double click
    plan_id = first.headers["location"].rsplit("/", 1)[1]
    create, replay = _last_entries(database_url, 2)
    assert (create.action, create.status, create.plan_id) == ("plan.create", 201, plan_id)
    assert (replay.action, replay.status) == ("plan.replay", 201)
    assert client.get(f"/app/plans/{plan_id}").status_code == 200
    read = _last_entries(database_url, 1)[0]
    assert (read.action, read.status, read.plan_id, read.api_key_id) == (
        "plan.read",
        200,
        plan_id,
        key_id,
    )
    assert read.document_sha256 == create.document_sha256
    assert client.get(f"/app/?patient_ref={patient_ref}").status_code == 200
    assert _last_entries(database_url, 1)[0].action == "plan.list"
    assert client.get(f"/app/plans/{plan_id}/prescription.pdf").status_code == 200
    assert _last_entries(database_url, 1)[0].action == "schedule.read"
    assert client.get("/app/audit").status_code == 403
    refused = _last_entries(database_url, 1)[0]
    assert (refused.action, refused.status) == ("audit.read", 403)
    # the audit chain and the plans still verify (the stored request is the one echoed)
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            assert verification.verify(session).problem is None
    finally:
        database.dispose()


def test_no_patient_reference_reaches_the_logs(
    page_client: Callable[..., TestClient],
    make_key: KeyMaker,
    caplog: pytest.LogCaptureFixture,
) -> None:
    patient = f"PATIENT-SECRET-{uuid.uuid4().hex[:8]}"
    client = signed_in(page_client(), make_key("clinician"))
    from service.web import forms

    with caplog.at_level(logging.DEBUG, logger="service"):
        form = client.get("/app/plans/new")
        values = forms.form_values(example_request(patient_ref=patient))
        values.update(csrf_token=csrf_of(form.text), action="create", idempotency_key="log")
        created = client.post("/app/plans/new", data=values, follow_redirects=False)
        plan_id = created.headers["location"].rsplit("/", 1)[1]
        client.get(f"/app/plans/{plan_id}")
        client.get(f"/app/?patient_ref={patient}")
        client.get(f"/app/?patient_ref={patient}%00")
    service_lines = [r for r in caplog.records if r.name.startswith("service")]
    assert service_lines, "the pages logged nothing at all"
    for record in service_lines:
        text = record.getMessage() + json.dumps(record.__dict__, default=str)
        assert patient not in text, record.getMessage()


def test_the_pages_load_nothing_from_outside() -> None:
    from importlib import resources

    root = resources.files("service.web")
    for folder in ("templates", "static"):
        for item in (root / folder).iterdir():
            text = item.read_text("utf-8")
            found = re.findall(r"(?:https?:)?//[A-Za-z0-9.-]+\.[a-z]{2,}", text)
            assert [f for f in found if "www.w3.org" not in f] == [], (item.name, found)
