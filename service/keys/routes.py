"""``/v1/keys``: API keys, managed by keys of role admin (``gsfixator keys`` does the same)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request

from service.auth.dependencies import request_origin, require_roles
from service.auth.principal import Principal
from service.body_checks import ParsedBodyRoute
from service.deps import SessionDep
from service.keys import service as keys
from service.keys.schemas import KeyInfo, KeyList, KeyRequest, NewKeyInfo
from service.problems import HTTPProblem, problem_responses
from service.roles import MANAGE_KEYS
from service.schemas.base import ID_PATTERN

__all__ = ["router"]

# JSON bodies are validated as the body check parsed them (not parsed twice)
router = APIRouter(prefix="/v1/keys", tags=["keys"], route_class=ParsedBodyRoute)

KeyId = Annotated[str, Path(max_length=16, pattern=ID_PATTERN, description="The key's id.")]


def _info(record: keys.KeyRecord) -> KeyInfo:
    return KeyInfo.model_validate(record._asdict())


@router.get(
    "",
    operation_id="list_keys",
    summary="Every API key (never its secret)",
    response_model=KeyList,
    responses=problem_responses(500, 503),
)
def list_keys(
    _: Annotated[Principal, Depends(require_roles(*MANAGE_KEYS, action="key.list"))],
    session: SessionDep,
) -> KeyList:
    """Every key, oldest first, with its role and whether it was revoked."""
    return KeyList(items=[_info(record) for record in keys.list_keys(session)])


@router.post(
    "",
    operation_id="create_key",
    status_code=201,
    summary="Create an API key (its text is shown once, in this answer)",
    response_model=NewKeyInfo,
    responses=problem_responses(400, 413, 422, 500, 503),
)
def create_key(
    principal: Annotated[Principal, Depends(require_roles(*MANAGE_KEYS, action="key.create"))],
    request: Request,
    body: KeyRequest,
    session: SessionDep,
) -> NewKeyInfo:
    """A new key of ``role``; only its SHA-256 is stored, so ``key`` cannot be shown again."""
    new = keys.create(
        session,
        role=body.role,
        name=body.name,
        origin=request_origin(request, principal),
        status=201,
    )
    return NewKeyInfo.model_validate({**new.record._asdict(), "key": new.text})


@router.post(
    "/{key_id}/rotate",
    operation_id="rotate_key",
    status_code=201,
    summary="Make a successor of an API key (same role, name and plans; shown once)",
    response_model=NewKeyInfo,
    responses=problem_responses(404, 409, 422, 500, 503),
)
def rotate_key(
    principal: Annotated[Principal, Depends(require_roles(*MANAGE_KEYS, action="key.rotate"))],
    request: Request,
    key_id: KeyId,
    session: SessionDep,
) -> NewKeyInfo:
    """A new key with the role and name of ``key_id`` that reads the same plans (an
    integration key reads the plans of every key of its owner). ``key_id`` stays valid until
    it is revoked, so the holder can switch without a gap: rotate, deploy, then revoke."""
    try:
        new = keys.rotate(session, key_id, origin=request_origin(request, principal), status=201)
    except keys.RevokedKeyError:
        raise HTTPProblem(
            409,
            "key_revoked",
            f"API key {key_id} is revoked, so it gets no successor (its successor would read "
            "its owner's plans); rotate a key before revoking it, or create a new key.",
            title="Revoked key",
        ) from None
    if new is None:
        raise _no_such_key(key_id)
    return NewKeyInfo.model_validate({**new.record._asdict(), "key": new.text})


@router.post(
    "/{key_id}/revoke",
    operation_id="revoke_key",
    summary="Revoke an API key (at once, for good)",
    response_model=KeyInfo,
    responses=problem_responses(404, 422, 500, 503),
)
def revoke_key(
    principal: Annotated[Principal, Depends(require_roles(*MANAGE_KEYS, action="key.revoke"))],
    request: Request,
    key_id: KeyId,
    session: SessionDep,
) -> KeyInfo:
    """Requests with the key are answered 401 from now on; revoking it again changes nothing."""
    record = keys.revoke(session, key_id, origin=request_origin(request, principal), status=200)
    if record is None:
        raise _no_such_key(key_id)
    return _info(record)


def _no_such_key(key_id: str) -> HTTPProblem:
    return HTTPProblem(
        404, "key_not_found", f"There is no API key with id {key_id!r}.", title="No such key"
    )
