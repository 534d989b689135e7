"""Numbers, dates and colours as the printed pages write them: millimetres with the decimals of
a scale's graduation, changes with their sign, ordinals, plain dates and weekdays, clip
colours by name, as RGB and as CSS."""

from __future__ import annotations

import colorsys
import datetime as dt
import re
from typing import Final

_HEX_COLOUR = re.compile(r"^#(?:[0-9a-fA-F]{3}){1,2}$")
#: Colour names a catalogue may use instead of #rrggbb (CSS names, lower case).
_NAMED_COLOURS: dict[str, tuple[int, int, int]] = {
    "black": (0, 0, 0),
    "white": (255, 255, 255),
    "grey": (128, 128, 128),
    "gray": (128, 128, 128),
    "silver": (192, 192, 192),
    "red": (255, 0, 0),
    "maroon": (128, 0, 0),
    "orange": (255, 165, 0),
    "yellow": (255, 255, 0),
    "gold": (255, 215, 0),
    "olive": (128, 128, 0),
    "lime": (0, 255, 0),
    "green": (0, 128, 0),
    "teal": (0, 128, 128),
    "cyan": (0, 255, 255),
    "aqua": (0, 255, 255),
    "blue": (0, 0, 255),
    "navy": (0, 0, 128),
    "purple": (128, 0, 128),
    "violet": (238, 130, 238),
    "magenta": (255, 0, 255),
    "fuchsia": (255, 0, 255),
    "pink": (255, 192, 203),
    "brown": (165, 42, 42),
}


def colour_rgb(colour: str) -> tuple[int, int, int] | None:
    """RGB of a catalogue colour (``#rgb``, ``#rrggbb`` or a CSS name), ``None`` if unknown."""
    text = colour.strip()
    if _HEX_COLOUR.match(text):
        digits = text[1:]
        if len(digits) == 3:
            digits = "".join(c * 2 for c in digits)
        return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))
    return _NAMED_COLOURS.get(text.lower())


#: Hue ranges (deg, upper bound) of the plain colour words a sheet names a colour by.
_HUES: Final = (
    (15.0, "red"),
    (38.0, "orange"),
    (70.0, "yellow"),
    (170.0, "green"),
    (255.0, "blue"),
    (290.0, "purple"),
    (340.0, "pink"),
    (360.0, "red"),
)


def colour_name(colour: str) -> str:
    """A catalogue colour in a word the patient and the nurse say: a CSS name as given, a
    ``#rrggbb`` code by its hue ("#2f855a" -> "green"; grey, black or white when it has
    little colour); an unknown text as given."""
    text = colour.strip()
    if not _HEX_COLOUR.match(text):
        return text
    rgb = colour_rgb(text)
    assert rgb is not None
    hue, lightness, saturation = colorsys.rgb_to_hls(*(v / 255.0 for v in rgb))
    if lightness < 0.12:
        return "black"
    if lightness > 0.92:
        return "white"
    if saturation < 0.15:
        return "grey"
    degrees = hue * 360.0
    return next(name for bound, name in _HUES if degrees < bound + 1e-9)


def css_colour(colour: str) -> str | None:
    """The colour as ``#rrggbb`` (safe in a style attribute), ``None`` if unknown."""
    rgb = colour_rgb(colour)
    return None if rgb is None else "#{:02x}{:02x}{:02x}".format(*rgb)


def css_of(rgb: tuple[int, int, int] | None) -> str | None:
    """An RGB colour as CSS ``#rrggbb`` (``None`` stays ``None``)."""
    return None if rgb is None else "#{:02x}{:02x}{:02x}".format(*rgb)


def decimals_of(step: float) -> int:
    """Decimals a multiple of ``step`` needs (0.5 -> 1, 0.25 -> 2, 1 -> 0; at most 6)."""
    for decimals in range(7):
        if abs(round(step, decimals) - step) <= 1e-9 * max(1.0, abs(step)):
            return decimals
    return 6


def fmt_mm(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals, or more where fewer would change it (at most 6)."""
    text = f"{value:.6f}"
    for places in range(decimals, 7):
        text = f"{value:.{places}f}"
        if abs(float(text) - value) <= 1e-9 * max(1.0, abs(value)):
            break
    if float(text) == 0:
        text = text.lstrip("-")
    return text


def fmt_change(value: float, decimals: int) -> str:
    """A signed change (``+0.5``, ``-0.5``; ``0.0`` unsigned)."""
    text = fmt_mm(value, decimals)
    return text if text.startswith("-") or float(text) == 0 else "+" + text


def fmt_number(value: float) -> str:
    """A stored input number as short as it round-trips (``100`` for 100.0, ``-35.8``)."""
    number = float(value)
    return str(int(number)) if number.is_integer() and abs(number) < 1e15 else repr(number)


def fmt_fixed(value: float, decimals: int = 2) -> str:
    """A diagnostic figure to ``decimals`` decimals (rounding errors, speeds); a value that
    rounds to zero is unsigned (never ``-0.0``)."""
    text = f"{value:.{decimals}f}"
    return text.lstrip("-") if float(text) == 0 else text


def ordinal(number: int) -> str:
    """``1st``, ``2nd``, ``3rd``, ``4th``."""
    suffix = (
        "th" if 10 <= number % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(number % 10, "th")
    )
    return f"{number}{suffix}"


_MONTHS: Final = (
    "Jan",
    "Feb",
    "Mar",
    "Apr",
    "May",
    "Jun",
    "Jul",
    "Aug",
    "Sep",
    "Oct",
    "Nov",
    "Dec",
)


def plain_date(date: dt.date | None, *, with_weekday: bool = False) -> str:
    """``4 Jan 2027`` (``Mon 4 Jan 2027``), English whatever the locale; ``""`` for none."""
    if date is None:
        return ""
    text = f"{date.day} {_MONTHS[date.month - 1]} {date.year}"
    return f"{weekday(date)} {text}" if with_weekday else text


def weekday(date: dt.date | None) -> str:
    """``Mon`` for a date (English, whatever the locale), ``""`` for none."""
    if date is None:
        return ""
    return ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")[date.weekday()]
