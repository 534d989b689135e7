"""The clinician's report (:class:`ClinicianReport`): the title block, the frame and the
schedule's facts, the struts, the warnings and strut changes, the plots drawn as vector
paths (the page's SVG layouts, :mod:`service.render.plot`), the sign-off."""

from __future__ import annotations

from fpdf.enums import XPos, YPos

from service.render import plot
from service.render.pdf.page import (
    AMBER,
    AMBER_FILL,
    BODY,
    INK,
    LINE,
    MARGIN,
    MUTED,
    ORANGE,
    ORANGE_FILL,
    REPORT,
    WIDTH,
    Page,
    hex_rgb,
    latin,
)


class ClinicianReport(Page):
    """The clinician's report, in the paper's terms."""

    def title_block(self) -> None:
        p = self.p
        self.font(15, "B")
        self.cell(WIDTH, 8.0, "Clinician's report", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        revision = p.revision + (
            f" (revises plan {p.parent_id})" if p.parent_id else " (first plan)"
        )
        top = self.get_y()
        left = self.pairs(
            MARGIN,
            90.0,
            (("Patient", p.patient_ref), ("Revision", revision)),
            key=18.0,
            size=REPORT,
        )
        self.set_y(top)
        right = self.pairs(
            MARGIN + 96.0,
            90.0,
            (("Plan", p.plan_id), ("Computed", f"{p.created_at} (gsfixator {p.software_version})")),
            key=18.0,
            size=REPORT,
        )
        self.set_y(max(left, right))

    def frame_and_schedule(self) -> None:
        p = self.p
        self.heading("Frame, measurements and schedule")
        top = self.get_y()
        self.font(BODY)
        for line in (*p.frame, f"Mounting case {p.mounting_case}"):
            self.set_x(MARGIN)
            self.multi_cell(88.0, LINE, latin(line), align="L", new_x=XPos.LMARGIN)

        def symbols(title: str, entries: tuple[tuple[str, str], ...]) -> None:
            self.font(BODY)
            self.set_x(MARGIN)
            self.cell(88.0, LINE, title, new_x=XPos.LMARGIN, new_y=YPos.NEXT)
            self.font(BODY, "", MUTED)
            text = "   ".join(
                f"{name}\N{NO-BREAK SPACE}{value.replace(' ', chr(0xA0))}"
                for name, value in entries
            )
            self.set_x(MARGIN)
            self.multi_cell(88.0, LINE, latin(text), align="L", new_x=XPos.LMARGIN)

        symbols("As measured:", p.measurements)
        if p.deformity:
            self.font(BODY)
            self.set_x(MARGIN)
            self.multi_cell(
                88.0,
                LINE,
                latin("Deformity (clinical): " + "; ".join(p.deformity)),
                align="L",
                new_x=XPos.LMARGIN,
            )
        if p.paper_measurements:
            symbols("As planned (paper's symbols, Gxyz):", p.paper_measurements)
        left = self.get_y()
        self.set_y(top)
        speeds = tuple(("Speed" if i == 0 else "", s) for i, s in enumerate(p.points))
        self.pairs(MARGIN + 96.0, 90.0, p.facts + speeds, size=REPORT)
        right = self.pairs(MARGIN + 96.0, 90.0, p.path, key=42.0, size=REPORT)
        self.set_y(max(left, right))

    def struts(self) -> None:
        p = self.p
        self.heading("Struts", keep=40.0)
        top = self.get_y()
        widths = (14.0, 40.0, 24.0)
        self.table_row(MARGIN, widths, ("Strut", "Size at mounting", "Reading, mm"), bold=True)
        for c in p.mounted:
            y = self.get_y()
            self.table_row(MARGIN, widths, (f"L{c.strut}", "      " + c.size, c.reading))
            self.swatch(MARGIN + widths[0] + 1.2, y + 0.9, c.rgb)
        left = self.get_y()
        self.set_y(top)
        x = MARGIN + 86.0
        size_widths = (16.0, 24.0, 20.0, 40.0)
        self.table_row(x, size_widths, ("Size", "Colour", "Length, mm", "Scale"), bold=True)
        for s in p.sizes:
            y = self.get_y()
            self.table_row(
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

    def warnings_and_changes(self) -> None:
        p = self.p
        self.ln(1.0)
        self.boxed("Warnings", list(p.warnings), "None.", ORANGE, ORANGE_FILL)
        if p.checkups:
            self.boxed("Check-ups", list(p.checkups), "None.", ORANGE, ORANGE_FILL)
        self.boxed(
            "Strut changes (as planned)",
            [c.instruction for c in p.changes],
            "None: every strut keeps its size for the whole correction.",
            AMBER,
            AMBER_FILL,
        )

    def figures(self) -> None:
        self.heading("The correction against the day", keep=70.0)
        for figure in self.p.figures:
            if self.will_page_break(figure.height_mm + 2.0):
                self.add_page()
            top = self.get_y()
            self.draw(figure, MARGIN, top)
            self.set_y(top + figure.height_mm + 3.0)

    def draw(self, figure: plot.Figure, ox: float, oy: float) -> None:
        """A plot's primitives as vector paths (``l``/``S`` operators), offset to (ox, oy)."""
        for line in figure.lines:
            self.set_draw_color(*hex_rgb(line.colour))
            self.set_line_width(line.width)
            self.set_dash_pattern(dash=line.dash, gap=line.dash * 0.8 if line.dash else 0)
            self.line(ox + line.x1, oy + line.y1, ox + line.x2, oy + line.y2)
        self.set_dash_pattern()
        for series in figure.polylines:
            self.set_draw_color(*hex_rgb(series.colour))
            self.set_line_width(series.width)
            self.polyline([(ox + x, oy + y) for x, y in series.points], style="D")
        for label in figure.labels:
            self.font(label.size_pt, "B" if label.bold else "", hex_rgb(label.colour))
            text = latin(label.text)
            width = self.get_string_width(text)
            shift = {"start": 0.0, "middle": width / 2, "end": width}[label.anchor]
            self.text(ox + label.x - shift, oy + label.y, text)
        self.set_text_color(*INK)

    def signoff(self) -> None:
        height = 46.0
        if self.will_page_break(height + 6.0):
            self.add_page()
        top = self.get_y() + 4.0
        width = (WIDTH - 6.0) / 2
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
            x = MARGIN + index * (width + 6.0)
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
                self.font(8.0, "", MUTED)
                self.text(x + 3.0, baseline, field)
                self.set_draw_color(51, 51, 51)
                self.line(x + 22.0, baseline + 0.6, x + width - 3.0, baseline + 0.6)
        self.set_y(top + height)
