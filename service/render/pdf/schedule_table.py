"""The schedule table (:class:`ScheduleTable`): its column heads (repeated on each new page),
a row per step with each strut's reading in its cell, the notes and instructions under
a row."""

from __future__ import annotations

from fpdf.enums import XPos, YPos

from service.render.pdf.page import (
    AMBER,
    AMBER_FILL,
    BLUE,
    BLUE_FILL,
    BODY,
    COLUMNS,
    DARK_RULE,
    FAINT,
    HEAD,
    HEAD_FILL,
    INK,
    LINE,
    MARGIN,
    MOUNT_FILL,
    RGB,
    ROW,
    ROW_TAGGED,
    RULE,
    SHADE,
    WIDTH,
    Page,
    latin,
)
from service.render.view import Cell, Row


class ScheduleTable(Page):
    """The pages' schedule table."""

    def schedule(self) -> None:
        self.heading("Adjustments", keep=40.0)
        self.font(BODY, "", (51, 51, 51))
        star = (
            " * A reading with an asterisk is close to the end of its strut's range (within 5 "
            "mm): check it carefully."
            if self.p.any_near_end
            else ""
        )
        self.multi_cell(
            WIDTH,
            LINE,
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
        x = MARGIN
        self.set_fill_color(*HEAD_FILL)
        self.set_draw_color(153, 153, 153)
        self.set_line_width(0.2)
        heads = ["No.", "Date", "Day", "Adjustment\nof the day"]
        for width, text in zip(COLUMNS[:4], heads, strict=True):
            self.set_xy(x, y)
            self.font(6.5 if "\n" in text else 9.0, "B")
            self.rect(x, y, width, HEAD, style="DF")
            lines = text.split("\n")
            self.set_xy(x, y + (HEAD - 3.4 * len(lines)) / 2)
            self.multi_cell(width, 3.4, text, align="C", new_x=XPos.LEFT)
            x += width
        for c in self.p.struts:
            width = COLUMNS[4]
            self.set_fill_color(*HEAD_FILL)
            self.set_draw_color(153, 153, 153)
            self.set_line_width(0.2)
            self.rect(x, y, width, HEAD, style="DF")
            self.swatch(x + 2.0, y + 1.5, c.rgb, 2.8)
            self.set_xy(x + 5.0, y + 1.2)
            self.font(10.0, "B")
            self.cell(width - 5.5, 4.2, f"Strut {c.strut} (mm)", align="C")
            self.set_xy(x + 5.0, y + 5.6)
            self.font(9.0)
            self.cell(width - 5.5, 3.6, latin(c.colour), align="C")
            x += width
        self.set_xy(x, y)
        self.set_fill_color(*HEAD_FILL)
        self.set_draw_color(153, 153, 153)
        self.font(9.0, "B")
        self.cell(COLUMNS[-1], HEAD, "Done", border=1, fill=True, align="C")
        self.set_xy(MARGIN, y + HEAD)

    def _break_for(self, height: float) -> None:
        if self.will_page_break(height):
            self.add_page()
            self.column_heads()

    def instruction_row(self, instruction: str) -> float:
        self.font(BODY)
        text = latin(instruction)
        return 7.0 + self.text_height(WIDTH - 3.0, LINE, text)

    def note_height(self, note: str) -> float:
        """Height of the box of a note printed under a row (a check-up, the stop line)."""
        self.font(BODY, "B")
        return 1.6 + self.text_height(WIDTH - 3.0, LINE, latin(note))

    def schedule_row(self, row: Row) -> None:
        tagged = any(c.new_size for c in row.cells)
        height = ROW_TAGGED if tagged else ROW
        extra = [self.instruction_row(text) for text in row.patient_changes]
        notes = [self.note_height(text) for text in row.notes]
        note = sum(notes)
        self._break_for(height + sum(extra) + note)
        for text, box in zip(row.patient_changes, extra, strict=True):
            y = self.get_y()
            self.set_fill_color(*AMBER_FILL)
            self.set_draw_color(*AMBER)
            self.set_line_width(0.4)
            self.rect(MARGIN, y, WIDTH, box, style="DF")
            self.set_xy(MARGIN + 1.5, y + 0.8)
            self.font(BODY, "B")
            self.cell(
                WIDTH - 3.0,
                LINE,
                f"Strut change before adjustment {row.step}:",
                new_x=XPos.LEFT,
                new_y=YPos.NEXT,
            )
            self.font(BODY)
            self.multi_cell(WIDTH - 3.0, LINE, latin(text), align="L", new_x=XPos.LMARGIN)
            self.set_y(y + box)
        y = self.get_y()
        fill = MOUNT_FILL if row.mounting else SHADE if row.shade else None
        if fill is not None:
            self.set_fill_color(*fill)
            self.rect(MARGIN, y, WIDTH, height, style="F")
        self.set_draw_color(*RULE)
        self.set_line_width(0.2)
        x = MARGIN
        for width in COLUMNS:
            self.rect(x, y, width, height)
            x += width
        if row.new_day and not row.mounting:
            self.set_draw_color(*DARK_RULE)
            self.set_line_width(0.45)
            self.line(MARGIN, y, MARGIN + WIDTH, y)
        x = MARGIN
        self.font(BODY, "I" if row.mounting else "")
        self.set_xy(x, y)
        self.cell(COLUMNS[0], height, str(row.step), align="C")
        x += COLUMNS[0]
        if row.mounting:
            self.cell(sum(COLUMNS[1:4]), height, latin(self.p.step_0_label))
            x += sum(COLUMNS[1:4])
        else:
            self.font(BODY)
            self.cell(COLUMNS[1], height, latin(row.plain_date))
            self.font(BODY)
            self.cell(COLUMNS[2], height, row.day, align="C")
            self.cell(COLUMNS[3], height, row.adjustment, align="C")
            x += sum(COLUMNS[1:4])
        for cell, strut in zip(row.cells, self.p.struts, strict=True):
            self.strut_cell(x, y, COLUMNS[4], height, cell, row.mounting, strut.rgb)
            x += COLUMNS[4]
        self.set_draw_color(68, 68, 68)
        self.set_line_width(0.3)
        box = 3.4
        self.rect(x + (COLUMNS[-1] - box) / 2, y + (height - box) / 2, box, box)
        self.set_xy(MARGIN, y + height)
        for text, box in zip(row.notes, notes, strict=True):
            y = self.get_y()
            self.set_fill_color(*BLUE_FILL)
            self.set_draw_color(*BLUE)
            self.set_line_width(0.4)
            self.rect(MARGIN, y, WIDTH, box, style="DF")
            self.set_xy(MARGIN + 1.5, y + 0.8)
            self.font(BODY, "B", BLUE)
            self.multi_cell(WIDTH - 3.0, LINE, latin(text), align="L", new_x=XPos.LMARGIN)
            self.set_text_color(*INK)
            self.set_xy(MARGIN, y + box)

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
            self.set_draw_color(*AMBER)
            self.set_line_width(0.6)
            self.rect(x + 1.9, y + 0.3, width - 2.2, height - 0.6)
        line = ROW
        self.set_xy(x + 1.8, y)
        self.font(BODY, "BI" if mounting else "B")
        reading = cell.reading + ("*" if cell.near_end else "")
        self.cell(11.5, line, reading)
        if not mounting:
            self.set_xy(x + 12.0, y)
            self.font(8.0, "", INK if cell.moves else FAINT)
            self.cell(width - 12.0, line, cell.change, align="R")
        if cell.new_size:
            self.set_xy(x + 1.8, y + line - 1.2)
            self.font(8.0, "", (138, 90, 0))
            self.cell(width - 2.2, 3.2, latin(f"new size {cell.size}"), align="R")
        self.set_text_color(*INK)
