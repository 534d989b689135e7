"""The A4 page of a printed prescription (:class:`Page`): its geometry, type sizes and
palette, the page header (the running line, the red band of a superseded plan, the box
naming the surgeon's overrides: on every page) and footer, and the drawing pieces every
part uses (headings, label-value pairs, boxed notes, table rows, colour swatches). Core
fonts hold Windows-1252 only: :func:`latin` prints any other character as ``[U+XXXX]``."""

from __future__ import annotations

from typing import cast

from fpdf import FPDF
from fpdf.enums import XPos, YPos

from service.render.view import Prescription

MEDIA_TYPE = "application/pdf"

FONT = "Helvetica"
MARGIN = 12.0
WIDTH = 186.0  # A4 210 mm less two margins
BOTTOM = 14.0
COLUMNS = (7.5, 31.0, 9.0, 13.0, 19.6, 19.6, 19.6, 19.6, 19.6, 19.6, 7.9)
ROW = 7.0
ROW_TAGGED = 9.8
#: Body text, pt (at least 11: a sheet read at arm's length), and its line height, mm.
BODY = 11.0
LINE = 5.2
#: The clinician's report's two-column facts, pt (their names hold on one line).
REPORT = 8.5
HEAD = 11.0
RED = (192, 0, 0)
BAND = 10.0  # the superseded band's height with the gap below it, mm
RED_FILL = (255, 240, 240)
BLUE = (28, 93, 153)
BLUE_FILL = (231, 240, 250)

INK = (26, 26, 26)
MUTED = (85, 85, 85)
FAINT = (89, 89, 89)  # #595959: 7:1 on white, the no-change figures
RULE = (187, 187, 187)
DARK_RULE = (85, 85, 85)
HEAD_FILL = (232, 232, 232)
SHADE = (238, 243, 248)
MOUNT_FILL = (244, 244, 244)
AMBER = (183, 121, 31)
AMBER_FILL = (255, 251, 234)
ORANGE = (192, 86, 33)
ORANGE_FILL = (255, 245, 235)

RGB = tuple[int, int, int]


def latin(text: str) -> str:
    """``text`` in the core fonts' Windows-1252; other characters as ``[U+XXXX]``."""
    out = []
    for char in text:
        try:
            char.encode("cp1252")
        except UnicodeEncodeError:
            out.append(f"[U+{ord(char):04X}]")
        else:
            out.append(char)
    return "".join(out)


def hex_rgb(colour: str) -> RGB:
    """A ``#rrggbb`` colour as RGB (0..255 each)."""
    digits = colour.lstrip("#")
    return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))


