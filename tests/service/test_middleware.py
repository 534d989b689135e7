"""The body limit counts what streams in, chunk by chunk, at the ASGI level."""

from __future__ import annotations

import asyncio
import json
import uuid
from typing import Any

from starlette.types import Message, Receive, Scope, Send

from service.middleware import BodyLimitMiddleware, RequestIdMiddleware


def run(
    app: Any, chunks: list[bytes], headers: list[tuple[bytes, bytes]] | None = None
) -> list[Message]:
    sent: list[Message] = []
    pending = [
        {"type": "http.request", "body": chunk, "more_body": i < len(chunks) - 1}
        for i, chunk in enumerate(chunks)
    ]
    scope: Scope = {"type": "http", "method": "POST", "path": "/x", "headers": headers or []}

    async def receive() -> Message:
        return pending.pop(0) if pending else {"type": "http.disconnect"}

    async def send(message: Message) -> None:
        sent.append(message)

    asyncio.run(app(scope, receive, send))
    return sent


class Echo:
    """Reads the whole body, answers 200 with its length; or 400 if reading fails."""

    def __init__(self) -> None:
        self.read = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            while True:
                message = await receive()
                self.read += len(message.get("body", b""))
                if not message.get("more_body"):
                    break
            status = 200
        except Exception:
            status = 400  # what a framework does with a failed read
        await send({"type": "http.response.start", "status": status, "headers": []})
        await send({"type": "http.response.body", "body": b"%d" % self.read})


def test_streamed_chunks_over_the_limit_are_cut_off_with_413() -> None:
    echo = Echo()
    sent = run(BodyLimitMiddleware(echo, max_body_bytes=100), [b"x" * 40] * 5)
    assert sent[0]["status"] == 413
    assert json.loads(sent[1]["body"])["code"] == "body_too_large"
    assert echo.read == 80  # stopped at the chunk that crossed the limit
    assert len(sent) == 2  # the app's own answer to the aborted read was not sent


def test_streamed_chunks_at_the_limit_pass() -> None:
    sent = run(BodyLimitMiddleware(Echo(), max_body_bytes=100), [b"x" * 50] * 2)
    assert (sent[0]["status"], sent[1]["body"]) == (200, b"100")


def test_declared_length_over_the_limit_is_refused_before_reading() -> None:
    echo = Echo()
    sent = run(BodyLimitMiddleware(echo, max_body_bytes=100), [b"x"], [(b"content-length", b"101")])
    assert sent[0]["status"] == 413 and echo.read == 0


def test_request_id_wraps_the_413() -> None:
    app = RequestIdMiddleware(BodyLimitMiddleware(Echo(), max_body_bytes=10))
    sent = run(app, [b"x" * 11], [(b"x-request-id", b"rid-7")])
    (given,) = [value for name, value in sent[0]["headers"] if name == b"x-request-id"]
    # the server's own id (a UUID4 in hex), never the client's in its place
    assert given != b"rid-7" and uuid.UUID(hex=given.decode()).version == 4
    assert json.loads(sent[1]["body"])["request_id"] == given.decode()
