"""The patient's sheet (:class:`PatientSheet`): its title, when to adjust and whom to call,
the struts with their clip colours and sizes, the footnote."""

from __future__ import annotations

from fpdf.enums import XPos, YPos

from service.render.pdf.page import (
    AMBER,
    AMBER_FILL,
    BLUE,
    BODY,
    LINE,
    MARGIN,
    ORANGE,
    ORANGE_FILL,
    WIDTH,
    Page,
    latin,
)


class PatientSheet(Page):
    """The patient's sheet, in plain words."""

    def sheet_title(self) -> None:
        p = self.p
        self.font(15, "B")
        self.cell(WIDTH, 8.0, "Your strut adjustment sheet", new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        if p.limb:
            self.font(12, "B")
            self.cell(WIDTH, 6.0, latin(p.limb), new_x=XPos.LMARGIN, new_y=YPos.NEXT)
        top = self.get_y()
        self.pairs(MARGIN, 90.0, (("Patient", p.patient_ref),), key=20.0)
        self.set_y(top)
        self.pairs(MARGIN + 96.0, 90.0, (("Sheet", f"revision {p.revision}"),), key=20.0)

    def when_and_clinic(self) -> None:
        p = self.p
        self.heading("When")
        top = self.get_y()
        self.font(BODY)
        visits = (p.checkup_dates,) if p.checkup_dates else ()
        for line in (*p.latency, *p.calendar, *visits):
            self.set_x(MARGIN)
            self.multi_cell(88.0, LINE, latin(line), align="L", new_x=XPos.LMARGIN)
        left = self.get_y()
        if p.clinic_name:
            lines = [(p.clinic_name, BODY, ""), (f"Phone {p.clinic_phone}", 14.0, "B")]
            if p.clinic_surgeon:
                lines.append((f"Surgeon: {p.clinic_surgeon}", BODY, ""))
        else:
            lines = [
                ("Ask the clinic to write its name and phone number here:", BODY, ""),
                ("Clinic: ________________________", BODY, ""),
                ("Phone: ________________________", BODY, ""),
            ]
        heights = []
        for text, size, style in lines:
            self.font(size, style)
            heights.append(self.text_height(84.0, 6.0, latin(text)))
        height = 8.0 + sum(heights)
        x = MARGIN + 96.0
        self.set_fill_color(241, 246, 252)
        self.set_draw_color(*BLUE)
        self.set_line_width(0.5)
        self.rect(x, top, 90.0, height, style="DF")
        self.set_xy(x + 3.0, top + 1.5)
        self.font(BODY, "B")
        self.cell(84.0, 5.5, "Your clinic", new_x=XPos.LEFT, new_y=YPos.NEXT)
        for text, size, style in lines:
            self.font(size, style)
            self.multi_cell(84.0, 6.0, latin(text), align="L", new_x=XPos.LEFT)
        self.set_y(max(left, top + height) + 1.0)
        self.boxed("Stop and call the clinic if", list(p.call_if), "", ORANGE, ORANGE_FILL)

    def sheet_struts(self) -> None:
        p = self.p
        self.heading("Your struts", keep=40.0)
        widths = (24.0, 38.0, 40.0, 50.0)
        self.table_row(
            MARGIN,
            widths,
            ("Strut", "Clip colour", "Size at the start", "Reading at step 0 (mm)"),
            bold=True,
            size=BODY,
            height=6.5,
        )
        for s in p.struts:
            y = self.get_y()
            self.table_row(
                MARGIN,
                widths,
                (
                    f"Strut {s.strut}",
                    "      " + s.colour,
                    f"size {s.size}",
                    s.reading + ("*" if s.near_end else ""),
                ),
                size=BODY,
                height=6.5,
            )
            self.swatch(MARGIN + widths[0] + 1.2, y + 1.5, s.rgb, 3.5)
        self.ln(1.0)
        self.boxed(
            "Strut changes",
            [c.words for c in p.changes],
            "None: every strut keeps its size for the whole correction.",
            AMBER,
            AMBER_FILL,
        )

    def footnote(self) -> None:
        if not self.p.any_near_end:
            return
        self.ln(1.5)
        self.font(BODY)
        self.multi_cell(
            WIDTH,
            LINE,
            "* Within 5 mm of the end of the strut's size: check the reading carefully; if the "
            "strut will not reach it, stop and call the clinic.",
            align="L",
            new_x=XPos.LMARGIN,
        )
