"""The admin's keys page in Chromium: create a key (its text shown once), rotate it (the
successor's text shown once, same role, name and owner), revoke the old one; a revoked key
offers no rotation, and its successor signs in while it does not.
"""

from __future__ import annotations

import uuid
from typing import Any

from service.keys import service as keys
from tests.service.conftest import KeyMaker
from tests.web.live import LiveServer, sign_in


def _new_key_text(page: Any) -> str:
    text = str(page.locator("#new-key").input_value())
    assert keys.key_id_of(text) is not None, text
    return text


def _row(page: Any, key_id: str) -> Any:
    return page.locator("table.keys tr", has=page.locator(f"code:text-is('{key_id}')")).first


def test_create_rotate_and_revoke_a_key(
    page: Any, browser: Any, live: LiveServer, module_keys: KeyMaker
) -> None:
    sign_in(page, live.url, module_keys("admin"))
    answer = page.goto(f"{live.url}/app/keys")
    assert answer is not None and answer.status == 200
    name = f"ward system {uuid.uuid4().hex[:6]}"
    page.get_by_label("Name").fill(name)
    page.get_by_label("Role").select_option("integration")
    page.get_by_role("button", name="Create").click()
    page.wait_for_load_state()
    created = _new_key_text(page)
    created_id = keys.key_id_of(created)
    assert created_id is not None
    assert page.get_by_text("It is shown this once").is_visible()
    # shown once: the list shows its id, never its text, and the page again has no text
    page.goto(f"{live.url}/app/keys")
    assert page.locator("#new-key").count() == 0
    assert created not in page.content()
    row = _row(page, created_id)
    assert name in row.inner_text()

    row.get_by_role("button", name=f"Rotate key {created_id}").click()
    page.wait_for_load_state()
    successor = _new_key_text(page)
    successor_id = keys.key_id_of(successor)
    assert successor_id not in (None, created_id)
    cells = _row(page, str(successor_id)).inner_text()
    assert name in cells and "integration" in cells and created_id in cells  # its owner

    _row(page, created_id).get_by_role("button", name=f"Revoke key {created_id}").click()
    page.wait_for_load_state()
    revoked_row = _row(page, created_id)
    assert "revoked" in (revoked_row.get_attribute("class") or "")
    assert revoked_row.get_by_role("button").count() == 0  # neither rotate nor revoke

    # the successor signs in; the revoked key does not
    other = browser.new_context()
    try:
        tab = other.new_page()
        sign_in(tab, live.url, successor)
        assert tab.get_by_role("button", name="Sign out").is_visible()
        tab.get_by_role("button", name="Sign out").click()
        tab.wait_for_load_state()
        sign_in(tab, live.url, created)
        assert tab.get_by_text("This API key was revoked.").is_visible()
    finally:
        other.close()
