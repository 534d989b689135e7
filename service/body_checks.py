"""The edges of a JSON request body, checked before FastAPI reads it.

:class:`JsonBodyMiddleware` (pure ASGI) looks at the body of every request to a route that
takes a JSON body and answers a problem (``application/problem+json``, with a ``code``)
instead of letting it through when:

- its ``Content-Type`` is not a JSON media type (:data:`JSON_MEDIA_TYPES`), or is missing
  (curl's ``-d`` sends ``application/x-www-form-urlencoded``): **415**
  ``unsupported_media_type``, naming the media type needed (and ``Accept-Post``);
- it is not UTF-8: **400** ``not_utf8``;
- it is not JSON: **400** ``invalid_json``, with the character where it breaks;
- an object has a key twice, at any depth: **400** ``duplicate_key``, naming the key and its
  JSON pointer (JSON parsers disagree on which of the two wins; this service takes neither);
- it nests arrays and objects deeper than :data:`MAX_NESTING`: **400** ``nesting_too_deep``;
- it holds an integer longer than Python converts (``sys.get_int_max_str_digits()``,
  4300 digits): **400** ``number_too_large``.

An empty body is let through (the route answers 422: the body is required). :func:`parse_json`
does the same checks on bytes for the command line (``gsfixator plan``), so it prints the very
problems the API sends.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable, Coroutine, Iterable, Mapping
from typing import Any, Final

import anyio.to_thread
from fastapi import Request, Response
from fastapi.params import Form
from fastapi.routing import APIRoute
from starlette.datastructures import Headers
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.problems import json_pointer, problem, send_problem, validation_problem
from service.route_index import RouteIndex

#: The media types a JSON body may be sent as, the one place that lists them: exact types, or
#: ``application/*+json`` for every structured-syntax suffix (RFC 6839). A type that needs its
#: own handling (``application/fhir+json``, say) goes here, before the wildcard.
JSON_MEDIA_TYPES: Final[tuple[str, ...]] = ("application/json", "application/*+json")

#: Bodies longer than this are parsed in a worker thread: parsing a megabyte takes tens of
#: milliseconds, which the event loop (and every other request) must not wait for.
PARSE_IN_THREAD_BYTES: Final = 64 * 1024
#: Key of ``scope["state"]`` holding the JSON document of a body the middleware checked.
PARSED_BODY: Final = "json_body"

#: Deepest nesting of arrays and objects a body may have (a plan request needs 4).
MAX_NESTING: Final = 32

#: ``charset`` values a JSON body may declare: JSON is UTF-8 (RFC 8259, section 8.1).
_UTF8_CHARSETS: Final = frozenset({"utf-8", "utf8"})

_MEDIA_TYPE: Final = re.compile(r"^[a-z0-9!#$&^_.+-]+/[a-z0-9!#$&^_.+-]+$")


class BodyProblem(Exception):
    """A body refused at its edges; ``body`` is the problem, ``headers`` go with it."""

    def __init__(self, body: dict[str, Any], headers: Mapping[str, str] | None = None) -> None:
        super().__init__(body["detail"])
        self.body = body
        self.headers = dict(headers or {})


# --- media type -------------------------------------------------------------------------------


def is_json_media_type(media_type: str) -> bool:
    """Whether ``media_type`` (lower case, no parameters) is one of :data:`JSON_MEDIA_TYPES`."""
    if not _MEDIA_TYPE.match(media_type):
        return False
    kind, _, subtype = media_type.partition("/")
    for accepted in JSON_MEDIA_TYPES:
        accepted_kind, _, accepted_subtype = accepted.partition("/")
        if kind != accepted_kind:
            continue
        if accepted_subtype.startswith("*+"):
            suffix = accepted_subtype[1:]
            if subtype.endswith(suffix) and len(subtype) > len(suffix):
                return True
        elif subtype == accepted_subtype:
            return True
    return False


def check_content_type(content_type: str | None, method: str) -> None:
    """Raise :class:`BodyProblem` (415) unless ``content_type`` is a JSON media type."""
    needed = " or ".join(JSON_MEDIA_TYPES)
    header = "Accept-Patch" if method == "PATCH" else "Accept-Post"
    headers = {header: ", ".join(JSON_MEDIA_TYPES)}
    if not content_type or not content_type.strip():
        raise BodyProblem(
            _unsupported(
                f"The request has a body but no Content-Type; send Content-Type: {needed}."
            ),
            headers,
        )
    media_type, *parameters = (part.strip() for part in content_type.split(";"))
    media_type = media_type.lower()
    if not is_json_media_type(media_type):
        raise BodyProblem(
            _unsupported(
                f"The body is sent as {media_type or '(empty)'}; this operation takes JSON: "
                f"send Content-Type: {needed}."
            ),
            headers,
        )
    for parameter in parameters:
        name, _, value = parameter.partition("=")
        charset = value.strip().strip('"').lower()
        if name.strip().lower() == "charset" and charset not in _UTF8_CHARSETS:
            raise BodyProblem(
                _unsupported(
                    f"The body is declared as charset={charset or '(empty)'}; JSON is UTF-8: "
                    f"send Content-Type: {media_type} (or charset=utf-8)."
                ),
                headers,
            )


def _unsupported(detail: str) -> dict[str, Any]:
    body = problem(
        415, code="unsupported_media_type", title="Unsupported media type", detail=detail
    )
    body["accepted_media_types"] = list(JSON_MEDIA_TYPES)
    return body


# --- the body ---------------------------------------------------------------------------------


class _Duplicated(dict[str, Any]):
    """An object of the body that had a key more than once (the first such key in ``key``)."""

    key: str = ""


def _object_hook(found: list[bool]) -> Any:
    """``object_pairs_hook`` of :func:`json.loads`: a dict, marked if a key came twice."""

    def make(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        result = dict(pairs)
        if len(result) == len(pairs):
            return result
        found.append(True)
        marked = _Duplicated(result)
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                marked.key = key
                break
            seen.add(key)
        return marked

    return make


def parse_json(raw: bytes) -> Any:
    """The JSON document of a request body; raises :class:`BodyProblem` (400) naming what is
    wrong with it (not UTF-8, not JSON, a key twice, too deep, an integer too long)."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BodyProblem(
            problem(
                400,
                code="not_utf8",
                title="The request body is not UTF-8",
                detail=(
                    f"The request body is not UTF-8 text (byte 0x{raw[exc.start]:02x} at byte "
                    f"{exc.start} cannot start or continue a character); send JSON as UTF-8."
                ),
            )
        ) from None
    text = text.removeprefix("\ufeff")  # a byte order mark may be ignored (RFC 8259, 8.1)
    duplicates: list[bool] = []
    try:
        data = json.loads(text, object_pairs_hook=_object_hook(duplicates))
    except json.JSONDecodeError as exc:
        error = {"type": "json_invalid", "loc": ("body", exc.pos), "ctx": {"error": exc.msg}}
        raise BodyProblem(validation_problem([error])) from None
    except RecursionError:
        raise BodyProblem(_too_deep()) from None
    except ValueError as exc:  # int(): more digits than sys.get_int_max_str_digits()
        if "digits" not in str(exc):
            raise
        limit = sys.get_int_max_str_digits()
        raise BodyProblem(
            problem(
                400,
                code="number_too_large",
                title="A number of the request body is too large",
                detail=(
                    f"The request body has an integer of more than {limit} digits; no field "
                    "of this API takes one."
                ),
                values={"max_digits": limit},
            )
        ) from None
    # Only a document with that many brackets can nest that deep (the common case is cheap).
    if duplicates or text.count("[") + text.count("{") > MAX_NESTING:
        _check_structure(data)
    return data


