"""The audit log as ``GET /v1/audit`` pages through it."""

from __future__ import annotations

from datetime import datetime

from pydantic import Field

from service.schemas.base import OutputModel

__all__ = [
    "AuditEntry",
    "AuditPage",
]


class AuditEntry(OutputModel):
    """One entry of the audit chain (``service.audit`` says how ``hash`` is computed)."""

    seq: int = Field(..., ge=1, description="Position in the chain: 1, 2, 3, ... without gaps.")
    created_at: datetime = Field(..., description="When it was appended (UTC).")
    request_id: str | None = Field(..., description="X-Request-ID of the request, if any.")
    api_key_id: str | None = Field(
        ..., description="Id of the API key that asked (null: none known, or the command line)."
    )
    action: str = Field(
        ..., description="What was asked: plan.create, plan.read, schedule.read, key.create, ..."
    )
    status: int | None = Field(
        ..., description="HTTP status answered (401/403/409/422: refused); null for the CLI."
    )
    plan_id: str | None = Field(..., description="The plan concerned, if any.")
    subject_key_id: str | None = Field(..., description="The key created or revoked, if any.")
    request_sha256: str = Field(
        ...,
        description=(
            "HMAC-SHA256, under the server's secret (GSFIXATOR_AUDIT_SECRET), of the canonical "
            "request: JSON of {method, path, query, body} with sorted keys and no spaces. "
            "Without the secret it cannot be matched to a guess of what the request held."
        ),
    )
    document_sha256: str | None = Field(
        ..., description="SHA-256 of the plan document stored or served, if any."
    )
    software_version: str = Field(..., description="Version of gsfixator that appended it.")
    prev_hash: str = Field(..., description="hash of the entry before (64 zeros for the first).")
    hash: str = Field(
        ...,
        description=(
            "SHA-256 of this entry in canonical JSON, prev_hash included (refusals and "
            "client_request_id only when set)."
        ),
    )
    refusals: int | None = Field(
        None,
        ge=1,
        description=(
            "How many refused requests (401, 403, 429) of one client this entry stands for: "
            "refusals are written once a minute per client address. Null on other entries."
        ),
    )
    client_request_id: str | None = Field(
        None, description="The X-Request-ID the client sent, if any (request_id is the server's)."
    )


class AuditPage(OutputModel):
    """One page of the audit log, oldest first."""

    items: list[AuditEntry] = Field(..., description="The entries of this page, in chain order.")
    next_cursor: str | None = Field(
        ..., description="Pass as ?cursor= to get the next page; null on the last page."
    )
