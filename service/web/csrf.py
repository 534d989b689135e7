"""CSRF tokens: every form of the pages carries one, and a post without the right one is refused.

The token is an HMAC of a secret the browser holds in an HttpOnly cookie: the session token
once signed in (so the token changes with every session and needs no storage), before that a
random pre-session secret (the sign-in form's double-submit cookie). A page from another site
can neither read the cookie nor the token, and a SameSite=Strict cookie is not even sent
with its posts.

The pre-session secret is signed by the server (:func:`new_secret`, :func:`verified_secret`):
a cookie planted by someone else (from a sibling subdomain, say) is not one the server drew,
so it is refused and replaced, and a forged sign-in form (login CSRF) cannot carry its token.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from typing import Final

__all__ = [
    "FIELD",
    "PRESESSION_COOKIE",
    "matches",
    "new_secret",
    "token_for",
    "verified_secret",
]

#: Name of the hidden form field that carries the token.
FIELD: Final = "csrf_token"
#: Cookie of the pre-session secret (the sign-in form, and every form with GSFIXATOR_AUTH=off).
PRESESSION_COOKIE: Final = "gsfx_csrf"
_PURPOSE: Final = b"gsfixator web form"


_SIGNING_PURPOSE: Final = b"gsfixator pre-session secret"


def _signature(key: bytes, nonce: str) -> str:
    signing_key = hmac.new(key, _SIGNING_PURPOSE, hashlib.sha256).digest()
    return hmac.new(signing_key, nonce.encode("ascii"), hashlib.sha256).hexdigest()


def new_secret(key: bytes) -> str:
    """A new pre-session secret: 256 random bits and their signature under the server's
    ``key`` (:func:`service.auth.dependencies.request_hash_key`)."""
    nonce = secrets.token_urlsafe(32)
    return f"{nonce}.{_signature(key, nonce)}"


def verified_secret(key: bytes, cookie: str | None) -> str | None:
    """``cookie`` if it is a pre-session secret this server signed, else ``None``."""
    if not cookie or len(cookie) > 128 or not cookie.isascii():
        return None
    nonce, _, signature = cookie.partition(".")
    if len(nonce) < 32 or not hmac.compare_digest(_signature(key, nonce), signature):
        return None
    return cookie


def token_for(secret: str) -> str:
    """The form token of ``secret`` (hex HMAC-SHA256)."""
    return hmac.new(secret.encode("utf-8"), _PURPOSE, hashlib.sha256).hexdigest()


def matches(secret: str | None, given: str | None) -> bool:
    """Whether ``given`` is the token of ``secret`` (constant-time); never for a missing one."""
    if not secret or not given:
        return False
    return hmac.compare_digest(token_for(secret), given)