def _check_structure(data: Any) -> None:
    """Walk the document in order: the first duplicate key or nesting past the limit."""
    stack: list[tuple[Any, tuple[str | int, ...]]] = [(data, ())]
    while stack:
        value, path = stack.pop()
        if len(path) >= MAX_NESTING:
            raise BodyProblem(_too_deep(json_pointer(path)))
        children: Iterable[tuple[str | int, Any]]
        if isinstance(value, dict):
            if isinstance(value, _Duplicated):
                pointer = json_pointer((*path, value.key))
                raise BodyProblem(_duplicate(value.key, pointer))
            children = value.items()
        elif isinstance(value, list):
            children = enumerate(value)
        else:
            continue
        nested = [
            (child, (*path, key)) for key, child in children if isinstance(child, (dict, list))
        ]
        stack.extend(reversed(nested))


def _duplicate(key: str, pointer: str) -> dict[str, Any]:
    detail = f"The key {key!r} appears more than once in the same object ({pointer}); send it once."
    return problem(
        400,
        code="duplicate_key",
        title="A key of the request body appears twice",
        detail=detail,
        errors=[{"pointer": pointer, "detail": detail, "code": "duplicate_key"}],
    )


def _too_deep(pointer: str | None = None) -> dict[str, Any]:
    where = f" (at {pointer})" if pointer else ""
    return problem(
        400,
        code="nesting_too_deep",
        title="The request body nests too deep",
        detail=(
            f"The request body nests arrays and objects more than {MAX_NESTING} levels "
            f"deep{where}; no request of this API needs more than a few."
        ),
        values={"max_nesting": MAX_NESTING},
    )


