"""A plan request beyond the process's planning slots is refused before anything else of it
is done: its key is not checked, its body not read, and the other routes keep answering.

In process (the slots held by hand), so the order is exact; ``test_overload.py`` floods a real
server.
"""

from __future__ import annotations

from collections.abc import Callable

from fastapi.testclient import TestClient

from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer
from tests.service.fakes import example_request


def test_a_plan_beyond_the_slots_is_refused_before_its_key_is_checked(
    make_client: Callable[..., TestClient], auth_settings: Settings, make_key: KeyMaker
) -> None:
    client = make_client(auth_settings.model_copy(update={"max_plans_in_flight": 1}))
    slots = client.app.state.planning_slots  # type: ignore[attr-defined]
    good = make_key("integration")
    body = example_request(patient_ref="MRN-slots")
    assert slots.take()  # the one slot is held, as by a plan being computed
    try:
        # a wrong key and a body that is not even JSON: the 503 comes first
        refused = client.post(
            "/v1/plans",
            content=b"{not json",
            headers={"Authorization": "Bearer gsfx_wrong", "Content-Type": "application/json"},
        )
        assert refused.status_code == 503
        assert refused.headers["Retry-After"] == "1"
        assert refused.json()["type"].endswith("/overloaded")
        assert refused.json()["values"]["plans_in_flight_limit"] == 1.0
        # a revision is planning too; reads and health are not
        revision = client.post("/v1/plans/whatever/revisions", json=body, headers=bearer(good))
        assert revision.status_code == 503
        assert client.get("/livez").status_code == 200
        assert client.get("/v1/plans/nope", headers=bearer(good)).status_code == 404
        assert slots.in_flight == 1  # a refusal holds no slot
    finally:
        slots.give_back()
    # with the slot free the same requests are judged as usual, and each gives its slot back
    wrong = client.post(
        "/v1/plans",
        content=b"{not json",
        headers={"Authorization": "Bearer gsfx_wrong", "Content-Type": "application/json"},
    )
    assert wrong.status_code == 401
    planned = client.post("/v1/plans", json=body, headers=bearer(good))
    assert planned.status_code == 201, planned.text
    assert slots.in_flight == 0
