"""The subject of authentication: who is asking. A leaf: it needs nothing but the roles."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from service.roles import Role

__all__ = ["DEVELOPMENT", "Principal"]


@dataclass(frozen=True, slots=True)
class Principal:
    """The caller: an API key (``key_id``, ``name``, ``role``), or :data:`DEVELOPMENT`."""

    key_id: str | None
    name: str
    role: Role | None
    """``None`` only with GSFIXATOR_AUTH=off: every role."""
    owner_id: str | None = None
    """The key's owner (itself unless it was made by rotation: :mod:`service.trust.keys`)."""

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