# --- ASGI -------------------------------------------------------------------------------------


def _takes_json_body(route: Any) -> bool:
    declared = getattr(route, "original_route", route)
    if not isinstance(declared, APIRoute) or declared.body_field is None:
        return False
    return not isinstance(declared.body_field.field_info, Form)


class JsonBodyMiddleware:
    """Check the body of each request to a route that takes a JSON body (see the module
    docstring); the body is read whole (inside the size limit of
    :class:`service.middleware.BodyLimitMiddleware`) and handed on unchanged, and the document
    it holds is kept in ``scope["state"]`` (:data:`PARSED_BODY`) so that nothing parses it
    again (:class:`ParsedBodyRoute`, the audit log's request hash). A body over
    :data:`PARSE_IN_THREAD_BYTES` is parsed in a worker thread, not on the event loop."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app
        self._index = RouteIndex(_takes_json_body, False)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not self._index.of(scope):
            await self.app(scope, receive, send)
            return
        messages: list[Message] = []
        chunks: list[bytes] = []
        while True:
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request":
                break  # the client went away: hand on what came
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        raw = b"".join(chunks)
        if raw:
            try:
                check_content_type(Headers(scope=scope).get("content-type"), scope["method"])
                if len(raw) > PARSE_IN_THREAD_BYTES:
                    document = await anyio.to_thread.run_sync(parse_json, raw)
                else:
                    document = parse_json(raw)
                scope.setdefault("state", {})[PARSED_BODY] = document
            except BodyProblem as refused:
                await send_problem(scope, send, refused.body, refused.headers)
                return

        async def replay() -> Message:
            return messages.pop(0) if messages else await receive()

        await self.app(scope, replay, send)


_UNPARSED: Final = object()


class _ParsedBodyRequest(Request):
    """A request whose :meth:`json` is the document :class:`JsonBodyMiddleware` parsed."""

    async def json(self) -> Any:
        document = self.scope.get("state", {}).get(PARSED_BODY, _UNPARSED)
        return await super().json() if document is _UNPARSED else document


class ParsedBodyRoute(APIRoute):
    """The route class of the routers whose operations take a JSON body: FastAPI validates
    the document the middleware parsed instead of parsing the body a second time."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def handle(request: Request) -> Response:
            return await handler(_ParsedBodyRequest(request.scope, request.receive))

        return handle
