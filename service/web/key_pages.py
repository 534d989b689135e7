"""The API keys' page: every key (never a secret), and a key created, rotated or revoked
(``key.*``, as ``/v1/keys``)."""

from __future__ import annotations

import re
from typing import Annotated, Final

from fastapi import APIRouter, Depends, Request, Response
from sqlalchemy.orm import Session

from service.auth.dependencies import request_origin
from service.deps import SessionDep
from service.keys import service as keys
from service.roles import ROLES
from service.web.access import Caller, FormDep, page
from service.web.pages import PREFIX, redirect, render
from service.web.roles import KEYS_PAGE

__all__ = ["router"]

router = APIRouter(prefix=PREFIX, include_in_schema=False)

KeyLister = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.list"))]
KeyCreator = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.create"))]
KeyRevoker = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.revoke"))]
KeyRotator = Annotated[Caller, Depends(page(*KEYS_PAGE, action="key.rotate"))]
_KEY_ID: Final = re.compile(r"^[0-9a-f]{12}$")


def _keys_page(
    request: Request,
    caller: Caller,
    session: Session,
    *,
    new_key: keys.NewKey | None = None,
    error: str | None = None,
    status: int = 200,
) -> Response:
    context = {
        "keys": keys.list_keys(session),
        "new_key": new_key,
        "error": error,
        # not "roles": that is the templates' global of who may use what (base.html.j2)
        "key_roles": ROLES,
    }
    return render(request, "keys.html.j2", caller, context, status=status)


@router.get("/keys", name="web_keys")
def keys_page(request: Request, caller: KeyLister, session: SessionDep) -> Response:
    """Every API key (never a secret); create, rotate and revoke."""
    return _keys_page(request, caller, session)


@router.post("/keys", name="web_create_key")
def create_key(
    request: Request, caller: KeyCreator, form: FormDep, session: SessionDep
) -> Response:
    """A new key, shown once on the answer."""
    role = form.get("role", "")
    try:
        name = keys.check_name(form.get("name", ""))
        if role not in ROLES:
            raise ValueError(f"role must be one of {', '.join(ROLES)}")
    except ValueError as exc:
        return _keys_page(request, caller, session, error=str(exc), status=422)
    new = keys.create(
        session,
        role=role,
        name=name,
        origin=request_origin(request, caller.principal),
        status=200,
    )
    return _keys_page(request, caller, session, new_key=new)


@router.post("/keys/{key_id}/revoke", name="web_revoke_key")
def revoke_key(request: Request, caller: KeyRevoker, key_id: str, session: SessionDep) -> Response:
    """Revoke a key at once (its sessions end with it)."""
    record = (
        keys.revoke(session, key_id, origin=request_origin(request, caller.principal), status=303)
        if _KEY_ID.match(key_id)
        else None
    )
    if record is None:
        return _keys_page(request, caller, session, error="There is no such key.", status=404)
    return redirect(f"{PREFIX}/keys")


@router.post("/keys/{key_id}/rotate", name="web_rotate_key")
def rotate_key(request: Request, caller: KeyRotator, key_id: str, session: SessionDep) -> Response:
    """A successor of a key (same role, name and plans), shown once."""
    try:
        new = (
            keys.rotate(
                session, key_id, origin=request_origin(request, caller.principal), status=200
            )
            if _KEY_ID.match(key_id)
            else None
        )
    except keys.RevokedKeyError:
        error = (
            f"Key {key_id} is revoked, so it gets no successor (the successor would read its "
            "owner's plans). Rotate a key before revoking it, or create a new key."
        )
        return _keys_page(request, caller, session, error=error, status=409)
    if new is None:
        return _keys_page(request, caller, session, error="There is no such key.", status=404)
    return _keys_page(request, caller, session, new_key=new)
