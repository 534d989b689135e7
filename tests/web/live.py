"""A live service for the browser: the app served by uvicorn in a thread on a free loopback
port, the system's Chromium driven by Playwright, and the steps a clinician takes.

Only ``127.0.0.1`` is bound or called. Chromium is Debian's (``apt-get install chromium``),
launched by path: no browser is downloaded. :func:`chromium_or_skip` skips a test where it or
Playwright is missing, and fails it when ``CI=true``.
"""

from __future__ import annotations

import os
import re
import shutil
import threading
import time
from collections.abc import Mapping
from typing import Any

import pytest
import uvicorn
from fastapi import FastAPI

from service.schemas import Plan
from service.web import forms
from tests.service.procs import LOOPBACK, free_port

__all__ = [
    "LiveServer",
    "chromium_or_skip",
    "fill_checkup_form",
    "fill_plan_form",
    "launch",
    "not_turned",
    "sign_in",
]

CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


class LiveServer:
    """``app`` served on a free loopback port until :meth:`stop`."""

    def __init__(self, app: FastAPI) -> None:
        self.port = free_port()
        self.url = f"http://{LOOPBACK}:{self.port}"
        config = uvicorn.Config(
            app, host=LOOPBACK, port=self.port, log_config=None, access_log=False, lifespan="on"
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the live server did not start")
            time.sleep(0.05)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=15)


def chromium_or_skip() -> str:
    """The system Chromium's path (skip, or fail with ``CI=true``, without it or Playwright)."""
    missing = []
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        missing.append("chromium (Debian: apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright (pip install -e '.[dev]')")
    if missing:
        reason = f"browser tests need {', '.join(missing)}"
        if os.environ.get("CI") == "true":
            pytest.fail(reason)
        pytest.skip(reason)
    assert path is not None
    return path


def launch(playwright: Any, executable: str) -> Any:
    """Headless Chromium (the system's)."""
    return playwright.chromium.launch(
        executable_path=executable, headless=True, args=list(CHROMIUM_ARGS)
    )


def sign_in(page: Any, base_url: str, key: str) -> None:
    """Sign in on the start page with ``key``."""
    page.goto(f"{base_url}/app/")
    page.get_by_label("Your API key").fill(key)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_load_state()


def fill_plan_form(page: Any, request: Mapping[str, Any]) -> None:
    """Type a plan request into the planning form, field by field, as a person would."""
    values = forms.form_values(request)
    # the choices first: they show (and enable) the fields of the options chosen
    page.check(f'input[name="frame_kind"][value="{values.pop("frame_kind")}"]')
    page.check(f'input[name="deformity_kind"][value="{values.pop("deformity_kind")}"]')
    case = values.pop("/mounting_case", None)
    if case is not None:
        page.check(f'input[name="/mounting_case"][value="{case}"]')
    for name, value in values.items():
        field = page.locator(f'[name="{name}"]')
        if field.count() == 0:
            continue
        if field.evaluate("element => element.tagName") == "SELECT":
            field.select_option(value)
        elif field.get_attribute("readonly") is None:
            field.fill(value)


def not_turned(plan: Plan, day: int) -> tuple[int, list[float]]:
    """A check-up of ``day`` at which one strut was not turned: that strut (1-6, the first
    the day's last adjustment moves by two graduations or more) and the readings found, the
    day's prescribed readings but that strut's the one before (all from the stored plan)."""
    last = [s for s in plan.steps if s.day == day][-1]
    before = plan.steps[last.step - 1]
    strut = next(
        k for k in range(6) if abs(last.strut_readings_mm[k] - before.strut_readings_mm[k]) >= 1.0
    )
    found = list(last.strut_readings_mm)
    found[strut] = before.strut_readings_mm[strut]
    return strut + 1, found


def fill_checkup_form(page: Any, day: int, readings: list[float]) -> None:
    """Type a check-up into its form, as a nurse's readings are typed: the day, then each
    strut's reading at the field labelled with its number (and clip colour)."""
    page.get_by_label("Day of the plan").fill(str(day))
    for k, reading in enumerate(readings):
        page.get_by_label(re.compile(rf"^Strut {k + 1} \(")).fill(f"{reading:g}")
