"""Phones, tablets and keyboards, in a real headless Chromium: explicit accessibility checks.

- Contrast: every piece of text on the plan page, the planning form and a check-up page has
  a contrast ratio of at least 4.5:1 against the background it is drawn on (WCAG 2.x
  relative luminance, computed here from the computed colours; SVG text by its fill).
- Labels: every input and select has a label.
- Keyboard: every stop of the planning form, reached with Tab, is in the viewport, not under
  the sticky Create/Preview bar, and shows a focus outline.
- A 390 px phone: the page does not scroll sideways, and the schedule's step and date
  columns stay in view when the table is scrolled across.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path
from typing import Any

import pytest

from tests.service.conftest import KeyMaker, bearer
from tests.web.live import LiveServer, sign_in

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "plan-right-tibia.json"

#: Each text-bearing element's contrast ratio against the first opaque background behind it
#: (WCAG 2.x: (L1 + 0.05) / (L2 + 0.05) of the relative luminances).
CONTRAST = """() => {
  const rgb = (text) => (text.match(/[\\d.]+/g) || []).map(Number);
  const lum = ([r, g, b]) => {
    const c = [r, g, b].map((v) => {
      v /= 255;
      return v <= 0.03928 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4);
    });
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
  };
  const background = (element) => {
    for (let e = element; e; e = e.parentElement) {
      const c = rgb(getComputedStyle(e).backgroundColor);
      if (c.length === 3 || (c.length === 4 && c[3] > 0.5)) return c.slice(0, 3);
    }
    return [255, 255, 255];
  };
  const low = [];
  for (const element of document.querySelectorAll("body *")) {
    const own = [...element.childNodes].some((n) => n.nodeType === 3 && n.textContent.trim());
    if (!own || !element.getClientRects().length) continue;
    const style = getComputedStyle(element);
    if (style.visibility === "hidden" || style.display === "none") continue;
    if (element.closest(".visually-hidden, [hidden], option, script, style, noscript")) continue;
    const inSvg = element instanceof SVGElement;
    const fg = inSvg ? rgb(style.fill) : rgb(style.color);
    const bg = inSvg ? background(element.closest("svg")) : background(element);
    const [a, b] = [lum(fg.slice(0, 3)), lum(bg)];
    const ratio = (Math.max(a, b) + 0.05) / (Math.min(a, b) + 0.05);
    if (ratio < 4.5) {
      low.push([element.tagName, element.textContent.trim().slice(0, 40), ratio.toFixed(2)]);
    }
  }
  return low;
}"""

UNLABELLED = """() => [...document.querySelectorAll('input:not([type=hidden]), select')]
  .filter(e => !e.disabled && !(e.labels && e.labels.length) && !e.getAttribute('aria-label'))
  .map(e => e.name || e.id)"""


def _plan(page: Any, live: LiveServer, module_keys: KeyMaker) -> str:
    request = json.loads(EXAMPLE.read_text("utf-8"))
    request["patient_ref"] = f"MRN-A{uuid.uuid4().hex[:8]}"
    request["correction"]["uncertainty_trials"] = 0
    answer = page.context.request.post(
        f"{live.url}/v1/plans",
        data=json.dumps(request),
        headers={**bearer(module_keys("integration")), "Content-Type": "application/json"},
    )
    assert answer.status == 201, answer.text()
    return str(json.loads(answer.text())["id"])


def test_contrast_and_labels_on_the_plan_page_and_the_form(
    page: Any, live: LiveServer, module_keys: KeyMaker
) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    plan_id = _plan(page, live, module_keys)
    for url in (f"/app/plans/{plan_id}", "/app/plans/new", f"/app/plans/{plan_id}/checkups/new"):
        page.goto(f"{live.url}{url}")
        assert page.evaluate(CONTRAST) == [], url
        assert page.evaluate(UNLABELLED) == [], url


def test_every_keyboard_stop_of_the_form_is_in_view_with_its_focus_shown(
    page: Any, live: LiveServer, module_keys: KeyMaker
) -> None:
    sign_in(page, live.url, module_keys("clinician"))
    page.goto(f"{live.url}/app/plans/new")
    page.locator("#f-patient_ref").focus()
    hidden, unmarked, seen = [], [], 0
    for _ in range(200):
        page.keyboard.press("Tab")
        stop = page.evaluate(
            """() => {
              const e = document.activeElement;
              if (!e || !e.closest('form')) return null;
              const r = e.getBoundingClientRect();
              const bar = document.querySelector('.form-actions').getBoundingClientRect();
              const inBar = !!e.closest('.form-actions');
              const s = getComputedStyle(e);
              return {
                name: e.name || e.id || e.textContent.trim(),
                covered: !inBar && r.bottom > bar.top && r.top < bar.bottom,
                outside: r.bottom > innerHeight || r.top < 0,
                outline: s.outlineStyle !== 'none' && parseFloat(s.outlineWidth) >= 2,
                last: inBar && e.classList.contains('primary'),
              };
            }"""
        )
        if stop is None:
            continue
        seen += 1
        if stop["covered"] or stop["outside"]:
            hidden.append(stop["name"])
        if not stop["outline"]:
            unmarked.append(stop["name"])
        if stop["last"]:
            break
    assert seen > 40  # the whole form was walked
    assert (hidden, unmarked) == ([], [])


def test_a_phone_keeps_the_schedules_step_and_date_in_view(
    browser: Any, live: LiveServer, module_keys: KeyMaker
) -> None:
    context = browser.new_context(viewport={"width": 390, "height": 844})
    page = context.new_page()
    try:
        sign_in(page, live.url, module_keys("clinician"))
        plan_id = _plan(page, live, module_keys)
        page.goto(f"{live.url}/app/plans/{plan_id}")
        overflow = page.evaluate(
            "document.documentElement.scrollWidth - document.documentElement.clientWidth"
        )
        assert overflow <= 0
        wrap = page.locator(".table-wrap:has(table.schedule)")
        wrap.evaluate("w => { w.scrollLeft = 400; }")
        box = wrap.bounding_box()
        row = page.locator("table.schedule tbody tr:not(.instr)").nth(3)
        for k in (0, 1):  # the step number and the date
            cell = row.locator("td").nth(k).bounding_box()
            assert box["x"] - 1 <= cell["x"] < box["x"] + box["width"] / 2, k
    finally:
        context.close()
