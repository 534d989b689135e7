"""API keys as ``/v1/keys`` shows them (never their hash; their text only when created)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from pydantic import Field, StringConstraints

from service.roles import Role
from service.schemas.base import PRINTABLE_LINE_PATTERN, InputModel, OutputModel

__all__ = [
    "KeyInfo",
    "KeyList",
    "KeyRequest",
    "NewKeyInfo",
]


class KeyRequest(InputModel):
    """A key to create."""

    role: Role = Field(..., description="What the key may do.")
    name: Annotated[
        str, StringConstraints(min_length=1, max_length=128, pattern=PRINTABLE_LINE_PATTERN)
    ] = Field(..., description="Who or what will hold it (shown by `gsfixator keys list`).")


class KeyInfo(OutputModel):
    """A key, without its secret."""

    id: str = Field(..., description="The key's public id (logs and the audit log name it).")
    name: str = Field(..., description="Who or what holds it.")
    role: Role = Field(..., description="What it may do.")
    created_at: datetime = Field(..., description="When it was created (UTC).")
    revoked_at: datetime | None = Field(..., description="When it was revoked; null if valid.")
    owner_id: str = Field(
        ...,
        description=(
            "The key whose plans it reads as an integration key: its own id, or for a key made "
            "by rotation the owner of the key it replaced."
        ),
    )


class NewKeyInfo(KeyInfo):
    """A key just created: ``key`` is shown this once and stored nowhere."""

    key: str = Field(..., description="The key itself: send it as Authorization: Bearer <key>.")


class KeyList(OutputModel):
    """Every key, oldest first."""

    items: list[KeyInfo] = Field(..., description="The keys.")
