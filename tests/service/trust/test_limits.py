"""The limits a hospital expects: plans per key per minute, slow bodies timed out, rendered
prescriptions served again without rendering, and the window counter they stand on."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.types import Message, Receive, Scope, Send

from service.auth.limits import WindowCounter
from service.examples import safe_request
from service.middleware import BodyTimeoutMiddleware
from service.render import pdf as pdf_render
from service.settings import Settings
from tests.service.conftest import KeyMaker, bearer
from tests.service.fakes import example_request


def test_the_window_counter_allows_its_limit_per_name_and_window() -> None:
    now = [1000.0]
    counter = WindowCounter(limit=2, window_s=60, clock=lambda: now[0])
    assert [counter.add("a") for _ in range(3)] == [True, True, False]
    assert counter.reached("a") and not counter.reached("b") and counter.add("b")
    # 1000 s is window 16 (960-1020 s): 20 s to its end
    assert counter.retry_after_s() == 20
    now[0] = 1020.0  # the next window
    assert not counter.reached("a") and counter.add("a")


def test_plans_past_the_keys_budget_are_refused_before_any_work(
    make_client: Callable[..., TestClient],
    database_url: str,
    tmp_path: Path,
    fake_planner: Any,
    make_key: KeyMaker,
) -> None:
    settings = Settings(database_url=database_url, data_dir=tmp_path, auth="on", plans_per_minute=2)
    client = make_client(settings)
    key = bearer(make_key("integration"))
    answers = [client.post("/v1/plans", json=example_request(), headers=key) for _ in range(3)]
    assert [a.status_code for a in answers] == [201, 201, 429]
    refused = answers[-1].json()
    assert refused["code"] == "too_many_requests" and "2 plans" in refused["detail"]
    assert int(answers[-1].headers["retry-after"]) >= 1
    assert len(fake_planner.calls) == 2  # the third was never planned
    # another key has its own budget
    other = client.post(
        "/v1/plans", json=example_request(), headers=bearer(make_key("integration"))
    )
    assert other.status_code == 201


async def _slow_sender(chunks: list[bytes], delay_s: float) -> Any:
    pending = [
        {"type": "http.request", "body": chunk, "more_body": i < len(chunks) - 1}
        for i, chunk in enumerate(chunks)
    ]

    async def receive() -> Message:
        await asyncio.sleep(delay_s)
        return pending.pop(0) if pending else {"type": "http.disconnect"}

    return receive


def _run(app: Any, receive: Receive) -> list[Message]:
    sent: list[Message] = []
    scope: Scope = {"type": "http", "method": "POST", "path": "/x", "headers": []}

    async def send(message: Message) -> None:
        sent.append(message)

    asyncio.run(app(scope, receive, send))
    return sent


async def _read_all(scope: Scope, receive: Receive, send: Send) -> None:
    while True:
        message = await receive()
        if not message.get("more_body"):
            break
    await send({"type": "http.response.start", "status": 200, "headers": []})
    await send({"type": "http.response.body", "body": b"read"})


@pytest.mark.parametrize(("delay_s", "status"), [(0.0, 200), (0.05, 408)])
def test_a_body_sent_too_slowly_is_answered_408(delay_s: float, status: int) -> None:
    app = BodyTimeoutMiddleware(_read_all, timeout_s=0.12)
    receive = asyncio.run(_slow_sender([b"x"] * 4, delay_s))
    sent = _run(app, receive)
    assert sent[0]["status"] == status


def test_a_prescription_pdf_is_rendered_once_per_plan_and_checkups(
    make_client: Callable[..., TestClient], settings: Settings, monkeypatch: pytest.MonkeyPatch
) -> None:
    client = make_client(settings, real=True)
    rendered: list[str] = []
    real = pdf_render.render_pdf

    def counted(plan: Any, checkups: Any = (), **printing: Any) -> bytes:
        rendered.append(plan.id)
        return real(plan, checkups, **printing)

    monkeypatch.setattr(pdf_render, "render_pdf", counted)
    request = safe_request(patient_ref="MRN-PDF-CACHE", uncertainty_trials=0)
    plan = client.post("/v1/plans", json=request).json()
    first = client.get(f"/v1/plans/{plan['id']}/schedule.pdf")
    again = client.get(f"/v1/plans/{plan['id']}/schedule.pdf")
    assert first.status_code == again.status_code == 200
    assert first.content == again.content and rendered == [plan["id"]]
    step = plan["steps"][1]
    checkup = client.post(
        f"/v1/plans/{plan['id']}/checkups",
        json={"day": step["day"], "strut_readings_mm": step["strut_readings_mm"]},
    )
    assert checkup.status_code == 201, checkup.text
    with_checkup = client.get(f"/v1/plans/{plan['id']}/schedule.pdf")
    assert with_checkup.status_code == 200 and rendered == [plan["id"]] * 2
