"""The keys page without a browser: it opens, and its forms answer pages (never a 500); a key
created or rotated there is shown once; a revoked key is not rotated."""

from __future__ import annotations

import re
from collections.abc import Callable

from fastapi.testclient import TestClient

from service.keys import service as keys
from tests.service.conftest import KeyMaker
from tests.web.conftest import csrf_of, signed_in

_KEY_TEXT = re.compile(r'id="new-key"[^>]*value="(gsfx_[^"]+)"')


def test_create_rotate_and_revoke_from_the_keys_page(
    page_client: Callable[..., TestClient], make_key: KeyMaker
) -> None:
    client = signed_in(page_client(), make_key("admin"))
    listing = client.get("/app/keys")
    assert listing.status_code == 200, listing.text
    token = csrf_of(listing.text)
    created = client.post(
        "/app/keys", data={"csrf_token": token, "name": "lab", "role": "clinician"}
    )
    assert created.status_code == 200, created.text
    (text,) = _KEY_TEXT.findall(created.text)
    key_id = keys.key_id_of(text)
    assert key_id is not None
    assert text not in client.get("/app/keys").text  # shown once
    rotated = client.post(f"/app/keys/{key_id}/rotate", data={"csrf_token": token})
    assert rotated.status_code == 200, rotated.text
    (successor,) = _KEY_TEXT.findall(rotated.text)
    assert keys.key_id_of(successor) not in (None, key_id)
    revoked = client.post(
        f"/app/keys/{key_id}/revoke", data={"csrf_token": token}, follow_redirects=False
    )
    assert revoked.status_code == 303
    again = client.post(f"/app/keys/{key_id}/rotate", data={"csrf_token": token})
    assert again.status_code == 409 and "is revoked" in again.text
    assert not _KEY_TEXT.findall(again.text)
