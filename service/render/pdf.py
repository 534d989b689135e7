"""The prescription as a PDF (fpdf2): the printable page's content, plots as vector paths.

fpdf2 is pure Python and draws with the PDF core fonts (no font files, no system libraries);
the plots are the same layouts as the page's SVG (:mod:`service.render.plot`), drawn as lines
and polylines, never as images. Core fonts hold Windows-1252 only: any other character (a
patient reference may hold any) is printed as ``[U+XXXX]`` rather than lost.

The patient's sheet comes first, the clinician's report starts on a new page; the page header
draws the running line, the red band of a superseded plan ("superseded by revision N - do not
use") and, when the plan records overrides, the red box naming them, so that every page
carries them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from datetime import datetime
from typing import cast

from fpdf import FPDF
from fpdf.enums import XPos, YPos

from service.render import plot
from service.render.parts import Part
from service.render.view import Cell, Prescription, Row, prescription
from service.schemas import Plan
from service.schemas.checkup import CheckupOut

__all__ = ["MEDIA_TYPE", "latin", "render_pdf"]

MEDIA_TYPE = "application/pdf"

_FONT = "Helvetica"
_MARGIN = 12.0
_WIDTH = 186.0  # A4 210 mm less two margins
_BOTTOM = 14.0
_COLUMNS = (7.5, 31.0, 9.0, 13.0, 19.6, 19.6, 19.6, 19.6, 19.6, 19.6, 7.9)
_ROW = 7.0
_ROW_TAGGED = 9.8
#: Body text, pt (at least 11: a sheet read at arm's length), and its line height, mm.
_BODY = 11.0
_LINE = 5.2
#: The clinician's report's two-column facts, pt (their names hold on one line).
_REPORT = 8.5
_HEAD = 11.0
_RED = (192, 0, 0)
_BAND = 10.0  # the superseded band's height with the gap below it, mm
_RED_FILL = (255, 240, 240)
_BLUE = (28, 93, 153)
_BLUE_FILL = (231, 240, 250)

_INK = (26, 26, 26)
_MUTED = (85, 85, 85)
_FAINT = (89, 89, 89)  # #595959: 7:1 on white, the no-change figures
_RULE = (187, 187, 187)
_DARK_RULE = (85, 85, 85)
_HEAD_FILL = (232, 232, 232)
_SHADE = (238, 243, 248)
_MOUNT_FILL = (244, 244, 244)
_AMBER = (183, 121, 31)
_AMBER_FILL = (255, 251, 234)
_ORANGE = (192, 86, 33)
_ORANGE_FILL = (255, 245, 235)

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


def _hex_rgb(colour: str) -> RGB:
    digits = colour.lstrip("#")
    return (int(digits[0:2], 16), int(digits[2:4], 16), int(digits[4:6], 16))


class _Document(FPDF):
    def __init__(self, p: Prescription) -> None:
        super().__init__(orientation="portrait", unit="mm", format="A4")
        self.p = p
        self.core_fonts_encoding = "windows-1252"
        self.band = _BAND if p.superseded_banner else 0.0
        self.top = 16.0 + self.band + (5.0 + 4.0 * len(p.overrides) if p.overrides else 0.0)
        self.set_margins(_MARGIN, self.top, _MARGIN)
        self.set_auto_page_break(True, margin=_BOTTOM)
        self.c_margin = 0.9
        self.alias_nb_pages()

    # --- page furniture ----------------------------------------------------------------------

    def header(self) -> None:
        self.set_font(_FONT, "", 7.5)
        self.set_text_color(*_MUTED)
        if self.p.catalogue_band:
            self.set_xy(_MARGIN, 3.0)
            self.font(7.5, "B", _RED)
            self.cell(_WIDTH, 3.5, latin(self.p.catalogue_band), align="C")
            self.set_font(_FONT, "", 7.5)
            self.set_text_color(*_MUTED)
        self.set_xy(_MARGIN, 7.0)
        self.cell(_WIDTH * 0.75, 4.0, latin(self.p.identity))
        self.cell(_WIDTH * 0.25, 4.0, "Strut adjustment prescription", align="R")
        self.set_draw_color(*_RULE)
        self.set_line_width(0.2)
        self.line(_MARGIN, 11.5, _MARGIN + _WIDTH, 11.5)
        if self.band:
            self.set_fill_color(*_RED)
            self.rect(_MARGIN, 13.0, _WIDTH, self.band - 1.5, style="F")
            self.set_xy(_MARGIN, 13.0)
            self.font(12.0, "B", (255, 255, 255))
            self.cell(_WIDTH, self.band - 1.5, latin(self.p.superseded_banner.upper()), align="C")
        if self.p.overrides:
            height = 2.0 + 4.0 * (len(self.p.overrides) + 1)
            self.set_fill_color(*_RED_FILL)
            self.set_draw_color(*_RED)
            self.set_line_width(0.7)
            self.rect(_MARGIN, 13.0 + self.band, _WIDTH, height, style="DF")
            self.set_xy(_MARGIN + 2.5, 14.0 + self.band)
            self.font(8.5, "B", _RED)
            lines = ["OVERRIDDEN BY THE SURGEON", *self.p.overrides]
            for line in lines:
                self.set_x(_MARGIN + 2.5)
                self.cell(_WIDTH - 5.0, 4.0, latin(line), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.set_xy(_MARGIN, self.top)
        self.set_text_color(*_INK)

    def footer(self) -> None:
        self.set_font(_FONT, "", 7.0)
        self.set_text_color(*_MUTED)
        self.set_xy(_MARGIN, -10.0)
        self.cell(
            _WIDTH * 0.75,
            4.0,
            latin(
                f"gsfixator {self.p.software_version} \N{MIDDLE DOT} check every reading "
                "against the frame before use"
            ),
        )
        self.cell(_WIDTH * 0.25, 4.0, f"Page {self.page_no()} of {{nb}}", align="R")
        self.set_text_color(*_INK)

    # --- helpers -----------------------------------------------------------------------------

    def font(self, size: float, style: str = "", colour: RGB = _INK) -> None:
        self.set_font(_FONT, style, size)
        self.set_text_color(*colour)

    def heading(self, text: str, keep: float = 20.0) -> None:
        if self.will_page_break(keep + 8.0):
            self.add_page()
        self.ln(2.5)
        self.font(13.0, "B")
        self.cell(_WIDTH, 6.5, latin(text), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        self.set_draw_color(153, 153, 153)
        self.set_line_width(0.3)
        self.line(_MARGIN, self.get_y(), _MARGIN + _WIDTH, self.get_y())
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
        size: float = _BODY,
    ) -> float:
        """Key-value lines in a column starting at the current y; returns the bottom (the
        clinician's two-column facts are set smaller, ``size``, so that each name holds on
        its line)."""
        y = self.get_y()
        for name, value in items:
            line = _LINE if size >= _BODY else 4.2
            self.set_xy(x, y)
            self.font(size, "", _MUTED)
            self.cell(key, line, latin(name))
            self.font(size)
            self.set_xy(x + key, y)
            self.multi_cell(width - key, line, latin(value), align="L")
            y = self.get_y()
        return y

    def boxed(self, title: str, items: list[str], empty: str, line: RGB, fill: RGB) -> None:
        self.font(_BODY)
        body = [f"{i + 1}. {t}" for i, t in enumerate(items)] if items else [empty]
        text = "\n".join(latin(t) for t in body)
        height = 6.0 + self.text_height(_WIDTH - 6.0, _LINE, text)
        if self.will_page_break(height + 2.0):
            self.add_page()
        top = self.get_y() + 1.5
        self.set_fill_color(*fill)
        self.set_draw_color(*line)
        self.set_line_width(0.5)
        self.rect(_MARGIN, top, _WIDTH, height + 1.5, style="DF")
        self.set_xy(_MARGIN + 3.0, top + 1.2)
        self.font(_BODY, "B")
        self.cell(_WIDTH - 6.0, _LINE, latin(title), new_x=XPos.LEFT, new_y=YPos.NEXT)
        self.font(_BODY)
        self.multi_cell(_WIDTH - 6.0, _LINE, text, align="L", new_x=XPos.LMARGIN)
        self.set_y(top + height + 3.0)

    # --- sections ----------------------------------------------------------------------------

    # --- the patient's sheet -----------------------------------------------------------------

    def sheet_title(self) -> None:
        p = self.p
        self.font(15, "B")
        self.cell(_WIDTH, 8.0, "Your strut adjustment sheet", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        if p.limb:
            self.font(12, "B")
            self.cell(_WIDTH, 6.0, latin(p.limb), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        top = self.get_y()
        self.pairs(_MARGIN, 90.0, (("Patient", p.patient_ref),), key=20.0)
        self.set_y(top)
        self.pairs(_MARGIN + 96.0, 90.0, (("Sheet", f"revision {p.revision}"),), key=20.0)

    def when_and_clinic(self) -> None:
        p = self.p
        self.heading("When")
        top = self.get_y()
        self.font(_BODY)
        visits = (p.checkup_dates,) if p.checkup_dates else ()
        for line in (*p.latency, *p.calendar, *visits):
            self.set_x(_MARGIN)
            self.multi_cell(88.0, _LINE, latin(line), align="L", new_x=XPos.LMARGIN)
        left = self.get_y()
        if p.clinic_name:
            lines = [(p.clinic_name, _BODY, ""), (f"Phone {p.clinic_phone}", 14.0, "B")]
            if p.clinic_surgeon:
                lines.append((f"Surgeon: {p.clinic_surgeon}", _BODY, ""))
        else:
            lines = [
                ("Ask the clinic to write its name and phone number here:", _BODY, ""),
                ("Clinic: ________________________", _BODY, ""),
                ("Phone: ________________________", _BODY, ""),
            ]
        heights = []
        for text, size, style in lines:
            self.font(size, style)
            heights.append(self.text_height(84.0, 6.0, latin(text)))
        height = 8.0 + sum(heights)
        x = _MARGIN + 96.0
        self.set_fill_color(241, 246, 252)
        self.set_draw_color(*_BLUE)
        self.set_line_width(0.5)
        self.rect(x, top, 90.0, height, style="DF")
        self.set_xy(x + 3.0, top + 1.5)
        self.font(_BODY, "B")
        self.cell(84.0, 5.5, "Your clinic", new_x=XPos.LEFT, new_y=YPos.NEXT)
        for text, size, style in lines:
            self.font(size, style)
            self.multi_cell(84.0, 6.0, latin(text), align="L", new_x=XPos.LEFT)
        self.set_y(max(left, top + height) + 1.0)
        self.boxed("Stop and call the clinic if", list(p.call_if), "", _ORANGE, _ORANGE_FILL)

    def sheet_struts(self) -> None:
        p = self.p
        self.heading("Your struts", keep=40.0)
        widths = (24.0, 38.0, 40.0, 50.0)
        self._table_row(
            _MARGIN,
            widths,
            ("Strut", "Clip colour", "Size at the start", "Reading at step 0 (mm)"),
            bold=True,
            size=_BODY,
            height=6.5,
        )
        for s in p.struts:
            y = self.get_y()
            self._table_row(
                _MARGIN,
                widths,
                (
                    f"Strut {s.strut}",
                    "      " + s.colour,
                    f"size {s.size}",
                    s.reading + ("*" if s.near_end else ""),
                ),
                size=_BODY,
                height=6.5,
            )
            self.swatch(_MARGIN + widths[0] + 1.2, y + 1.5, s.rgb, 3.5)
        self.ln(1.0)
        self.boxed(
            "Strut changes",
            [c.words for c in p.changes],
            "None: every strut keeps its size for the whole correction.",
            _AMBER,
            _AMBER_FILL,
        )

    def footnote(self) -> None:
        if not self.p.any_near_end:
            return
        self.ln(1.5)
        self.font(_BODY)
        self.multi_cell(
            _WIDTH,
            _LINE,
            "* Within 5 mm of the end of the strut's size: check the reading carefully; if the "
            "strut will not reach it, stop and call the clinic.",
            align="L",
            new_x=XPos.LMARGIN,
        )

    # --- the clinician's report --------------------------------------------------------------

    def title_block(self) -> None:
        p = self.p
        self.font(15, "B")
        self.cell(_WIDTH, 8.0, "Clinician's report", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        revision = p.revision + (
            f" (revises plan {p.parent_id})" if p.parent_id else " (first plan)"
        )
        top = self.get_y()
        left = self.pairs(
            _MARGIN,
            90.0,
            (("Patient", p.patient_ref), ("Revision", revision)),
            key=18.0,
            size=_REPORT,
        )
        self.set_y(top)
        right = self.pairs(
            _MARGIN + 96.0,
            90.0,
            (("Plan", p.plan_id), ("Computed", f"{p.created_at} (gsfixator {p.software_version})")),
            key=18.0,
            size=_REPORT,
        )
        self.set_y(max(left, right))

    def frame_and_schedule(self) -> None:
        p = self.p
        self.heading("Frame, measurements and schedule")
        top = self.get_y()
        self.font(_BODY)
        for line in (*p.frame, f"Mounting case {p.mounting_case}"):
            self.set_x(_MARGIN)
            self.multi_cell(88.0, _LINE, latin(line), align="L", new_x=XPos.LMARGIN)

        def symbols(title: str, entries: tuple[tuple[str, str], ...]) -> None:
            self.font(_BODY)
            self.set_x(_MARGIN)
            self.cell(88.0, _LINE, title, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
            self.font(_BODY, "", _MUTED)
            text = "   ".join(
                f"{name}\N{NO-BREAK SPACE}{value.replace(' ', chr(0xA0))}"
                for name, value in entries
            )
            self.set_x(_MARGIN)
            self.multi_cell(88.0, _LINE, latin(text), align="L", new_x=XPos.LMARGIN)

        symbols("As measured:", p.measurements)
        if p.deformity:
            self.font(_BODY)
            self.set_x(_MARGIN)
            self.multi_cell(
                88.0,
                _LINE,
                latin("Deformity (clinical): " + "; ".join(p.deformity)),
                align="L",
                new_x=XPos.LMARGIN,
            )
        if p.paper_measurements:
            symbols("As planned (paper's symbols, Gxyz):", p.paper_measurements)
        left = self.get_y()
        self.set_y(top)
        speeds = tuple(("Speed" if i == 0 else "", s) for i, s in enumerate(p.points))
        self.pairs(_MARGIN + 96.0, 90.0, p.facts + speeds, size=_REPORT)
        right = self.pairs(_MARGIN + 96.0, 90.0, p.path, key=42.0, size=_REPORT)
        self.set_y(max(left, right))

    def struts(self) -> None:
        p = self.p
        self.heading("Struts", keep=40.0)
        top = self.get_y()
        widths = (14.0, 40.0, 24.0)
        self._table_row(_MARGIN, widths, ("Strut", "Size at mounting", "Reading, mm"), bold=True)
        for c in p.mounted:
            y = self.get_y()
            self._table_row(_MARGIN, widths, (f"L{c.strut}", "      " + c.size, c.reading))
            self.swatch(_MARGIN + widths[0] + 1.2, y + 0.9, c.rgb)
        left = self.get_y()
        self.set_y(top)
        x = _MARGIN + 86.0
        size_widths = (16.0, 24.0, 20.0, 40.0)
        self._table_row(x, size_widths, ("Size", "Colour", "Length, mm", "Scale"), bold=True)
        for s in p.sizes:
            y = self.get_y()
            self._table_row(
                x,
                size_widths,
                (
                    s.name,
                    "      " + s.colour,
                    f"{s.min_length}-{s.max_length}",
                    f"length - {s.offset}, every {s.graduation}",
                ),
            )
            self.swatch(x + size_widths[0] + 1.2, y + 0.9, s.rgb)
        self.set_y(max(left, self.get_y()) + 1.0)

    def _table_row(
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
        self.set_draw_color(*_RULE)
        self.set_line_width(0.2)
        self.set_fill_color(240, 240, 240)
        self.font(size, "B" if bold else "")
        for width, text in zip(widths, texts, strict=True):
            self.set_xy(x, y)
            self.cell(width, height, latin(text), border=1, fill=bold)
            x += width
        self.set_xy(_MARGIN, y + height)

    def warnings_and_changes(self) -> None:
        p = self.p
        self.ln(1.0)
        self.boxed("Warnings", list(p.warnings), "None.", _ORANGE, _ORANGE_FILL)
        if p.checkups:
            self.boxed("Check-ups", list(p.checkups), "None.", _ORANGE, _ORANGE_FILL)
        self.boxed(
            "Strut changes (as planned)",
            [c.instruction for c in p.changes],
            "None: every strut keeps its size for the whole correction.",
            _AMBER,
            _AMBER_FILL,
        )

    def schedule(self) -> None:
        self.heading("Adjustments", keep=40.0)
        self.font(_BODY, "", (51, 51, 51))
        star = (
            " * A reading with an asterisk is close to the end of its strut's range (within 5 "
            "mm): check it carefully."
            if self.p.any_near_end
            else ""
        )
        self.multi_cell(
            _WIDTH,
            _LINE,
            "One row per adjustment. Turn each strut until its scale shows the number in bold "
            "(for example, turn strut 3 to the number in the strut 3 column). The small number "
            "is how much it changed since the row before: + longer, - shorter. Each strut is "
            "named by its number and the colour of its clip. Make any strut change shown above "
            "a row before that adjustment, then tick the box." + star,
            align="L",
            new_x=XPos.LMARGIN,
        )
        self.ln(1.0)
        self.column_heads()
        for row in self.p.rows:
            self.schedule_row(row)

    def column_heads(self) -> None:
        y = self.get_y()
        x = _MARGIN
        self.set_fill_color(*_HEAD_FILL)
        self.set_draw_color(153, 153, 153)
        self.set_line_width(0.2)
        heads = ["No.", "Date", "Day", "Adjustment\nof the day"]
        for width, text in zip(_COLUMNS[:4], heads, strict=True):
            self.set_xy(x, y)
            self.font(6.5 if "\n" in text else 9.0, "B")
            self.rect(x, y, width, _HEAD, style="DF")
            lines = text.split("\n")
            self.set_xy(x, y + (_HEAD - 3.4 * len(lines)) / 2)
            self.multi_cell(width, 3.4, text, align="C", new_x=XPos.LEFT)
            x += width
        for c in self.p.struts:
            width = _COLUMNS[4]
            self.set_fill_color(*_HEAD_FILL)
            self.set_draw_color(153, 153, 153)
            self.set_line_width(0.2)
            self.rect(x, y, width, _HEAD, style="DF")
            self.swatch(x + 2.0, y + 1.5, c.rgb, 2.8)
            self.set_xy(x + 5.0, y + 1.2)
            self.font(10.0, "B")
            self.cell(width - 5.5, 4.2, f"Strut {c.strut} (mm)", align="C")
            self.set_xy(x + 5.0, y + 5.6)
            self.font(9.0)
            self.cell(width - 5.5, 3.6, latin(c.colour), align="C")
            x += width
        self.set_xy(x, y)
        self.set_fill_color(*_HEAD_FILL)
        self.set_draw_color(153, 153, 153)
        self.font(9.0, "B")
        self.cell(_COLUMNS[-1], _HEAD, "Done", border=1, fill=True, align="C")
        self.set_xy(_MARGIN, y + _HEAD)

    def _break_for(self, height: float) -> None:
        if self.will_page_break(height):
            self.add_page()
            self.column_heads()

    def instruction_row(self, instruction: str) -> float:
        self.font(_BODY)
        text = latin(instruction)
        return 7.0 + self.text_height(_WIDTH - 3.0, _LINE, text)

    def note_height(self, note: str) -> float:
        """Height of the box of a note printed under a row (a check-up, the stop line)."""
        self.font(_BODY, "B")
        return 1.6 + self.text_height(_WIDTH - 3.0, _LINE, latin(note))

    def schedule_row(self, row: Row) -> None:
        tagged = any(c.new_size for c in row.cells)
        height = _ROW_TAGGED if tagged else _ROW
        extra = [self.instruction_row(text) for text in row.patient_changes]
        notes = [self.note_height(text) for text in row.notes]
        note = sum(notes)
        self._break_for(height + sum(extra) + note)
        for text, box in zip(row.patient_changes, extra, strict=True):
            y = self.get_y()
            self.set_fill_color(*_AMBER_FILL)
            self.set_draw_color(*_AMBER)
            self.set_line_width(0.4)
            self.rect(_MARGIN, y, _WIDTH, box, style="DF")
            self.set_xy(_MARGIN + 1.5, y + 0.8)
            self.font(_BODY, "B")
            self.cell(
                _WIDTH - 3.0,
                _LINE,
                f"Strut change before adjustment {row.step}:",
                new_x=XPos.LEFT,
                new_y=YPos.NEXT,
            )
            self.font(_BODY)
            self.multi_cell(_WIDTH - 3.0, _LINE, latin(text), align="L", new_x=XPos.LMARGIN)
            self.set_y(y + box)
        y = self.get_y()
        fill = _MOUNT_FILL if row.mounting else _SHADE if row.shade else None
        if fill is not None:
            self.set_fill_color(*fill)
            self.rect(_MARGIN, y, _WIDTH, height, style="F")
        self.set_draw_color(*_RULE)
        self.set_line_width(0.2)
        x = _MARGIN
        for width in _COLUMNS:
            self.rect(x, y, width, height)
            x += width
        if row.new_day and not row.mounting:
            self.set_draw_color(*_DARK_RULE)
            self.set_line_width(0.45)
            self.line(_MARGIN, y, _MARGIN + _WIDTH, y)
        x = _MARGIN
        self.font(_BODY, "I" if row.mounting else "")
        self.set_xy(x, y)
        self.cell(_COLUMNS[0], height, str(row.step), align="C")
        x += _COLUMNS[0]
        if row.mounting:
            self.cell(sum(_COLUMNS[1:4]), height, latin(self.p.step_0_label))
            x += sum(_COLUMNS[1:4])
        else:
            self.font(_BODY)
            self.cell(_COLUMNS[1], height, latin(row.plain_date))
            self.font(_BODY)
            self.cell(_COLUMNS[2], height, row.day, align="C")
            self.cell(_COLUMNS[3], height, row.adjustment, align="C")
            x += sum(_COLUMNS[1:4])
        for cell, strut in zip(row.cells, self.p.struts, strict=True):
            self.strut_cell(x, y, _COLUMNS[4], height, cell, row.mounting, strut.rgb)
            x += _COLUMNS[4]
        self.set_draw_color(68, 68, 68)
        self.set_line_width(0.3)
        box = 3.4
        self.rect(x + (_COLUMNS[-1] - box) / 2, y + (height - box) / 2, box, box)
        self.set_xy(_MARGIN, y + height)
        for text, box in zip(row.notes, notes, strict=True):
            y = self.get_y()
            self.set_fill_color(*_BLUE_FILL)
            self.set_draw_color(*_BLUE)
            self.set_line_width(0.4)
            self.rect(_MARGIN, y, _WIDTH, box, style="DF")
            self.set_xy(_MARGIN + 1.5, y + 0.8)
            self.font(_BODY, "B", _BLUE)
            self.multi_cell(_WIDTH - 3.0, _LINE, latin(text), align="L", new_x=XPos.LMARGIN)
            self.set_text_color(*_INK)
            self.set_xy(_MARGIN, y + box)

    def strut_cell(
        self,
        x: float,
        y: float,
        width: float,
        height: float,
        cell: Cell,
        mounting: bool,
        rgb: RGB | None,
    ) -> None:
        if rgb is not None:
            self.set_fill_color(*rgb)
            self.rect(x, y, 1.6, height, style="F")
        if cell.new_size:
            self.set_draw_color(*_AMBER)
            self.set_line_width(0.6)
            self.rect(x + 1.9, y + 0.3, width - 2.2, height - 0.6)
        line = _ROW
        self.set_xy(x + 1.8, y)
        self.font(_BODY, "BI" if mounting else "B")
        reading = cell.reading + ("*" if cell.near_end else "")
        self.cell(11.5, line, reading)
        if not mounting:
            self.set_xy(x + 12.0, y)
            self.font(8.0, "", _INK if cell.moves else _FAINT)
            self.cell(width - 12.0, line, cell.change, align="R")
        if cell.new_size:
            self.set_xy(x + 1.8, y + line - 1.2)
            self.font(8.0, "", (138, 90, 0))
            self.cell(width - 2.2, 3.2, latin(f"new size {cell.size}"), align="R")
        self.set_text_color(*_INK)

    def figures(self) -> None:
        self.heading("The correction against the day", keep=70.0)
        for figure in self.p.figures:
            if self.will_page_break(figure.height_mm + 2.0):
                self.add_page()
            top = self.get_y()
            self.draw(figure, _MARGIN, top)
            self.set_y(top + figure.height_mm + 3.0)

    def draw(self, figure: plot.Figure, ox: float, oy: float) -> None:
        """A plot's primitives as vector paths (``l``/``S`` operators), offset to (ox, oy)."""
        for line in figure.lines:
            self.set_draw_color(*_hex_rgb(line.colour))
            self.set_line_width(line.width)
            self.set_dash_pattern(dash=line.dash, gap=line.dash * 0.8 if line.dash else 0)
            self.line(ox + line.x1, oy + line.y1, ox + line.x2, oy + line.y2)
        self.set_dash_pattern()
        for series in figure.polylines:
            self.set_draw_color(*_hex_rgb(series.colour))
            self.set_line_width(series.width)
            self.polyline([(ox + x, oy + y) for x, y in series.points], style="D")
        for label in figure.labels:
            self.font(label.size_pt, "B" if label.bold else "", _hex_rgb(label.colour))
            text = latin(label.text)
            width = self.get_string_width(text)
            shift = {"start": 0.0, "middle": width / 2, "end": width}[label.anchor]
            self.text(ox + label.x - shift, oy + label.y, text)
        self.set_text_color(*_INK)

    def signoff(self) -> None:
        height = 46.0
        if self.will_page_break(height + 6.0):
            self.add_page()
        top = self.get_y() + 4.0
        width = (_WIDTH - 6.0) / 2
        boxes = (
            (
                "Surgeon's sign-off",
                "I have checked this prescription against the patient's frame and radiographs.",
            ),
            (
                "Patient's acknowledgement",
                "I have received this prescription and been shown how to set and change the "
                "struts.",
            ),
        )
        for index, (title, statement) in enumerate(boxes):
            x = _MARGIN + index * (width + 6.0)
            self.set_draw_color(85, 85, 85)
            self.set_line_width(0.3)
            self.rect(x, top, width, height)
            self.set_xy(x + 3.0, top + 2.0)
            self.font(9.5, "B")
            self.cell(width - 6.0, 5.0, latin(title), new_x=XPos.LEFT, new_y=YPos.NEXT)
            self.font(8.0)
            self.multi_cell(width - 6.0, 3.8, latin(statement), align="L", new_x=XPos.LEFT)
            for k, field in enumerate(("Name", "Signature", "Date")):
                baseline = top + 22.0 + k * 8.5
                self.font(8.0, "", _MUTED)
                self.text(x + 3.0, baseline, field)
                self.set_draw_color(51, 51, 51)
                self.line(x + 22.0, baseline + 0.6, x + width - 3.0, baseline + 0.6)
        self.set_y(top + height)


