"""API keys and roles: a role x endpoint matrix over EVERY route of the app, ownership of plans,
the OpenAPI security documentation, and the ``gsfixator keys`` commands.

The routes are enumerated from the application itself, and :data:`EXPECTED` must name each of
them, so a route added later without an entry here fails this module (and a route that does
not declare its roles is closed to every key, see ``test_an_undeclared_route_admits_no_key``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import sqlalchemy as sa
from fastapi import APIRouter
from fastapi.routing import iter_route_contexts
from fastapi.testclient import TestClient

from service.app import create_app
from service.audit import service as audit
from service.db.engine import Database
from service.db.models import ApiKeyRow
from service.keys import service as keys
from service.problems import PROBLEM_BASE, PROBLEM_JSON
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer, key_maker
from tests.service.fakes import example_request

ROLES = ("integration", "clinician", "auditor", "admin")

#: Who may call what. A new route must be added here (test_every_route_is_in_the_matrix).
EXPECTED: dict[tuple[str, str], frozenset[str]] = {
    ("POST", "/v1/plans"): frozenset({"integration"}),
    ("GET", "/v1/plans"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}"): frozenset({"integration", "clinician"}),
    ("POST", "/v1/plans/{plan_id}/revisions"): frozenset({"integration"}),
    ("POST", "/v1/plans/{plan_id}/checkups"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}/checkups"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}/schedule"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}/schedule.pdf"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}/schedule.csv"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/plans/{plan_id}/schedule.html"): frozenset({"integration", "clinician"}),
    ("POST", "/v1/kinematics/forward"): frozenset({"integration", "clinician"}),
    ("POST", "/v1/kinematics/inverse"): frozenset({"integration", "clinician"}),
    ("POST", "/v1/radiographs"): frozenset({"integration"}),
    ("POST", "/v1/radiographs/measure"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/radiographs/{radiograph_id}"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/radiographs/{radiograph_id}/image.png"): frozenset({"integration", "clinician"}),
    ("POST", "/v1/radiographs/landmarks"): frozenset({"integration"}),
    ("GET", "/v1/radiographs/landmarks/{set_id}"): frozenset({"integration", "clinician"}),
    ("GET", "/v1/audit"): frozenset({"auditor"}),
    ("GET", "/v1/keys"): frozenset({"admin"}),
    ("POST", "/v1/keys"): frozenset({"admin"}),
    ("POST", "/v1/keys/{key_id}/revoke"): frozenset({"admin"}),
    ("POST", "/v1/keys/{key_id}/rotate"): frozenset({"admin"}),
}
#: Open to anyone: /livez, /readyz and the docs.
PUBLIC = frozenset(
    {
        ("GET", "/livez"),
        ("GET", "/readyz"),
        ("GET", "/docs"),
        ("GET", "/docs/oauth2-redirect"),
        ("GET", "/redoc"),
        ("GET", "/openapi.json"),
    }
)


def app_operations() -> list[tuple[str, str]]:
    """``(method, path)`` of every route of the application, included routers flattened."""
    settings = Settings(database_url="sqlite:////nonexistent/x.sqlite3", env="development")
    app = create_app(settings)
    found = set()
    for route in iter_route_contexts(app.routes):
        for method in route.methods or ():
            # Starlette adds HEAD to GET routes (it is the GET); the pages (/app/) take a
            # session, not a key, and have their own matrix (tests/web/test_security.py)
            if method != "HEAD" and not str(route.path).startswith("/app/"):
                found.add((method, str(route.path)))
    return sorted(found)


OPERATIONS = app_operations()
PROTECTED = [operation for operation in OPERATIONS if operation not in PUBLIC]


def url(path: str) -> str:
    return path.format(
        plan_id=uuid.uuid4(), key_id="0" * 12, radiograph_id=uuid.uuid4(), set_id=uuid.uuid4()
    )


def call(client: TestClient, method: str, path: str, headers: dict[str, str] | None = None) -> Any:
    body = b"{}" if method == "POST" else None
    return client.request(
        method,
        url(path),
        content=body,
        headers={"content-type": "application/json", **(headers or {})},
    )


def assert_refused(response: Any, status: int) -> dict[str, Any]:
    assert response.status_code == status, (response.status_code, response.text)
    assert response.headers["content-type"] == PROBLEM_JSON
    problem: dict[str, Any] = response.json()
    assert problem["status"] == status
    assert problem["type"] == PROBLEM_BASE + ("unauthenticated" if status == 401 else "forbidden")
    if status == 401:
        assert response.headers["www-authenticate"].startswith("Bearer")
    return problem


@pytest.fixture(scope="module")
def role_keys(database_url: str) -> Iterator[dict[str, str]]:
    """A key of each role, a revoked integration key, and a key whose secret is wrong."""
    make, close = key_maker(database_url)
    made = {role: make(role) for role in ROLES}
    revoked = make("clinician", "to be revoked")
    database = Database.connect(database_url, pool_size=1)
    with database.sessions() as session:
        origin = audit.Origin.of_command({"command": "test revoke"})
        assert keys.revoke(session, keys.key_id_of(revoked) or "", origin=origin) is not None
    database.dispose()
    made["revoked"] = revoked
    good = made["clinician"]
    made["wrong_secret"] = good[:-1] + ("A" if good[-1] != "A" else "B")
    made["unknown"] = f"gsfx_{'f' * 12}_{'A' * 43}"
    yield made
    close()


@pytest.fixture
def keyed(make_client: Callable[..., TestClient], auth_settings: Settings) -> TestClient:
    """A client of the app with API keys required."""
    return make_client(auth_settings)


def test_every_route_is_in_the_matrix() -> None:
    operations = set(OPERATIONS)
    unknown = operations - set(EXPECTED) - PUBLIC
    assert not unknown, f"routes missing from the role matrix of test_auth.py: {sorted(unknown)}"
    assert set(EXPECTED) <= operations, sorted(set(EXPECTED) - operations)
    assert PUBLIC <= operations
    assert len(PROTECTED) == len(EXPECTED) >= 11


@pytest.mark.parametrize(("method", "path"), PROTECTED, ids=[f"{m} {p}" for m, p in PROTECTED])
def test_role_matrix(keyed: TestClient, role_keys: dict[str, str], method: str, path: str) -> None:
    allowed = EXPECTED[(method, path)]
    assert_refused(call(keyed, method, path), 401)
    for bad in ("revoked", "wrong_secret", "unknown"):
        problem = assert_refused(call(keyed, method, path, bearer(role_keys[bad])), 401)
        assert problem["detail"] in ("The API key is not valid.", "The API key was revoked.")
    assert_refused(call(keyed, method, path, {"Authorization": "Bearer not-a-key"}), 401)
    assert_refused(call(keyed, method, path, {"Authorization": "Basic dXNlcjpwYXNz"}), 401)
    for role in ROLES:
        response = call(keyed, method, path, bearer(role_keys[role]))
        if role in allowed:
            assert response.status_code not in (401, 403), (role, response.text)
        else:
            problem = assert_refused(response, 403)
            assert role in problem["detail"], problem


@pytest.mark.parametrize(
    ("method", "path"), sorted(PUBLIC), ids=[f"{m} {p}" for m, p in sorted(PUBLIC)]
)
def test_public_routes_need_no_key(keyed: TestClient, method: str, path: str) -> None:
    assert keyed.request(method, path).status_code == 200


def test_unknown_and_wrong_secret_keys_are_told_apart_from_nothing(
    keyed: TestClient, role_keys: dict[str, str]
) -> None:
    """An unknown key and a known key with a wrong secret get the same answer."""
    path = f"/v1/plans/{uuid.uuid4()}"
    answers = [
        keyed.get(path, headers=bearer(role_keys[name])).json()
        for name in ("unknown", "wrong_secret")
    ]
    for answer in answers:
        answer.pop("request_id")
    assert answers[0] == answers[1]


def test_a_revoked_key_is_refused_at_once(
    keyed: TestClient, make_key: KeyMaker, database_url: str
) -> None:
    key = make_key("clinician")
    path = f"/v1/plans/{uuid.uuid4()}"
    assert keyed.get(path, headers=bearer(key)).status_code == 404
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            keys.revoke(session, keys.key_id_of(key) or "", origin=audit.Origin.of_command({}))
    finally:
        database.dispose()
    problem = assert_refused(keyed.get(path, headers=bearer(key)), 401)
    assert problem["detail"] == "The API key was revoked."


def test_the_key_check_of_every_request_answers_as_a_session_lookup(
    make_key: KeyMaker, database_url: str
) -> None:
    key = make_key("clinician", "check on a connection")
    key_id = keys.key_id_of(key) or ""
    other_id = keys.key_id_of(make_key("clinician")) or ""
    presented = [
        key,
        key[:-1] + ("A" if key[-1] != "A" else "B"),  # its id, another secret
        key.replace(key_id, other_id),  # another key's id with this secret
        key.replace(key_id, "0" * 12),  # an id no key has
        "not a key",
    ]
    database = Database.connect(database_url, pool_size=1)
    try:
        with database.sessions() as session:
            expected = [keys.authenticate(session, text) for text in presented]
        assert [keys.authenticate_in(database, text) for text in presented] == expected
        assert [matches for _, matches in expected] == [True, False, False, False, False]
        with database.sessions() as session:
            keys.revoke(session, key_id, origin=audit.Origin.of_command({}))
        record, matches = keys.authenticate_in(database, key)
        assert matches and record is not None and record.revoked_at is not None
    finally:
        database.dispose()


def test_keys_are_stored_only_as_hashes(make_key: KeyMaker, database_url: str) -> None:
    key = make_key("auditor", "hash check")
    key_id = keys.key_id_of(key)
    assert key_id is not None and key.startswith(f"gsfx_{key_id}_")
    secret = key.split("_", 2)[2]  # the secret itself may hold "_"
    assert len(secret) == 43
    engine = sa.create_engine(database_url)
    try:
        with engine.connect() as connection:
            row = connection.execute(
                sa.select(ApiKeyRow.__table__).where(ApiKeyRow.id == key_id)
            ).one()
    finally:
        engine.dispose()
    assert key not in [str(value) for value in row]
    assert secret not in "".join(str(value) for value in row)
    assert row.hash == keys.key_hash(key)


def test_authentication_comes_before_validation(
    keyed: TestClient, role_keys: dict[str, str]
) -> None:
    """Without a key (or with the wrong role) an invalid body learns nothing of its errors."""
    body = json.dumps(example_request(mounting_case=2))
    assert_refused(
        keyed.post("/v1/plans", content=body, headers={"content-type": "application/json"}), 401
    )
    headers = {"content-type": "application/json", **bearer(role_keys["clinician"])}
    assert_refused(keyed.post("/v1/plans", content=body, headers=headers), 403)
    headers = {"content-type": "application/json", **bearer(role_keys["integration"])}
    assert keyed.post("/v1/plans", content=body, headers=headers).status_code == 422


def test_integration_reads_only_its_own_plans(
    keyed: TestClient, make_key: KeyMaker, patient_ref: str
) -> None:
    mine, theirs, clinician = (
        make_key("integration"),
        make_key("integration"),
        make_key("clinician"),
    )
    created = keyed.post(
        "/v1/plans", json=example_request(patient_ref=patient_ref), headers=bearer(mine)
    )
    assert created.status_code == 201, created.text
    plan_id = created.json()["id"]
    assert keyed.get(f"/v1/plans/{plan_id}", headers=bearer(mine)).content == created.content
    assert keyed.get(f"/v1/plans/{plan_id}", headers=bearer(clinician)).content == created.content
    hidden = keyed.get(f"/v1/plans/{plan_id}", headers=bearer(theirs))
    absent = keyed.get(f"/v1/plans/{uuid.uuid4()}", headers=bearer(theirs))
    assert hidden.status_code == absent.status_code == 404
    assert hidden.json()["code"] == absent.json()["code"] == "plan_not_found"
    assert plan_id in hidden.json()["detail"]  # the same words as for any unknown id
    revision = example_request(patient_ref=patient_ref)
    path = f"/v1/plans/{plan_id}/revisions"
    assert keyed.post(path, json=revision, headers=bearer(theirs)).status_code == 404
    revised = keyed.post(path, json=revision, headers=bearer(mine))
    assert revised.status_code == 201, revised.text
    assert keyed.get(revised.headers["location"], headers=bearer(theirs)).status_code == 404


SCHEDULE_FORMATS = {
    "json": "application/json",
    "csv": "text/csv",
    "html": "text/html",
    "pdf": "application/pdf",
}


def test_integration_reads_the_schedules_and_lists_the_plans_of_its_owner_only(
    keyed: TestClient, make_key: KeyMaker, patient_ref: str
) -> None:
    admin = bearer(make_key("admin"))
    mine, theirs, clinician = (
        make_key("integration", "hospital A"),
        make_key("integration", "hospital B"),
        make_key("clinician"),
    )

    def plan(key: str) -> str:
        created = keyed.post(
            "/v1/plans", json=example_request(patient_ref=patient_ref), headers=bearer(key)
        )
        assert created.status_code == 201, created.text
        return str(created.json()["id"])

    my_plan, their_plan = plan(mine), plan(theirs)
    # a successor made by rotation is the same owner: its plans are listed with the first's
    successor = keyed.post(f"/v1/keys/{keys.key_id_of(mine)}/rotate", headers=admin).json()["key"]
    successors_plan = plan(successor)
    for fmt, media_type in SCHEDULE_FORMATS.items():
        path = f"/v1/plans/{my_plan}/schedule"
        by_query = keyed.get(path, params={"format": fmt}, headers=bearer(mine))
        by_accept = keyed.get(path, headers={"Accept": media_type, **bearer(successor)})
        for response in (by_query, by_accept):
            assert response.status_code == 200, (fmt, response.text)
            assert response.headers["content-type"].split(";")[0] == media_type
        hidden = keyed.get(
            f"/v1/plans/{their_plan}/schedule", params={"format": fmt}, headers=bearer(mine)
        )
        assert hidden.status_code == 404 and hidden.json()["code"] == "plan_not_found"
        if fmt != "json":
            fixed = keyed.get(f"/v1/plans/{my_plan}/schedule.{fmt}", headers=bearer(mine))
            assert fixed.status_code == 200, (fmt, fixed.text)
            assert fixed.headers["content-type"].split(";")[0] == media_type
            hidden = keyed.get(f"/v1/plans/{their_plan}/schedule.{fmt}", headers=bearer(mine))
            assert hidden.status_code == 404 and hidden.json()["code"] == "plan_not_found"

    def listed(key: str) -> list[str]:
        response = keyed.get("/v1/plans", params={"patient_ref": patient_ref}, headers=bearer(key))
        assert response.status_code == 200, response.text
        return [item["id"] for item in response.json()["items"]]

    assert sorted(listed(mine)) == sorted(listed(successor)) == sorted([my_plan, successors_plan])
    assert listed(theirs) == [their_plan]
    assert sorted(listed(clinician)) == sorted([my_plan, their_plan, successors_plan])
    # paging an owner's listing stays within its plans
    first = keyed.get(
        "/v1/plans", params={"patient_ref": patient_ref, "limit": 1}, headers=bearer(mine)
    ).json()
    assert first["next_cursor"] is not None
    second = keyed.get(
        "/v1/plans",
        params={"patient_ref": patient_ref, "limit": 1, "cursor": first["next_cursor"]},
        headers=bearer(mine),
    ).json()
    assert second["next_cursor"] is None
    assert {first["items"][0]["id"], second["items"][0]["id"]} == {my_plan, successors_plan}


def test_a_403_names_the_allowed_roles_as_a_list(
    keyed: TestClient, role_keys: dict[str, str]
) -> None:
    problem = assert_refused(keyed.get("/v1/audit", headers=bearer(role_keys["admin"])), 403)
    assert problem["values"] == {"role": "admin", "allowed_roles": ["auditor"]}


def test_a_rotated_key_reads_the_plans_of_the_key_it_replaces(
    keyed: TestClient, make_key: KeyMaker, patient_ref: str
) -> None:
    """Rotate, deploy the new key, revoke the old one: the plans stay reachable, and only
    by the successors (two rotations deep), never by another integration key."""
    admin = bearer(make_key("admin"))
    old, other = make_key("integration", "hospital A"), make_key("integration", "hospital A")
    old_id = keys.key_id_of(old)
    created = keyed.post(
        "/v1/plans", json=example_request(patient_ref=patient_ref), headers=bearer(old)
    )
    assert created.status_code == 201, created.text
    location = created.headers["location"]
    rotated = keyed.post(f"/v1/keys/{old_id}/rotate", headers=admin)
    assert rotated.status_code == 201, rotated.text
    new = rotated.json()
    assert (new["role"], new["name"], new["owner_id"]) == ("integration", "hospital A", old_id)
    assert new["id"] != old_id and new["revoked_at"] is None
    # the old key keeps working until it is revoked (no gap while the new one is deployed)
    assert keyed.get(location, headers=bearer(old)).content == created.content
    assert keyed.post(f"/v1/keys/{old_id}/revoke", headers=admin).status_code == 200
    assert keyed.get(location, headers=bearer(old)).status_code == 401
    assert keyed.get(location, headers=bearer(new["key"])).content == created.content
    # a plan the successor makes is the owner's too, and reachable by the next successor
    made = keyed.post(
        "/v1/plans", json=example_request(patient_ref=patient_ref), headers=bearer(new["key"])
    )
    assert made.status_code == 201, made.text
    third = keyed.post(f"/v1/keys/{new['id']}/rotate", headers=admin).json()
    assert third["owner_id"] == old_id
    for path in (location, made.headers["location"]):
        assert keyed.get(path, headers=bearer(third["key"])).status_code == 200
        # another integration key, even of the same name, still sees nothing
        assert keyed.get(path, headers=bearer(other)).status_code == 404
    revision = keyed.post(
        f"{location}/revisions",
        json=example_request(patient_ref=patient_ref),
        headers=bearer(third["key"]),
    )
    assert revision.status_code == 201, revision.text
    listed = {item["id"]: item for item in keyed.get("/v1/keys", headers=admin).json()["items"]}
    assert listed[old_id]["owner_id"] == old_id  # a key created on its own owns itself
    assert keyed.post("/v1/keys/000000000000/rotate", headers=admin).status_code == 404


def test_plans_made_with_auth_off_belong_to_no_integration_key(
    make_client: Callable[..., TestClient],
    settings: Settings,
    auth_settings: Settings,
    make_key: KeyMaker,
    patient_ref: str,
) -> None:
    open_client = make_client(settings)
    plan_id = open_client.post("/v1/plans", json=example_request(patient_ref=patient_ref)).json()[
        "id"
    ]
    keyed = make_client(auth_settings)
    assert (
        keyed.get(f"/v1/plans/{plan_id}", headers=bearer(make_key("integration"))).status_code
        == 404
    )
    assert (
        keyed.get(f"/v1/plans/{plan_id}", headers=bearer(make_key("clinician"))).status_code == 200
    )


def test_admin_manages_keys_over_http(keyed: TestClient, make_key: KeyMaker) -> None:
    admin = bearer(make_key("admin"))
    created = keyed.post("/v1/keys", json={"role": "clinician", "name": "ward 7"}, headers=admin)
    assert created.status_code == 201, created.text
    new = created.json()
    assert (new["role"], new["name"], new["revoked_at"]) == ("clinician", "ward 7", None)
    assert keyed.get(f"/v1/plans/{uuid.uuid4()}", headers=bearer(new["key"])).status_code == 404
    listed = keyed.get("/v1/keys", headers=admin).json()["items"]
    assert new["id"] in [item["id"] for item in listed]
    assert all("key" not in item for item in listed)
    assert new["key"] not in json.dumps(listed)
    revoked = keyed.post(f"/v1/keys/{new['id']}/revoke", headers=admin)
    assert revoked.status_code == 200 and revoked.json()["revoked_at"] is not None
    assert keyed.get(f"/v1/plans/{uuid.uuid4()}", headers=bearer(new["key"])).status_code == 401
    assert keyed.post("/v1/keys/000000000000/revoke", headers=admin).status_code == 404
    bad = keyed.post("/v1/keys", json={"role": "root", "name": "x"}, headers=admin)
    assert bad.status_code == 422 and bad.json()["errors"][0]["pointer"] == "/role"


def test_an_undeclared_route_admits_no_key(
    make_client: Callable[..., TestClient], auth_settings: Settings, make_key: KeyMaker
) -> None:
    """Deny by default: a route added without require_roles is closed, not open."""
    client = make_client(auth_settings)
    extra = APIRouter()

    @extra.get("/v1/forgotten")
    def forgotten() -> dict[str, str]:
        return {"secret": "data"}

    client.app.include_router(extra)  # type: ignore[attr-defined]
    assert_refused(client.get("/v1/forgotten"), 401)
    for role in ROLES:
        assert_refused(client.get("/v1/forgotten", headers=bearer(make_key(role))), 403)


def test_auth_off_serves_every_route_without_a_key(client: TestClient) -> None:
    assert client.get(f"/v1/plans/{uuid.uuid4()}").status_code == 404
    assert client.get("/v1/audit").status_code == 200
    assert client.get("/v1/keys").status_code == 200


def test_openapi_documents_the_bearer_scheme_and_401_403(keyed: TestClient) -> None:
    spec = keyed.get("/openapi.json").json()
    scheme = spec["components"]["securitySchemes"]["bearerAuth"]
    assert (scheme["type"], scheme["scheme"]) == ("http", "bearer")
    for path, item in spec["paths"].items():
        for method, operation in item.items():
            where = (method.upper(), path)
            if where in PUBLIC:
                assert "security" not in operation, where
                assert "401" not in operation["responses"], where
                continue
            assert operation["security"] == [{"bearerAuth": []}], where
            assert sorted(operation["x-roles"]) == sorted(EXPECTED[where]), where
            for status in ("401", "403"):
                content = operation["responses"][status]["content"]
                assert list(content) == [PROBLEM_JSON], (where, status)
                assert content[PROBLEM_JSON]["schema"]["$ref"].endswith("/Problem")


# --- the command line -------------------------------------------------------------------------


def run_cli(*args: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "service.cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **env},
        cwd=cwd,
        timeout=120,
        check=False,
    )


def test_keys_create_list_revoke_from_the_command_line(
    database_url: str,
    tmp_path: Path,
    make_client: Callable[..., TestClient],
    auth_settings: Settings,
) -> None:
    env = {"DATABASE_URL": database_url}
    created = run_cli(
        "keys", "create", "--role", "integration", "--name", "me", env=env, cwd=tmp_path
    )
    assert created.returncode == 0, created.stderr
    key = created.stdout.strip().splitlines()[-1]
    key_id = keys.key_id_of(key)
    assert key_id is not None
    client = make_client(auth_settings)
    response = client.post("/v1/plans", json=example_request(), headers=bearer(key))
    assert response.status_code == 201, response.text

    listed = run_cli("keys", "list", env=env, cwd=tmp_path)
    assert listed.returncode == 0
    line = next(line for line in listed.stdout.splitlines() if line.startswith(key_id))
    assert "integration" in line and line.endswith("me")
    assert key not in listed.stdout and keys.key_hash(key) not in listed.stdout

    revoked = run_cli("keys", "revoke", key_id, env=env, cwd=tmp_path)
    assert revoked.returncode == 0, revoked.stderr
    assert client.get(response.headers["location"], headers=bearer(key)).status_code == 401
    again = run_cli("keys", "revoke", key_id, env=env, cwd=tmp_path)
    assert again.returncode == 0  # revoking twice changes nothing
    missing = run_cli("keys", "revoke", "0" * 12, env=env, cwd=tmp_path)
    assert missing.returncode == 1 and "no API key" in missing.stderr
    bad_role = run_cli("keys", "create", "--role", "root", "--name", "x", env=env, cwd=tmp_path)
    assert bad_role.returncode == 2

    refused = run_cli("keys", "rotate", key_id, env=env, cwd=tmp_path)
    assert refused.returncode == 1 and "is revoked" in refused.stderr
    # on the server itself, an owner's plans can be reached again after an emergency revocation
    rotated = run_cli("keys", "rotate", key_id, "--even-if-revoked", env=env, cwd=tmp_path)
    assert rotated.returncode == 0, rotated.stderr
    successor = rotated.stdout.strip().splitlines()[-1]
    successor_id = keys.key_id_of(successor)
    assert successor_id is not None and successor_id != key_id
    assert client.get(response.headers["location"], headers=bearer(successor)).status_code == 200
    listed = run_cli("keys", "list", env=env, cwd=tmp_path).stdout.splitlines()
    line = next(line for line in listed if line.startswith(successor_id))
    assert line.split()[1:3] == ["integration", key_id]  # role, owner
    gone = run_cli("keys", "rotate", "0" * 12, env=env, cwd=tmp_path)
    assert gone.returncode == 1 and "no API key" in gone.stderr


def test_serve_refuses_auth_off_in_production(tmp_path: Path) -> None:
    result = run_cli(
        "serve",
        "--port",
        "1",
        env={"GSFIXATOR_ENV": "production", "GSFIXATOR_AUTH": "off"},
        cwd=tmp_path,
    )
    assert result.returncode == 2
    assert "refusing to start" in result.stderr
    assert "GSFIXATOR_AUTH=off is refused in production" in result.stderr
    assert "Traceback" not in result.stderr


def test_create_app_refuses_auth_off_in_production(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same refusal when uvicorn builds the app itself (``--factory``)."""
    monkeypatch.setenv("GSFIXATOR_ENV", "production")
    monkeypatch.setenv("GSFIXATOR_AUTH", "off")
    with pytest.raises(ValueError, match="GSFIXATOR_AUTH=off is refused in production"):
        create_app()


def test_a_revoked_key_gets_no_successor(keyed: TestClient, make_key: KeyMaker) -> None:
    admin = bearer(make_key("admin"))
    key_id = keys.key_id_of(make_key("integration"))
    assert keyed.post(f"/v1/keys/{key_id}/revoke", headers=admin).status_code == 200
    refused = keyed.post(f"/v1/keys/{key_id}/rotate", headers=admin)
    assert refused.status_code == 409 and refused.json()["code"] == "key_revoked"
    listed = keyed.get("/v1/keys", headers=admin).json()["items"]
    assert not [item for item in listed if item["owner_id"] == key_id and item["id"] != key_id]
