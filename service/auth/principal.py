"""The subject of authentication: who is asking (:class:`Principal`), the stored key a credential
names (:class:`KeyRecord`) and where a request came from (:class:`Origin`, what an audit entry
records of it). A leaf: it needs nothing but the roles and the canonical hashes."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Final, NamedTuple

from service.auth.canonical import canonical_json, sha256_hex
from service.roles import Role

__all__ = ["DEVELOPMENT", "KeyRecord", "Origin", "Principal"]


@dataclass(frozen=True, slots=True)
class Principal:
    """The caller: an API key (``key_id``, ``name``, ``role``), or :data:`DEVELOPMENT`."""

    key_id: str | None
    name: str
    role: Role | None
    """``None`` only with GSFIXATOR_AUTH=off: every role."""
    owner_id: str | None = None
    """The key's owner (itself unless it was made by rotation: :mod:`service.keys.service`)."""

    @property
    def reads_only_its_owners(self) -> bool:
        """Whether this caller sees only the plans of its owner's keys (an integration key)."""
        return self.role == "integration"

    def may_read(self, created_by: str | None, owner_of: Callable[[str], str | None]) -> bool:
        """Whether this caller may read a plan created by key ``created_by``: an integration
        key reads the plans of its owner's keys (its own, and those of the keys it replaced
        by rotation), every other reading role reads all. ``owner_of`` gives a key's owner."""
        if self.role != "integration":
            return True
        if created_by is None:
            return False
        if created_by == self.key_id:
            return True  # the common case needs no lookup
        return self.owner_id is not None and owner_of(created_by) == self.owner_id


#: The caller of every request when GSFIXATOR_AUTH=off.
DEVELOPMENT: Final = Principal(key_id=None, name="GSFIXATOR_AUTH=off", role=None)


class KeyRecord(NamedTuple):
    """A stored key (the hash is never shown)."""

    id: str
    name: str
    role: Role
    created_at: datetime
    revoked_at: datetime | None
    owner_id: str
    """The key whose plans it reads as an integration key: its own id unless it was made by
    rotation, then its predecessor's owner."""


@dataclass(frozen=True, slots=True)
class Origin:
    """Who asked, and what: the parts of an entry that come from the request (or command)."""

    api_key_id: str | None
    request_id: str | None
    request_sha256: str
    client_request_id: str | None = None
    """The X-Request-ID the client sent (``request_id`` is the server's own)."""

    @classmethod
    def of_command(cls, command: Mapping[str, Any]) -> Origin:
        """The origin of a command line action (``command`` is its canonical form)."""
        return cls(None, None, sha256_hex(canonical_json(dict(command))))