class Page(FPDF):
    """A prescription's pages: the page furniture and the drawing pieces of every part."""

    def __init__(self, p: Prescription) -> None:
        super().__init__(orientation="portrait", unit="mm", format="A4")
        self.p = p
        self.core_fonts_encoding = "windows-1252"
        self.band = BAND if p.superseded_banner else 0.0
        self.top = 16.0 + self.band + (5.0 + 4.0 * len(p.overrides) if p.overrides else 0.0)
        self.set_margins(MARGIN, self.top, MARGIN)
        self.set_auto_page_break(True, margin=BOTTOM)
        self.c_margin = 0.9
        self.alias_nb_pages()

    def header(self) -> None:
        self.set_font(FONT, "", 7.5)
        self.set_text_color(*MUTED)
        if self.p.catalogue_band:
            self.set_xy(MARGIN, 3.0)
            self.font(7.5, "B", RED)
            self.cell(WIDTH, 3.5, latin(self.p.catalogue_band), align="C")
            self.set_font(FONT, "", 7.5)
            self.set_text_color(*MUTED)
        self.set_xy(MARGIN, 7.0)
        self.cell(WIDTH * 0.75, 4.0, latin(self.p.identity))
        self.cell(WIDTH * 0.25, 4.0, "Strut adjustment prescription", align="R")
        self.set_draw_color(*RULE)
        self.set_line_width(0.2)
        self.line(MARGIN, 11.5, MARGIN + WIDTH, 11.5)
        if self.band:
            self.set_fill_color(*RED)
            self.rect(MARGIN, 13.0, WIDTH, self.band - 1.5, style="F")
            self.set_xy(MARGIN, 13.0)
            self.font(12.0, "B", (255, 255, 255))
            self.cell(WIDTH, self.band - 1.5, latin(self.p.superseded_banner.upper()), align="C")
        if self.p.overrides:
            height = 2.0 + 4.0 * (len(self.p.overrides) + 1)
            self.set_fill_color(*RED_FILL)
            self.set_draw_color(*RED)
            self.set_line_width(0.7)
            self.rect(MARGIN, 13.0 + self.band, WIDTH, height, style="DF")
            self.set_xy(MARGIN + 2.5, 14.0 + self.band)
            self.font(8.5, "B", RED)
            lines = ["OVERRIDDEN BY THE SURGEON", *self.p.overrides]
            for line in lines:
                self.set_x(MARGIN + 2.5)
                self.cell(WIDTH - 5.0, 4.0, latin(line), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.set_xy(MARGIN, self.top)
        self.set_text_color(*INK)

    def footer(self) -> None:
        self.set_font(FONT, "", 7.0)
        self.set_text_color(*MUTED)
        self.set_xy(MARGIN, -10.0)
        self.cell(
            WIDTH * 0.75,
            4.0,
            latin(
                f"gsfixator {self.p.software_version} \N{MIDDLE DOT} check every reading "
                "against the frame before use"
            ),
        )
        self.cell(WIDTH * 0.25, 4.0, f"Page {self.page_no()} of {{nb}}", align="R")
        self.set_text_color(*INK)

    def font(self, size: float, style: str = "", colour: RGB = INK) -> None:
        self.set_font(FONT, style, size)
        self.set_text_color(*colour)

    def heading(self, text: str, keep: float = 20.0) -> None:
        if self.will_page_break(keep + 8.0):
            self.add_page()
        self.ln(2.5)
        self.font(13.0, "B")
        self.cell(WIDTH, 6.5, latin(text), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.set_draw_color(153, 153, 153)
        self.set_line_width(0.3)
        self.line(MARGIN, self.get_y(), MARGIN + WIDTH, self.get_y())
        self.ln(1.5)

    def text_height(self, width: float, line: float, text: str) -> float:
        """Height ``multi_cell`` would take for ``text`` in the current font."""
        return cast(float, self.multi_cell(width, line, text, dry_run=True, output="HEIGHT"))

    def swatch(self, x: float, y: float, rgb: RGB | None, size: float = 3.0) -> None:
        if rgb is None:
            return
        self.set_fill_color(*rgb)
        self.set_draw_color(51, 51, 51)
        self.set_line_width(0.2)
        self.rect(x, y, size, size, style="DF")

    def pairs(
        self,
        x: float,
        width: float,
        items: tuple[tuple[str, str], ...],
        key: float = 34.0,
        size: float = BODY,
    ) -> float:
        """Key-value lines in a column starting at the current y; returns the bottom (the
        clinician's two-column facts are set smaller, ``size``, so that each name holds on
        its line)."""
        y = self.get_y()
        for name, value in items:
            line = LINE if size >= BODY else 4.2
            self.set_xy(x, y)
            self.font(size, "", MUTED)
            self.cell(key, line, latin(name))
            self.font(size)
            self.set_xy(x + key, y)
            self.multi_cell(width - key, line, latin(value), align="L")
            y = self.get_y()
        return y

    def boxed(self, title: str, items: list[str], empty: str, line: RGB, fill: RGB) -> None:
        self.font(BODY)
        body = [f"{i + 1}. {t}" for i, t in enumerate(items)] if items else [empty]
        text = "\n".join(latin(t) for t in body)
        height = 6.0 + self.text_height(WIDTH - 6.0, LINE, text)
        if self.will_page_break(height + 2.0):
            self.add_page()
        top = self.get_y() + 1.5
        self.set_fill_color(*fill)
        self.set_draw_color(*line)
        self.set_line_width(0.5)
        self.rect(MARGIN, top, WIDTH, height + 1.5, style="DF")
        self.set_xy(MARGIN + 3.0, top + 1.2)
        self.font(BODY, "B")
        self.cell(WIDTH - 6.0, LINE, latin(title), new_x=XPos.LEFT, new_y=YPos.NEXT)
        self.font(BODY)
        self.multi_cell(WIDTH - 6.0, LINE, text, align="L", new_x=XPos.LMARGIN)
        self.set_y(top + height + 3.0)

    def table_row(
        self,
        x: float,
        widths: tuple[float, ...],
        texts: tuple[str, ...],
        *,
        bold: bool = False,
        size: float = 8.0,
        height: float = 4.8,
    ) -> None:
        y = self.get_y()
        self.set_draw_color(*RULE)
        self.set_line_width(0.2)
        self.set_fill_color(240, 240, 240)
        self.font(size, "B" if bold else "")
        for width, text in zip(widths, texts, strict=True):
            self.set_xy(x, y)
            self.cell(width, height, latin(text), border=1, fill=bold)
            x += width
        self.set_xy(MARGIN, y + height)