def render_pdf(
    plan: Plan,
    checkups: Sequence[CheckupOut] = (),
    *,
    superseded_by: int | None = None,
    part: Part = "both",
) -> bytes:
    """The PDF of a stored plan (with the check-ups recorded on it); ``superseded_by``: the
    revision that replaces it, as the reader found it (every page then says so); ``part``:
    the patient's sheet, the clinician's report or both (:mod:`service.render.parts`)."""
    p = dataclasses.replace(prescription(plan, checkups), superseded_by=superseded_by)
    document = _Document(p)
    document.set_title(latin(f"Prescription {p.patient_ref} - plan {p.plan_id} rev {p.revision}"))
    document.set_subject("Strut adjustment prescription")
    document.set_creator(latin(f"gsfixator {p.software_version}"))
    document.set_lang("en")
    try:
        document.set_creation_date(datetime.fromisoformat(p.created_at.replace("Z", "+00:00")))
    except ValueError:
        pass
    if part != "clinician":
        document.add_page()
        document.sheet_title()
        document.when_and_clinic()
        document.sheet_struts()
        document.schedule()
        document.footnote()
    if part == "patient":
        return bytes(document.output())
    document.add_page()
    document.title_block()
    document.frame_and_schedule()
    document.struts()
    document.warnings_and_changes()
    document.figures()
    document.signoff()
    return bytes(document.output())
