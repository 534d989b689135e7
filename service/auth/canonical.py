"""Canonical forms and their hashes: the same value, however it is spelt, hashes the same.

The audit chain hashes its entries (:func:`canonical_json`) and the requests it records
(:func:`canonical_request`) in these forms. A request's hash is keyed (HMAC-SHA256) with the
server's secret, ``GSFIXATOR_AUDIT_SECRET``: a request may name a patient, and a plain hash
of it could be confirmed by hashing guesses (docs/security.md).
"""

from __future__ import annotations

import hashlib
import hmac
import json
from collections.abc import Iterable
from typing import Any, Final

__all__ = ["NOT_PARSED", "canonical_json", "canonical_request", "hmac_sha256_hex", "sha256_hex"]


def canonical_json(value: Any) -> bytes:
    """``value`` as canonical JSON: sorted keys, no spaces, UTF-8, no NaN."""
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def sha256_hex(data: bytes | str) -> str:
    """Hex SHA-256 of ``data`` (text is hashed as UTF-8)."""
    return hashlib.sha256(data.encode("utf-8") if isinstance(data, str) else data).hexdigest()


def hmac_sha256_hex(key: bytes, data: bytes) -> str:
    """Hex HMAC-SHA256 of ``data`` under ``key``."""
    return hmac.new(key, data, hashlib.sha256).hexdigest()


#: ``document`` of :func:`canonical_request` when the body was not parsed before.
NOT_PARSED: Final[Any] = object()


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def _body_value(body: bytes) -> Any:
    if not body:
        return None
    try:
        return json.loads(body, parse_constant=_refuse_constant)
    except (ValueError, RecursionError):
        return _unparsed(body)


def _unparsed(body: bytes) -> dict[str, str]:
    return {"unparsed_body_sha256": sha256_hex(body)}


def canonical_request(
    method: str,
    path: str,
    query: Iterable[tuple[str, str]],
    body: bytes,
    *,
    key: bytes,
    document: Any = NOT_PARSED,
) -> str:
    """Hex HMAC-SHA256, under ``key``, of the canonical JSON of ``{"method", "path", "query",
    "body"}``.

    ``query`` becomes sorted ``[name, value]`` pairs; ``body`` its parsed JSON (``null`` when
    empty; ``{"unparsed_body_sha256": ...}`` when it is not JSON, or JSON that cannot be
    written back canonically, e.g. NaN or nested too deep). ``document`` is the body's JSON
    when it was parsed already (by :class:`service.body_checks.JsonBodyMiddleware`), so it is
    not parsed again. The same request, whatever its key order or spacing, has the same hash.
    """
    envelope = {
        "method": method.upper(),
        "path": path,
        "query": sorted([name, value] for name, value in query),
        "body": (_body_value(body) if document is NOT_PARSED else document) if body else None,
    }
    try:
        return hmac_sha256_hex(key, canonical_json(envelope))
    except (ValueError, RecursionError):
        return hmac_sha256_hex(key, canonical_json({**envelope, "body": _unparsed(body)}))
