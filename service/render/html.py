"""The prescription as a printable A4 HTML page (Jinja2, autoescaped; plots as inline SVG).

The page needs nothing from outside: styles and plots are inline, there is no script, and a
Content-Security-Policy meta tag (and the route's header) forbids loading anything.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from functools import lru_cache

from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape
from markupsafe import Markup

from service.render import plot
from service.render.parts import Part
from service.render.view import prescription
from service.schemas import Plan
from service.schemas.checkup import CheckupOut

__all__ = [
    "CONTENT_SECURITY_POLICY",
    "MEDIA_TYPE",
    "css_string",
    "render_html",
    "svg_font_size",
    "svg_number",
]

MEDIA_TYPE = "text/html; charset=utf-8"
#: No script, nothing fetched: only the page's own inline styles (and SVG).
CONTENT_SECURITY_POLICY = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"


def css_string(text: str) -> Markup:
    """``text`` as the body of a CSS string: everything but letters, digits and spaces is a
    hex escape (ended by the one space CSS consumes), so nothing can close the string or the
    ``<style>`` element."""
    out = []
    for char in text:
        if char.isascii() and (char.isalnum() or char == " "):
            out.append(char)
        else:
            out.append(f"\\{ord(char):06x} ")
    return Markup("".join(out))


def svg_number(value: float) -> str:
    """A coordinate in the SVG (mm, two decimals)."""
    return f"{value:.2f}"


def svg_font_size(size_pt: float) -> str:
    """A font size in the SVG's millimetre units."""
    return f"{size_pt * plot.MM_PER_PT:.2f}"


@lru_cache(maxsize=1)
def _environment() -> Environment:
    environment = Environment(
        loader=PackageLoader("service.render", "templates"),
        autoescape=select_autoescape(default=True, default_for_string=True),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    environment.filters["css_string"] = css_string
    environment.filters["svg_number"] = svg_number
    environment.filters["svg_font_size"] = svg_font_size
    return environment


def render_html(
    plan: Plan,
    checkups: Sequence[CheckupOut] = (),
    *,
    superseded_by: int | None = None,
    part: Part = "both",
) -> str:
    """The printable page of a stored plan (with the check-ups recorded on it);
    ``superseded_by``: the revision that replaces it, as the reader found it (the page and
    every printed page's header then say so); ``part``: the sheet, the report or both
    (:mod:`service.render.parts`)."""
    template = _environment().get_template("schedule.html.j2")
    p = dataclasses.replace(prescription(plan, checkups), superseded_by=superseded_by)
    return template.render(p=p, part=part, csp=CONTENT_SECURITY_POLICY)
