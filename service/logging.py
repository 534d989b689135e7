"""Structured logs without patient data: JSON lines in production, readable lines otherwise.

Every line carries the request id of the request it was written for (``request_id``, from
:data:`REQUEST_ID`, which :class:`service.middleware.RequestIdMiddleware` sets). The access log
(``service.access``, one line per request, written by
:class:`service.middleware.AccessLogMiddleware`) names the route's path *template*
(``/v1/plans/{plan_id}``), never the raw path nor the query string, so ``?patient_ref=`` never
reaches a log; request and response bodies are never logged.

Exception messages may quote input (pydantic quotes the offending value), so below ``debug``
(which production refuses) a logged exception shows its types and frames only.
"""

from __future__ import annotations

import json
import logging
import sys
import traceback
from contextvars import ContextVar
from datetime import UTC, datetime
from types import TracebackType
from typing import Any, Final, TextIO

from service.settings import Settings

#: The X-Request-ID of the request being served in this context (``None`` outside requests).
REQUEST_ID: ContextVar[str | None] = ContextVar("gsfixator_request_id", default=None)
#: The ``X-Request-ID`` the client sent with the current request, kept beside the server's.
CLIENT_REQUEST_ID: ContextVar[str | None] = ContextVar("gsfixator_client_request_id", default=None)

#: The ``extra=`` fields of the access log, in the order they are written.
ACCESS_FIELDS: Final = ("method", "path", "status", "duration_ms", "key_id")

_HANDLER_MARK: Final = "_gsfixator_handler"
_ExcInfo = tuple[type[BaseException], BaseException, TracebackType | None]


class RequestIdFilter(logging.Filter):
    """Give every record a ``request_id`` (the current request's, unless it has one)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if getattr(record, "request_id", None) is None:
            record.request_id = REQUEST_ID.get()
        if getattr(record, "client_request_id", None) is None:
            record.client_request_id = CLIENT_REQUEST_ID.get()
        return True


def _exception_lines(exc_info: _ExcInfo, *, messages: bool) -> list[str]:
    """The exception as lines: the full traceback, or (``messages=False``) types and frames."""
    if messages:
        return "".join(traceback.format_exception(*exc_info)).rstrip().splitlines()
    lines: list[str] = []
    exc: BaseException | None = exc_info[1]
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        frames = traceback.extract_tb(exc.__traceback__)
        where = " <- ".join(f"{f.filename}:{f.lineno} in {f.name}" for f in reversed(frames))
        lines.append(f"{type(exc).__module__}.{type(exc).__qualname__} at {where or '?'}")
        exc = exc.__cause__ or exc.__context__
    lines.append("(exception messages are withheld below debug level: they may quote input)")
    return lines


class JsonFormatter(logging.Formatter):
    """One JSON object per line: time, level, logger, message, request_id, access fields."""

    def __init__(self, *, exception_messages: bool) -> None:
        super().__init__()
        self.exception_messages = exception_messages

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
            "request_id": getattr(record, "request_id", None),
        }
        client_request_id = getattr(record, "client_request_id", None)
        if client_request_id is not None:
            entry["client_request_id"] = client_request_id
        for field in ACCESS_FIELDS:
            if hasattr(record, field):
                entry[field] = getattr(record, field)
        if record.exc_info and record.exc_info[0] is not None:
            entry["exception"] = _exception_lines(record.exc_info, messages=self.exception_messages)
        return json.dumps(entry, ensure_ascii=False, default=str)


class TextFormatter(logging.Formatter):
    """``time LEVEL logger [request id] message`` (and the exception below it)."""

    def __init__(self, *, exception_messages: bool) -> None:
        super().__init__("%(asctime)s %(levelname)s %(name)s [%(request_id)s] %(message)s")
        self.exception_messages = exception_messages

    def format(self, record: logging.LogRecord) -> str:
        if getattr(record, "request_id", None) is None:
            record.request_id = "-"
        client_request_id = getattr(record, "client_request_id", None)
        shown = str(getattr(record, "request_id", "-"))
        if client_request_id is not None and " client=" not in shown:
            record.request_id = f"{shown} client={client_request_id}"
        exc_info, record.exc_info, record.exc_text = record.exc_info, None, None
        try:
            text = super().format(record)
        finally:
            record.exc_info = exc_info
        if exc_info and exc_info[0] is not None:
            lines = _exception_lines(exc_info, messages=self.exception_messages)
            text += "\n" + "\n".join("    " + line for line in lines)
        return text


def configure(settings: Settings, stream: TextIO | None = None) -> logging.Handler:
    """Send the process's logs to ``stream`` (standard error) in the format of ``settings.env``.

    Replaces the handler an earlier call installed (so it can be called again); turns off
    ``uvicorn.access``, whose lines carry the raw path and query. Returns the handler.
    """
    debug = settings.log_level == "debug"
    formatter: logging.Formatter
    if settings.env == "production":
        formatter = JsonFormatter(exception_messages=debug)
    else:
        formatter = TextFormatter(exception_messages=debug)
    handler = logging.StreamHandler(stream if stream is not None else sys.stderr)
    handler.setFormatter(formatter)
    handler.addFilter(RequestIdFilter())
    setattr(handler, _HANDLER_MARK, True)
    root = logging.getLogger()
    for old in [h for h in root.handlers if getattr(h, _HANDLER_MARK, False)]:
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(settings.log_level.upper())
    quiet_uvicorn_access()
    # Alembic announces each of its plugins at info ("setup plugin ...") when it is imported.
    logging.getLogger("alembic.runtime.plugins").setLevel(logging.WARNING)
    for name in ("uvicorn", "uvicorn.error"):
        logger = logging.getLogger(name)
        logger.handlers.clear()
        logger.propagate = True
    return handler


def configure_once(settings: Settings) -> None:
    """:func:`configure` unless the process's logs are configured already.

    ``gsfixator serve`` configures them before uvicorn starts; with ``--workers N`` uvicorn
    starts N fresh processes that only import the application, and each calls this from the
    application's lifespan, so their lines are JSON in production too."""
    if not any(getattr(h, _HANDLER_MARK, False) for h in logging.getLogger().handlers):
        configure(settings)


def quiet_uvicorn_access() -> None:
    """Silence uvicorn's access log (raw paths with queries); ``service.access`` replaces it."""
    logging.getLogger("uvicorn.access").disabled = True
